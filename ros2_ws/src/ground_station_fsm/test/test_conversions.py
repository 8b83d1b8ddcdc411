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


def test_phone_and_external_setpoint_messages_become_the_machines_inputs():
    from ground_station_fsm.conversions import phone_input_from_msg, setpoint_from_msg
    from vaa_msgs.msg import PhoneCommand

    msg = PhoneCommand(mode=PhoneCommand.MODE_VELOCITY, yaw=0.5, yaw_rate=0.25, yaw_lock=True,
                       client_id='p1', seq=9)
    msg.velocity.x, msg.velocity.z = 1.0, -0.5
    phone = phone_input_from_msg(msg)
    assert phone.velocity == (1.0, 0.0, -0.5) and (phone.client_id, phone.seq) == ('p1', 9)
    assert (phone.mode, phone.yaw, phone.yaw_rate, phone.yaw_lock) == (
        PhoneCommand.MODE_VELOCITY, 0.5, 0.25, True)
    sp_msg = TrajectorySetpoint(mode=2, frame=1, yaw_mode=1, yaw=0.3)
    sp_msg.velocity.y = 2.0
    sp = setpoint_from_msg(sp_msg)
    assert (sp.mode, sp.frame, sp.yaw_mode, sp.yaw, sp.velocity) == (2, 1, 1, 0.3,
                                                                     (0.0, 2.0, 0.0))


def test_a_mocap_pose_in_enu_becomes_a_ned_position_and_yaw():
    import math

    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message

    from ground_station_fsm.conversions import pose_ned_from_bytes

    msg = PoseStamped()
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.0, 2.0, 3.0   # E, N, U
    msg.pose.orientation.w = 1.0                   # facing east in ENU: yaw pi/2 in NED
    position, yaw = pose_ned_from_bytes(serialize_message(msg))
    assert list(position) == [2.0, 1.0, -3.0]
    assert yaw == pytest.approx(math.pi / 2)
    msg.pose.orientation.w = 0.0                   # not a rotation: no yaw
    assert pose_ned_from_bytes(serialize_message(msg))[1] is None


def test_an_estimate_gives_ned_velocity_yaw_and_attitude_or_none_without_an_attitude():
    import math

    from ground_station_fsm.conversions import estimate_from_msg
    from vaa_msgs.msg import EstimatorState

    msg = EstimatorState()
    msg.attitude.w = 0.0                                   # all zero: no estimate yet
    assert estimate_from_msg(msg) is None
    msg.attitude.w, msg.attitude.z = math.cos(0.25), math.sin(0.25)      # yaw 0.5 rad
    msg.velocity_world.x = 1.5
    velocity_ned, yaw, attitude = estimate_from_msg(msg)
    assert list(velocity_ned) == [1.5, 0.0, 0.0] and yaw == pytest.approx(0.5)
    assert attitude == pytest.approx((math.cos(0.25), 0.0, 0.0, math.sin(0.25)))


def test_an_fsm_output_becomes_the_state_message_with_its_time_in_state():
    from builtin_interfaces.msg import Time

    from ground_station_fsm.conversions import fsm_state_msg
    from ground_station_fsm.machine import FsmOutput

    out = FsmOutput(None, (), 2, 'hover', 1, 'terminal', 3.0, 'hovering', True)
    msg = fsm_state_msg(out, 3.25, Time(sec=4, nanosec=5))
    assert (msg.state, msg.name, msg.previous_state, msg.accepted_from) == (
        2, 'hover', 1, 'terminal')
    assert msg.time_in_state == 3.25 and msg.message == 'hovering'
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (4, 5)


def test_the_pilots_command_and_a_button_become_phone_and_fsm_command_messages():
    from builtin_interfaces.msg import Time

    from ground_station_fsm import phone_core as core
    from ground_station_fsm import phone_protocol as proto
    from ground_station_fsm.conversions import fsm_command_msg, phone_command_msg
    from vaa_msgs.msg import PhoneCommand

    command = proto.Command((1.0, -0.5, 0.25), 0.3, 0.1, False)
    msg = phone_command_msg(core.Publish(command, 'pilot-1', 7), Time(sec=3))
    assert msg.mode == PhoneCommand.MODE_VELOCITY and msg.header.stamp.sec == 3
    assert (msg.velocity.x, msg.velocity.y, msg.velocity.z) == (1.0, -0.5, 0.25)
    assert (msg.yaw, msg.yaw_rate, msg.yaw_lock, msg.client_id, msg.seq) == (
        0.3, 0.1, False, 'pilot-1', 7)
    request = fsm_command_msg(core.Request(17, 'phone'), Time(sec=4))
    assert (request.state, request.source, request.header.stamp.sec) == (17, 'phone', 4)


def test_the_page_state_shows_the_estimate_in_the_heading_frame_and_the_desired_velocity():
    import math

    from rclpy.serialization import serialize_message

    from ground_station_fsm.conversions import vehicle_state_fields
    from vaa_msgs.msg import EstimatorState

    est = EstimatorState()
    est.attitude.w, est.attitude.z = math.cos(math.pi / 4), math.sin(math.pi / 4)   # yaw 90 deg
    est.velocity_world.y = 2.0                         # east = forward when facing east
    est.header.stamp.sec = 10
    sp = TrajectorySetpoint(mode=TrajectorySetpoint.MODE_VELOCITY,
                            frame=TrajectorySetpoint.FRAME_WORLD, yaw=1.0)
    sp.velocity.y = 1.0
    out = vehicle_state_fields(None, est, None, None, serialize_message(sp), 10_500_000_000)
    assert out['fsm'] is None and out['vehicle'] is None and out['link'] is None
    assert out['estimate']['velocity_c'] == pytest.approx([2.0, 0.0, 0.0], abs=1e-12)
    assert out['estimate']['rpy'][2] == pytest.approx(math.pi / 2)
    assert out['estimate']['age'] == pytest.approx(0.5)
    assert out['desired']['velocity_c'] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)
    assert out['desired']['yaw'] == 1.0
