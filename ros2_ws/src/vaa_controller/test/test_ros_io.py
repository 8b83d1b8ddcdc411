"""The controller's byte-level message I/O agrees with rclpy's own serialisation."""

from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu

from vaa_common.ros_raw import ImuDecoder
from vaa_controller.ros_io import CommandEncoder, StateDecoder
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
