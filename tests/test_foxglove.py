"""The Foxglove live view (foxglove_bridge) serves the graph's topics to a Foxglove client.

Real processes over DDS: a talker publishes an EstimatorState and a setpoint;
the bridge node serves them on its WebSocket; this test is the Foxglove client
(the foxglove.sdk.v1 protocol: JSON advertise/subscribe, binary message frames).
A topic is subscribed on the ROS side only while the client subscribes to it.
"""

from __future__ import annotations

import asyncio
import json
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import websockets
from geometry_msgs.msg import PoseStamped
from processes import start_node, stop
from rclpy.serialization import deserialize_message

from vaa_msgs.msg import EstimatorState
from vaa_tools.foxglove_bridge import SETPOINT_POSE, TOPICS

NODES = Path(__file__).parent / 'nodes'


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Talker:
    """The talker process, with its latest subscriber counts read from its stdout."""

    def __init__(self, env: dict[str, str]) -> None:
        self.proc = subprocess.Popen([sys.executable, str(NODES / 'foxglove_talker.py')],
                                     env=env, stdout=subprocess.PIPE, text=True)
        self.counts: dict[str, int] = {}
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.counts = json.loads(line)

    def wait_for(self, key: str, value: int, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.counts.get(key) == value:
                return True
            time.sleep(0.05)
        return False


@pytest.fixture
def bridge(ros_env):
    port = free_port()
    proc = start_node('vaa_tools.foxglove_bridge_node', ros_env, f'port:={port}',
                      'max_rate:=25.0')
    talker = Talker(ros_env)
    yield port, talker
    stop(talker.proc)
    stop(proc)


async def _connect(port: int):
    for _ in range(100):
        try:
            return await websockets.connect(f'ws://127.0.0.1:{port}',
                                            subprotocols=['foxglove.sdk.v1'])
        except OSError:
            await asyncio.sleep(0.1)
    raise AssertionError(f'no Foxglove server on port {port}')


def test_a_foxglove_client_gets_the_topics_only_while_it_subscribes(bridge):
    port, talker = bridge
    assert talker.wait_for('state_subs', 0, timeout=15.0)   # nobody listens before a viewer

    async def client() -> dict:
        ws = await _connect(port)
        channels = {}
        while len(channels) < len(TOPICS) + 1:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 10.0))
            if msg['op'] == 'advertise':
                channels.update({c['topic']: c for c in msg['channels']})
        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': 1, 'channelId': channels['/uav/estimator/state']['id']},
            {'id': 2, 'channelId': channels[SETPOINT_POSE]['id']}]}))
        got: dict[int, list[tuple[float, bytes]]] = {1: [], 2: []}
        start = time.monotonic()
        while time.monotonic() - start < 3.0:
            frame = await asyncio.wait_for(ws.recv(), 10.0)
            if isinstance(frame, bytes) and frame[0] == 1:
                sub, = struct.unpack_from('<I', frame, 1)
                got[sub].append((time.monotonic(), frame[13:]))
        subscribed = dict(talker.counts)
        await ws.send(json.dumps({'op': 'unsubscribe', 'subscriptionIds': [1, 2]}))
        await asyncio.sleep(0.2)
        await ws.close()
        return {'channels': channels, 'got': got, 'subscribed': subscribed}

    result = asyncio.run(client())
    channels = result['channels']
    assert set(channels) == set(TOPICS) | {SETPOINT_POSE}
    for topic, type_name in TOPICS.items():
        assert channels[topic]['schemaName'] == type_name
        assert channels[topic]['encoding'] == 'cdr'
        assert channels[topic]['schemaEncoding'] == 'ros2msg'
    assert result['subscribed'] == {'state_subs': 1, 'setpoint_subs': 1}
    states = [deserialize_message(data, EstimatorState) for _, data in result['got'][1]]
    counters = [s.velocity_world.x for s in states]
    assert len(states) >= 20 and counters == sorted(counters)   # in order, the talker's
    # max_rate 25 Hz of the talker's 50: about every other message (the talker's counter)
    assert (counters[-1] - counters[0]) / (len(counters) - 1) > 1.6
    pose = deserialize_message(result['got'][2][-1][1], PoseStamped)
    assert pose.header.frame_id == 'map'
    # NED (1, 2, -3) heading east -> ENU (2, 1, 3) facing along ENU x (yaw 0)
    assert (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z) == \
        pytest.approx((2.0, 1.0, 3.0))
    assert abs(pose.pose.orientation.w) == pytest.approx(1.0, abs=1e-9)
    assert talker.wait_for('state_subs', 0) and talker.wait_for('setpoint_subs', 0)
