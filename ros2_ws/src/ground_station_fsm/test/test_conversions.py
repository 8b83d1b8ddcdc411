"""The FSM's setpoint encoding reads back as the message rclpy would have built."""

from __future__ import annotations

import pytest
from rclpy.serialization import deserialize_message

from ground_station_fsm.conversions import SetpointEncoder
from ground_station_fsm.trajectories import Setpoint
from vaa_msgs.msg import TrajectorySetpoint


def test_an_encoded_setpoint_deserializes_to_every_field_and_the_ned_frame():
    sp = Setpoint(mode=TrajectorySetpoint.MODE_POSITION_VELOCITY,
                  frame=TrajectorySetpoint.FRAME_HEADING, position=(1.5, -2.25, -1.0),
                  velocity=(0.5, 0.25, -0.125), acceleration=(0.1, 0.2, 0.3),
                  yaw_mode=TrajectorySetpoint.YAW_RATE, yaw=0.75, yaw_rate=-0.3)
    msg = deserialize_message(SetpointEncoder().encode(sp, 12_345_678_901), TrajectorySetpoint)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_678_901)
    assert msg.header.frame_id == 'ned'
    assert (msg.mode, msg.frame, msg.yaw_mode) == (
        TrajectorySetpoint.MODE_POSITION_VELOCITY, TrajectorySetpoint.FRAME_HEADING,
        TrajectorySetpoint.YAW_RATE)
    assert [msg.position.x, msg.position.y, msg.position.z] == [1.5, -2.25, -1.0]
    assert [msg.velocity.x, msg.velocity.y, msg.velocity.z] == [0.5, 0.25, -0.125]
    assert [msg.acceleration.x, msg.acceleration.y, msg.acceleration.z] == pytest.approx(
        [0.1, 0.2, 0.3])
    assert (msg.yaw, msg.yaw_rate) == (0.75, -0.3)
