"""Simulator outputs -> serialized ROS messages (CDR bytes).

One path for both ways of running: the batch runner writes these bytes to
the bag and the live ``sim`` node publishes them as raw serialized messages,
so what a batch bag holds is exactly what the live node sends.
Standard messages follow REP 103 (``map`` ENU, ``base_link`` FLU) through
``vaa_common.frames``; ``vaa_msgs`` keep NED/FRD. Stamps are the caller's
time base in seconds (simulation time plus an epoch offset).

The live nodes' status messages (``SimStatus`` of sim, ``LinkStatus`` of
radio_link) and ``/clock`` are built here as message objects from their
cores' figures; their stamps are integer nanoseconds or ``builtin_interfaces/Time``.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock

from vaa_common.frames import frd_to_flu, ned_to_enu, q_ned_frd_to_q_enu_flu
from vaa_common.ros_cdr import CdrPacker
from vaa_common.ros_cdr import stamp_parts as stamp
from vaa_msgs.msg import LinkStatus, SimStatus, TrajectorySetpoint
from vaa_sim.live import StatusFigures
from vaa_sim.mission import Setpoint
from vaa_sim.params import ImuParams, MagParams
from vaa_sim.relay import LinkFigures
from vaa_sim.rotation import rotation_matrix
from vaa_sim.sensors import GpsSample, ImuSample, MocapSample
from vaa_sim.simulation import EscSample, RcSample, TruthSample

BODY_FRAME = 'base_link'
#: sensor_msgs/NavSatStatus STATUS_FIX, SERVICE_GPS; NavSatFix COVARIANCE_TYPE_DIAGONAL_KNOWN
NAVSAT_STATUS_FIX, NAVSAT_SERVICE_GPS, NAVSAT_COVARIANCE_DIAGONAL_KNOWN = 0, 1, 2
WORLD_FRAME = 'map'
NED_FRAME = 'ned'


def _diag(value: float) -> tuple[float, ...]:
    return (value, 0.0, 0.0, 0.0, value, 0.0, 0.0, 0.0, value)


def _xyzw(q_wxyz) -> tuple[float, float, float, float]:
    """Numpy (w, x, y, z) -> ROS field order (x, y, z, w), with w >= 0."""
    w, x, y, z = (float(v) for v in q_wxyz)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return x, y, z, w


class SimEncoder:
    """Serialises every simulator output; packers are compiled once."""

    def __init__(self, imu: ImuParams, mag: MagParams):
        """Compile the CDR layouts of the simulator's topics."""
        body, world, ned = {'header.frame_id': BODY_FRAME}, {'header.frame_id': WORLD_FRAME}, {
            'header.frame_id': NED_FRAME}
        none = {'header.frame_id': ''}
        self._imu = CdrPacker('sensor_msgs/msg/Imu', body)
        self._mag = CdrPacker('sensor_msgs/msg/MagneticField', body)
        self._esc = CdrPacker('vaa_msgs/msg/EscStatus', none)
        self._pose = CdrPacker('geometry_msgs/msg/PoseStamped', world)
        self._rc = CdrPacker('vaa_msgs/msg/RcInput', none)
        self._act = CdrPacker('vaa_msgs/msg/ActuatorCommand', none)
        self._sp = CdrPacker('vaa_msgs/msg/TrajectorySetpoint', ned)
        self._truth = CdrPacker('vaa_msgs/msg/SimTruth', ned)
        self._odom = CdrPacker('nav_msgs/msg/Odometry',
                               {'header.frame_id': WORLD_FRAME, 'child_frame_id': BODY_FRAME})
        self._link = CdrPacker('vaa_msgs/msg/LinkStatus', none)
        self._twist = CdrPacker('geometry_msgs/msg/TwistStamped', world)
        self._fix = CdrPacker('sensor_msgs/msg/NavSatFix', body)
        self._fsm: dict[str, CdrPacker] = {}          # one per state name (a string field)
        self._imu_cov = (_diag(imu.gyro_noise_density ** 2 * imu.rate),
                         _diag(imu.accel_noise_density ** 2 * imu.rate))
        self._mag_cov = _diag(mag.noise_std ** 2)

    def imu(self, sample: ImuSample, t: float) -> bytes:
        """sensor_msgs/Imu (FLU): no orientation (covariance[0] = -1), specific force, rate."""
        gyro_cov, accel_cov = self._imu_cov
        return self._imu.pack((
            *stamp(t), 0.0, 0.0, 0.0, 1.0, -1.0, *([0.0] * 8),
            *frd_to_flu(sample.gyro_frd), *gyro_cov,
            *frd_to_flu(sample.accel_frd), *accel_cov))

    def mag(self, field_frd, t: float) -> bytes:
        """sensor_msgs/MagneticField (FLU, tesla)."""
        return self._mag.pack((*stamp(t), *frd_to_flu(field_frd), *self._mag_cov))

    def esc(self, sample: EscSample, t: float) -> bytes:
        """vaa_msgs/EscStatus."""
        return self._esc.pack((*stamp(t), *(float(c) for c in sample.current),
                               *(float(r) for r in sample.rpm), float(sample.voltage)))

    def mocap(self, sample: MocapSample, t: float) -> bytes:
        """geometry_msgs/PoseStamped (map ENU); ``t`` is the capture time."""
        return self._pose.pack((*stamp(t), *ned_to_enu(sample.position_ned),
                                *_xyzw(q_ned_frd_to_q_enu_flu(sample.q_ned_frd))))

    def gps_velocity(self, v_ned, t: float) -> bytes:
        """geometry_msgs/TwistStamped: GNSS velocity in map ENU (angular left zero)."""
        return self._twist.pack((*stamp(t), *ned_to_enu(v_ned), 0.0, 0.0, 0.0))

    def gps_fix(self, sample: GpsSample, t: float) -> bytes:
        """sensor_msgs/NavSatFix: a GPS fix, its accuracy as a diagonal ENU covariance [m^2]."""
        h, v = sample.horizontal_std ** 2, sample.vertical_std ** 2
        return self._fix.pack((*stamp(t), NAVSAT_STATUS_FIX, NAVSAT_SERVICE_GPS,
                               float(sample.latitude), float(sample.longitude),
                               float(sample.altitude), h, 0.0, 0.0, 0.0, h, 0.0, 0.0, 0.0, v,
                               NAVSAT_COVARIANCE_DIAGONAL_KNOWN))

    def gps_pose(self, sample: GpsSample, t: float) -> bytes:
        """geometry_msgs/PoseStamped (map ENU) of a GPS position: no orientation (all zero).

        A GPS measures no attitude; the zero quaternion is not a rotation, so a reader that
        takes a heading from the pose (the ground-station FSM) finds none.
        """
        return self._pose.pack((*stamp(t), *ned_to_enu(sample.position_ned), 0.0, 0.0, 0.0, 0.0))

    def rc(self, sample: RcSample, t: float) -> bytes:
        """vaa_msgs/RcInput."""
        return self._rc.pack((*stamp(t), *(float(c) for c in sample.channels),
                              bool(sample.valid)))

    def actuators(self, thrust, armed: bool, t: float) -> bytes:
        """vaa_msgs/ActuatorCommand (newtons per motor)."""
        return self._act.pack((*stamp(t), *(float(v) for v in thrust), bool(armed)))

    def setpoint(self, sp: Setpoint, t: float) -> bytes:
        """vaa_msgs/TrajectorySetpoint, FRAME_WORLD (NED), YAW_ANGLE."""
        return self._sp.pack((
            *stamp(t), int(sp.mode), TrajectorySetpoint.FRAME_WORLD,
            *(float(v) for v in sp.position_ned), *(float(v) for v in sp.velocity_ned),
            *(float(v) for v in sp.acceleration_ned), TrajectorySetpoint.YAW_ANGLE,
            float(sp.yaw), 0.0))

    def truth(self, truth: TruthSample, t: float) -> bytes:
        """vaa_msgs/SimTruth (NED/FRD)."""
        s = truth.state
        return self._truth.pack((
            *stamp(t), *s.position_ned, *s.velocity_ned, *s.acceleration_ned,
            *_xyzw(s.q_ned_frd), *s.omega_frd, *truth.wind_ned, *s.velocity_air_frd,
            *s.specific_force_frd, *truth.gyro_bias_frd, *truth.accel_bias_frd,
            *truth.rotor_speed, *s.motor_thrust, float(np.sum(s.motor_thrust)),
            float(truth.drag_coefficient), bool(s.landed), bool(truth.armed)))

    def truth_odom(self, truth: TruthSample, t: float) -> bytes:
        """nav_msgs/Odometry: pose in map ENU, twist in base_link FLU (body ground velocity)."""
        s = truth.state
        v_frd = rotation_matrix(s.q_ned_frd).T @ s.velocity_ned
        return self._odom.pack((
            *stamp(t), *ned_to_enu(s.position_ned), *_xyzw(q_ned_frd_to_q_enu_flu(s.q_ned_frd)),
            *([0.0] * 36), *frd_to_flu(v_frd), *frd_to_flu(s.omega_frd), *([0.0] * 36)))

    def link_status(self, t: float, link_up: bool, forwarded: int, dropped_loss: int,
                    dropped_rate_cap: int, dropped_link_down: int, mean_latency: float,
                    mocap_rate: float) -> bytes:
        """vaa_msgs/LinkStatus."""
        return self._link.pack((*stamp(t), bool(link_up), int(forwarded), int(dropped_loss),
                                int(dropped_rate_cap), int(dropped_link_down),
                                float(mean_latency), float(mocap_rate)))

    def fsm_state(self, phase: tuple[int, str], previous: int, since: float, now: float,
                  t: float) -> bytes:
        """vaa_msgs/FsmState of a mission phase ((code, name) of the equivalent FSM state)."""
        code, name = phase
        packer = self._fsm.get(name)
        if packer is None:
            packer = self._fsm[name] = CdrPacker('vaa_msgs/msg/FsmState', {
                'header.frame_id': '', 'name': name, 'accepted_from': 'mission', 'message': ''})
        return packer.pack((*stamp(t), int(code), int(previous), max(0.0, now - since)))


