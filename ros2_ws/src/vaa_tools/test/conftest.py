"""Fixtures shared by the evaluation and comparison tests: one simulated hover and its truth."""

from __future__ import annotations

import pytest
from rclpy.serialization import deserialize_message

from vaa_bag import iter_messages
from vaa_msgs.msg import SimTruth


@pytest.fixture(scope='module')
def sim_bag(tmp_path_factory):
    """A 12 s batch-simulated hover (seed 1), one per test module."""
    from vaa_sim import ros_batch, scenario

    out = tmp_path_factory.mktemp('hover') / 'sim'
    ros_batch.run_batch(scenario.load('hover'), 12.0, 1, out)
    return out


@pytest.fixture(scope='module')
def truth_msgs(sim_bag):
    """(stamp ns, SimTruth) read with vaa_bag and rclpy, not with vaa_tools."""
    msgs = [deserialize_message(m.data, SimTruth) for m in iter_messages(sim_bag)
            if m.topic == '/sim/truth']
    return [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m) for m in msgs]
