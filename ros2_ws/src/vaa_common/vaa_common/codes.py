"""The integer constants of vaa_msgs, for the pure cores (which import no ROS).

A core that needs a message's code (a setpoint mode, a controller failsafe, an
estimator status) takes it from here, never writes the number again; the
nodes and conversions may use the generated message classes directly.
``test/test_codes.py`` checks every class here against the vaa_msgs message of
the same name: each constant of the message is here, with the same value.
"""

from __future__ import annotations


class TrajectorySetpoint:
    """vaa_msgs/TrajectorySetpoint: what to track, in which frame, and the yaw."""

    MODE_NOT_SET, MODE_POSITION, MODE_VELOCITY, MODE_POSITION_VELOCITY = 0, 1, 2, 3
    YAW_HOLD, YAW_ANGLE, YAW_RATE = 0, 1, 2
    FRAME_WORLD, FRAME_HEADING, FRAME_BODY = 0, 1, 2


class ControllerStatus:
    """vaa_msgs/ControllerStatus: the controller's mode, failsafe and saturation flags."""

    MODE_MANUAL, MODE_AUTO_VELOCITY, MODE_AUTO_POSITION, MODE_LAND, MODE_HOLD = 0, 1, 2, 3, 4
    MODE_MANUAL_VELOCITY = 5
    FAILSAFE_NONE, FAILSAFE_SETPOINT_TIMEOUT, FAILSAFE_SETPOINT_LOST = 0, 1, 2
    FAILSAFE_ESTIMATOR_INVALID, FAILSAFE_RC_LOST, FAILSAFE_KILLED = 3, 4, 5
    SATURATION_THRUST, SATURATION_TILT, SATURATION_MOTOR, SATURATION_YAW = 1, 2, 4, 8


class EstimatorState:
    """vaa_msgs/EstimatorState: the estimator's status."""

    STATUS_UNINITIALIZED, STATUS_ALIGNING, STATUS_OK, STATUS_DEGRADED, STATUS_FAULT = (
        0, 1, 2, 3, 4)


class VehicleCommand:
    """vaa_msgs/VehicleCommand: arming commands."""

    ARM, DISARM, KILL = 1, 2, 3


class VelocityMeasurement:
    """vaa_msgs/VelocityMeasurement: where a velocity comes from."""

    SOURCE_UNKNOWN, SOURCE_MOCAP, SOURCE_GPS, SOURCE_DRAG = 0, 1, 2, 3


class SimStatus:
    """vaa_msgs/SimStatus: how the simulator paces itself."""

    MODE_REALTIME, MODE_LOCKSTEP = 0, 1


class PhoneCommand:
    """vaa_msgs/PhoneCommand: what the phone asks for."""

    MODE_NONE, MODE_VELOCITY, MODE_POSITION, MODE_HOVER, MODE_LAND = 0, 1, 2, 3, 4