def link_status_message(figures: LinkFigures, stamp: Time) -> LinkStatus:
    """vaa_msgs/LinkStatus of the radio link's figures, stamped ``stamp`` (builtin Time)."""
    msg = LinkStatus()
    msg.header.stamp = stamp
    msg.link_up = figures.link_up
    msg.forwarded = figures.forwarded
    msg.dropped_loss = figures.dropped_loss
    msg.dropped_rate_cap = figures.dropped_rate_cap
    msg.dropped_link_down = figures.dropped_link_down
    msg.mean_latency = figures.mean_latency
    msg.mocap_rate = figures.mocap_rate
    return msg


def clock_message(stamp_ns: int) -> Clock:
    """rosgraph_msgs/Clock of a wall-clock stamp [ns] (simulation time plus the epoch)."""
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
    return clock


def sim_status_message(figures: StatusFigures, stamp_ns: int) -> SimStatus:
    """vaa_msgs/SimStatus of the live simulator's figures, stamped ``stamp_ns`` [ns]."""
    msg = SimStatus()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.mode = SimStatus.MODE_LOCKSTEP if figures.lockstep else SimStatus.MODE_REALTIME
    msg.sim_time = figures.sim_time
    msg.real_time_factor = figures.real_time_factor
    msg.lockstep_engaged = figures.lockstep_engaged
    msg.control_periods = figures.control_periods
    msg.periods_missed = figures.periods_missed
    msg.periods_missed_recent = figures.periods_missed_recent
    msg.at_speed = figures.at_speed
    msg.worst_tilt = figures.worst_tilt
    msg.unsafe = figures.unsafe
    msg.message = figures.message
    msg.latency_p50 = figures.latency_p50
    msg.latency_p99 = figures.latency_p99
    msg.latency_max = figures.latency_max
    return msg
