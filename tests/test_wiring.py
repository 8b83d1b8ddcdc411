"""Two real node processes exchange vaa_msgs messages over DDS.

Proves that custom message generation, Fast DDS discovery, QoS and the venv
work on this machine: nothing here runs in the test's own interpreter.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import stop

NODES = Path(__file__).parent / 'nodes'


def start(script: str, *args: str, env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(NODES / script), *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture
def talker(ros_env):
    proc = start('wiring_talker.py', env=ros_env)
    yield proc
    stop(proc)


def test_estimator_state_crosses_processes_with_its_content_intact(ros_env, talker):
    listener = start('wiring_listener.py', 'estimator', '--count', '5', env=ros_env)
    out, err = listener.communicate(timeout=60)
    assert listener.returncode == 0, f'listener got too few messages: {out} {err}'
    records = json.loads(out.strip().splitlines()[-1])
    first = records[0]
    assert first['frame_id'] == 'ned'
    assert first['status'] == 2 and first['initialized'] is True
    assert first['attitude_wxyz'] == pytest.approx([0.5, 0.5, 0.5, 0.5])
    assert first['velocity_world'] == pytest.approx([1.25, -0.5, 0.125])
    assert first['drag_coefficient'] == pytest.approx(0.2)
    seqs = [r['seq'] for r in records]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), f'out of order: {seqs}'


def test_latched_fsm_state_reaches_a_subscriber_that_joins_late(ros_env, talker):
    time.sleep(2.0)  # the talker published its only FsmState long before we subscribe
    assert talker.poll() is None, talker.stderr.read()
    listener = start('wiring_listener.py', 'fsm', env=ros_env)
    out, err = listener.communicate(timeout=60)
    assert listener.returncode == 0, f'no latched state received: {out} {err}'
    assert json.loads(out.strip().splitlines()[-1]) == [
        {'state': 7, 'name': 'figure_eight', 'accepted_from': 'wiring_test'}]
