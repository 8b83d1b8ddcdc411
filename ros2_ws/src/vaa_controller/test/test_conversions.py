"""The controller's message conversions agree with rclpy's own messages and serialisation."""

from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu

from vaa_common.ros_raw import ImuDecoder
from vaa_controller.conversions import CommandEncoder, StateDecoder
from vaa_msgs.msg import ActuatorCommand, AttitudeSetpoint, EstimatorState


def test_an_estimator_state_decodes_to_the_fields_the_controller_flies_on():
    msg = EstimatorState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1797500000, 123456789
    msg.header.frame_id = 'ned'
    msg.status, msg.initialized, msg.aiding_resets = 2, True, 3
    msg.attitude.w, msg.attitude.x, msg.attitude.y, msg.attitude.z = 0.5, 0.5, -0.5, 0.5
    msg.velocity_world.x, msg.position_world.z, msg.velocity_body.y = 1.0, -2.0, 3.0
    msg.angular_velocity.z, msg.gyro_bias.x, msg.accel_bias.y = 0.1, 0.01, -0.02
    s = StateDecoder()(serialize_message(msg))
    assert s.stamp_ns == 1797500000_123456789
    assert (s.status, s.initialized, s.aiding_resets) == (2, True, 3)
    assert s.q_ned_frd == (0.5, 0.5, -0.5, 0.5)
    assert s.velocity_world == (1.0, 0.0, 0.0) and s.position_world == (0.0, 0.0, -2.0)
    assert s.velocity_body == (0.0, 3.0, 0.0) and s.angular_velocity == (0.0, 0.0, 0.1)
    assert s.gyro_bias == (0.01, 0.0, 0.0) and s.accel_bias == (0.0, -0.02, 0.0)


def test_an_imu_message_decodes_to_its_stamp_and_flu_vectors():
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 5_000_000
    msg.header.frame_id = 'base_link'
    msg.angular_velocity.x, msg.linear_acceleration.z = 0.25, 9.81
    imu = ImuDecoder()(serialize_message(msg))
    assert imu.stamp_ns == 7_005_000_000 and abs(imu.t - 7.005) < 1e-12
    assert imu.gyro_flu == (0.25, 0.0, 0.0) and imu.accel_flu == (0.0, 0.0, 9.81)


def test_encoded_commands_read_back_with_rclpy():
    enc = CommandEncoder()
    act = deserialize_message(enc.actuators(3_000_000_001, (1.0, 2.0, 3.0, 4.5), True),
                              ActuatorCommand)
    assert (act.header.stamp.sec, act.header.stamp.nanosec) == (3, 1)
    assert list(act.motor_thrust) == [1.0, 2.0, 3.0, 4.5] and act.armed
    att = deserialize_message(enc.attitude(5, (0.9, 0.1, 0.2, 0.3), 14.7), AttitudeSetpoint)
    assert (att.attitude.w, att.attitude.x, att.attitude.y, att.attitude.z) == (
        0.9, 0.1, 0.2, 0.3)
    assert att.thrust == 14.7 and att.header.stamp.nanosec == 5


def test_a_ros_quaternion_becomes_the_cores_w_x_y_z_tuple():
    from geometry_msgs.msg import Quaternion

    from vaa_controller.conversions import quat_wxyz_from_msg

    assert quat_wxyz_from_msg(Quaternion(x=0.1, y=0.2, z=0.3, w=0.9)) == (0.9, 0.1, 0.2, 0.3)


def test_a_trajectory_setpoint_message_becomes_the_cores_setpoint_field_by_field():
    from vaa_controller.conversions import setpoint_from_msg
    from vaa_msgs.msg import TrajectorySetpoint

    msg = TrajectorySetpoint(mode=2, frame=1, yaw_mode=2, yaw=0.5, yaw_rate=-0.25)
    msg.position.x, msg.velocity.y, msg.acceleration.z = 1.0, 2.0, -3.0
    sp = setpoint_from_msg(msg)
    assert (sp.mode, sp.frame, sp.yaw_mode, sp.yaw, sp.yaw_rate) == (2, 1, 2, 0.5, -0.25)
    assert sp.position == (1.0, 0.0, 0.0) and sp.velocity == (0.0, 2.0, 0.0)
    assert sp.acceleration == (0.0, 0.0, -3.0)


def test_a_status_report_fills_the_controller_status_and_leaves_flight_fields_zero_on_ground():
    import numpy as np

    from vaa_controller.control_loop import StatusReport
    from vaa_controller.conversions import stamp_ns_from_msg, status_msg
    from vaa_controller.flight_controller import ControlOutput

    idle = status_msg(StatusReport(False, True, 0, 0, None, 0.0, 2, 'disarmed'))
    assert (idle.armed, idle.landed, idle.thrust, idle.tilt) == (False, True, 0.0, 0.0)
    assert idle.rejected_setpoints == 2 and idle.message == 'disarmed'
    out = ControlOutput(np.zeros(4), (1.0, 0.0, 0.0, 0.0), 14.7, np.zeros(3),
                        np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.5, 0.0]), 0x103)
    flying = status_msg(StatusReport(True, False, 1, 0, out, 0.25, 0, ''))
    assert (flying.velocity_error.x, flying.velocity_error.y) == (0.1, -0.2)
    assert flying.integrator.y == 0.5 and flying.thrust == 14.7 and flying.tilt == 0.25
    assert flying.saturation == 0x03                               # one byte of flags
    assert stamp_ns_from_msg(type(flying.header.stamp)(sec=2, nanosec=7)) == 2_000_000_007
