"""The ``foxglove_bridge`` node: a live view of the running graph in the Foxglove app.

``scripts/start.sh --foxglove`` starts it; open Foxglove, "Open connection",
Foxglove WebSocket ``ws://127.0.0.1:8790`` and import ``docs/foxglove/vaa.json``.
It serves the topics of ``foxglove_bridge.TOPICS`` through the ``foxglove-sdk``
WebSocket server (CDR messages, ``ros2msg`` schemas), each subscribed on the ROS
side only while a client subscribes to it, at most ``max_rate`` per second each,
plus the derived ``/foxglove/setpoint_pose``.

Parameters: ``host`` (default 127.0.0.1: this machine only), ``port`` (8790),
``max_rate`` [Hz] (0-1000, default 50; 0 forwards everything).
"""

from __future__ import annotations

import threading
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from vaa_bag.definitions import message_definition
from vaa_common.ros_cdr import CdrPacker, CdrUnpacker, indices, message_class
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_tools.foxglove_bridge import (
    DEFAULT_PORT,
    MAX_RATE_HZ,
    SETPOINT_POSE,
    SETPOINT_POSE_TYPE,
    TOPICS,
    RateLimit,
    setpoint_pose_enu,
)

#: best effort matches reliable and best-effort publishers; a live view may drop
VIEW_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)


class FoxgloveBridgeNode(Node):
    """Channels for the layout's topics; ROS subscriptions follow the clients'."""

    def __init__(self, **node_options) -> None:
        """Parameters, the WebSocket server, one channel per topic, a 5 Hz reconcile."""
        super().__init__('foxglove_bridge', **node_options)
        import foxglove

        host = declare(self, 'host', '127.0.0.1', 'address the WebSocket server listens on')
        port = declare(self, 'port', DEFAULT_PORT, 'TCP port of the WebSocket server', 1, 65535)
        rate = declare(self, 'max_rate', MAX_RATE_HZ,
                       '[Hz] messages per second per topic at most (0: all)', 0.0, 1000.0)
        self._rate = float(rate)
        self._lock = threading.Lock()
        self._wanted: dict[str, int] = {}          # topic -> subscribed clients
        self._subs: dict[str, object] = {}
        self._limits: dict[str, RateLimit] = {}
        self.channels = {}
        for topic, type_name in {**TOPICS, SETPOINT_POSE: SETPOINT_POSE_TYPE}.items():
            schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                     data=message_definition(type_name).encode('utf-8'))
            self.channels[topic] = foxglove.Channel(topic, schema=schema,
                                                    message_encoding='cdr')
        self._pose = CdrPacker(SETPOINT_POSE_TYPE, {'header.frame_id': 'map'})
        sp = self._sp = CdrUnpacker(TOPICS['/uav/setpoint'])
        self._sp_fields = indices(sp, 'header.stamp.sec', 'header.stamp.nanosec',
                                  'position.x', 'position.y', 'position.z', 'yaw')
        bridge = self

        class Listener(foxglove.ServerListener):
            def on_subscribe(self, client, channel) -> None:
                bridge._count(channel.topic, +1)

            def on_unsubscribe(self, client, channel) -> None:
                bridge._count(channel.topic, -1)

        self.server = foxglove.start_server(name='vaa', host=host, port=int(port),
                                            server_listener=Listener())
        self.create_timer(0.2, self._reconcile)
        self.get_logger().info(f'Foxglove WebSocket on ws://{host}:{self.server.port} '
                               f'({len(self.channels)} channels, max {self._rate:g} Hz each)')

    def _count(self, topic: str, delta: int) -> None:
        """A client (un)subscribed (server thread): counted, acted on in _reconcile."""
        source = '/uav/setpoint' if topic == SETPOINT_POSE else topic
        with self._lock:
            self._wanted[source] = max(0, self._wanted.get(source, 0) + delta)

    def _reconcile(self) -> None:
        """Subscribe the topics a client wants, drop the others (in the executor)."""
        with self._lock:
            wanted = {t for t, n in self._wanted.items() if n > 0}
        for topic in wanted - set(self._subs):
            self._limits[topic] = RateLimit(self._rate)
            self._subs[topic] = self.create_subscription(
                message_class(TOPICS[topic]), topic,
                lambda data, topic=topic: self._forward(topic, data), VIEW_QOS, raw=True)
            self.get_logger().info(f'viewer subscribed {topic}')
        for topic in set(self._subs) - wanted:
            self.destroy_subscription(self._subs.pop(topic))
            self.get_logger().info(f'no viewer on {topic}: unsubscribed')

    def _forward(self, topic: str, data: bytes) -> None:
        now = time.monotonic()
        if not self._limits[topic].allow(now):
            return
        log_ns = time.time_ns()
        self.channels[topic].log(data, log_time=log_ns)
        if topic == '/uav/setpoint':
            v = self._sp.unpack(data)
            sec, nsec, x, y, z, yaw = (v[i] for i in self._sp_fields)
            p, q = setpoint_pose_enu((x, y, z), yaw)
            self.channels[SETPOINT_POSE].log(self._pose.pack(
                (sec, nsec, *p, q[1], q[2], q[3], q[0])), log_time=log_ns)

    def destroy_node(self) -> None:
        """Stop the WebSocket server, then the node."""
        self.server.stop()
        super().destroy_node()


NODE_CLASS = FoxgloveBridgeNode


def main(args=None) -> None:
    """Run the node until SIGINT; exit code 2 on bad parameters."""
    run_node(FoxgloveBridgeNode, 'foxglove_bridge', args)


if __name__ == '__main__':
    main()
