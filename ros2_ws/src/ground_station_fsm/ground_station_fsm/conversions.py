"""The ground-station FSM's ROS boundary: messages <-> the pure cores' values.

``SetpointEncoder`` serializes a :class:`~ground_station_fsm.trajectories.Setpoint`
(NED/FRD, SI units) as a ``vaa_msgs/TrajectorySetpoint`` with ``frame_id``
``ned``, packed with :class:`vaa_common.ros_cdr.CdrPacker`: building the Python
message and letting rclpy convert it cost 12 % of the node's CPU at 50 Hz.
The inputs (setpoints, phone commands, mocap poses in map ENU / base_link FLU,
estimates in NED/FRD) become the cores' tuples here; quaternions become
(w, x, y, z) numpy arrays (``vaa_common.conversions.quaternion_to_np``). For the
phone bridge: its commands as messages, and the vehicle's messages as the
page's ``state`` (docs/PHONE.md lists its fields).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, Vector3
from rclpy.serialization import deserialize_message

from ground_station_fsm import phone_core
from ground_station_fsm.machine import FsmOutput, PhoneInput
from ground_station_fsm.trajectories import Setpoint, rotate_z
from vaa_common.conversions import quaternion_to_np, vector3_to_np
from vaa_common.frames import enu_to_ned, q_enu_flu_to_q_ned_frd
from vaa_common.ros_cdr import CdrPacker
from vaa_common.rotations import yaw_of_quaternion
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    FsmCommand,
    FsmState,
    LinkStatus,
    PhoneCommand,
    TrajectorySetpoint,
    VehicleCommand,
)

COMMAND_CODES = {'arm': VehicleCommand.ARM, 'disarm': VehicleCommand.DISARM,
                 'kill': VehicleCommand.KILL}


class SetpointEncoder:
    """Setpoint -> serialized vaa_msgs/TrajectorySetpoint (CDR bytes for ``publish``)."""

    def __init__(self) -> None:
        """Compile the layout once."""
        self._packer = CdrPacker(TrajectorySetpoint, {'header.frame_id': 'ned'})

    def encode(self, sp: Setpoint, stamp_ns: int) -> bytes:
        """The message of ``sp`` stamped ``stamp_ns`` (ns on the node clock)."""
        return self._packer.pack((
            *divmod(int(stamp_ns), 1_000_000_000), sp.mode, sp.frame, *sp.position,
            *sp.velocity, *sp.acceleration, sp.yaw_mode, float(sp.yaw), float(sp.yaw_rate)))


def vector_from_msg(msg: Vector3) -> tuple[float, float, float]:
    """A geometry_msgs/Vector3 as a float (x, y, z) tuple, frame unchanged."""
    return (float(msg.x), float(msg.y), float(msg.z))


def setpoint_from_msg(msg: TrajectorySetpoint) -> Setpoint:
    """The pure Setpoint of a TrajectorySetpoint message (fields copied, no checks)."""
    return Setpoint(int(msg.mode), int(msg.frame), vector_from_msg(msg.position),
                    vector_from_msg(msg.velocity), vector_from_msg(msg.acceleration),
                    int(msg.yaw_mode), float(msg.yaw), float(msg.yaw_rate))


def phone_input_from_msg(msg: PhoneCommand) -> PhoneInput:
    """The machine's PhoneInput of a vaa_msgs/PhoneCommand (velocity in {C})."""
    return PhoneInput(int(msg.mode), vector_from_msg(msg.velocity), float(msg.yaw),
                      float(msg.yaw_rate), bool(msg.yaw_lock), msg.client_id, int(msg.seq))


def pose_ned_from_bytes(data: bytes) -> tuple[np.ndarray, float | None]:
    """Serialized PoseStamped (map ENU / base_link FLU) -> (NED position [m], yaw [rad]).

    The yaw is None when the orientation is not a rotation.
    """
    msg = deserialize_message(data, PoseStamped)
    p = msg.pose.position
    position_ned = enu_to_ned((p.x, p.y, p.z))
    try:
        q_ned_frd = q_enu_flu_to_q_ned_frd(quaternion_to_np(msg.pose.orientation))
        yaw: float | None = yaw_of_quaternion(q_ned_frd)
    except ValueError:
        yaw = None
    return position_ned, yaw


def estimate_from_msg(msg: EstimatorState
                      ) -> tuple[np.ndarray, float, tuple[float, ...]] | None:
    """(NED velocity [m/s], yaw [rad], attitude FRD->NED (w, x, y, z)) of an estimate.

    None when its attitude is not near a unit quaternion (no estimate yet).
    """
    q = quaternion_to_np(msg.attitude)
    if float(q @ q) <= 0.5:
        return None
    return vector3_to_np(msg.velocity_world), yaw_of_quaternion(q), tuple(q)


def vehicle_command_msg(command: str, source: str) -> VehicleCommand:
    """vaa_msgs/VehicleCommand of a machine command (``arm``, ``disarm`` or ``kill``)."""
    return VehicleCommand(command=COMMAND_CODES[command], source=source)


def fsm_state_msg(out: FsmOutput, time_in_state: float, stamp: Any) -> FsmState:
    """vaa_msgs/FsmState of a step's output; ``time_in_state`` [s] as of ``stamp``."""
    msg = FsmState(state=out.state, name=out.name, accepted_from=out.accepted_from,
                   previous_state=out.previous_state, time_in_state=float(time_in_state),
                   message=out.message)
    msg.header.stamp = stamp
    return msg


# ------------------------------------------------------------------ phone bridge

def phone_command_msg(action: phone_core.Publish, stamp: Any) -> PhoneCommand:
    """vaa_msgs/PhoneCommand (MODE_VELOCITY, velocity in {C}) of the pilot's command."""
    msg = PhoneCommand()
    msg.header.stamp = stamp
    msg.mode = PhoneCommand.MODE_VELOCITY
    c = action.command
    msg.velocity.x, msg.velocity.y, msg.velocity.z = c.velocity_c
    msg.yaw, msg.yaw_rate, msg.yaw_lock = c.yaw, c.yaw_rate, c.yaw_lock
    msg.client_id, msg.seq = action.client_id, action.seq
    return msg


def fsm_command_msg(action: phone_core.Request, stamp: Any) -> FsmCommand:
    """vaa_msgs/FsmCommand of a button's state request."""
    msg = FsmCommand()
    msg.header.stamp = stamp
    msg.state, msg.source = action.state, action.source
    return msg


def rpy_of_wxyz(w: float, x: float, y: float, z: float) -> list[float]:
    """Roll, pitch, yaw [rad] (ZYX) of the FRD->NED quaternion (w, x, y, z)."""
    from transforms3d.euler import quat2euler

    yaw, pitch, roll = quat2euler((w, x, y, z), 'rzyx')
    return [roll, pitch, yaw]


def ned_to_heading_frame(vn: float, ve: float, vd: float, yaw: float | None) -> list[float]:
    """NED velocity -> {C} (forward, right, down): the FSM's rotate_z, inverted."""
    if yaw is None:
        return [vn, ve, vd]
    return [float(x) for x in rotate_z(-yaw, (vn, ve, vd))]


def _stamp_ns(stamp: Any) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@dataclasses.dataclass
class PhoneTelemetry:
    """The newest messages the phone page shows (written by the executor, read by the server).

    ``setpoint`` is a serialized TrajectorySetpoint (decoded only when a state goes out).
    """

    fsm: FsmState | None = None
    estimate: EstimatorState | None = None
    status: ControllerStatus | None = None
    link: LinkStatus | None = None
    setpoint: bytes | None = None


def phone_state_message(bridge: phone_core.BridgeCore, latest: PhoneTelemetry, now_ns: int
                        ) -> dict[str, Any]:
    """The page's ``state`` message at node time ``now_ns`` (docs/PHONE.md lists its fields)."""
    return {'type': 'state', 't': now_ns * 1e-9, 'pilot': bridge.pilot_name(),
            'clients': len(bridge.paired_clients()), 'deadman': bridge.deadman_active(),
            **vehicle_state_fields(latest.fsm, latest.estimate, latest.status, latest.link,
                                   latest.setpoint, now_ns)}


def vehicle_state_fields(fsm: FsmState | None, estimate: EstimatorState | None,
                         status: ControllerStatus | None, link: LinkStatus | None,
                         setpoint: bytes | None, now_ns: int) -> dict[str, Any]:
    """The vehicle part of the page's ``state`` message from the newest messages.

    ``setpoint`` is a serialized TrajectorySetpoint; ``now_ns`` the node clock
    (the estimate's ``age``). Velocities in {C} use the estimate's yaw.
    """
    out: dict[str, Any] = {}
    out['fsm'] = None if fsm is None else {
        'state': fsm.state, 'name': fsm.name, 'message': fsm.message,
        'accepted_from': fsm.accepted_from}
    yaw = None
    if estimate is not None:
        q = estimate.attitude
        roll, pitch, yaw = rpy_of_wxyz(q.w, q.x, q.y, q.z)
        v, p = estimate.velocity_world, estimate.position_world
        out['estimate'] = {
            'status': estimate.status, 'aiding': estimate.inertial_aiding,
            'position_ned': [p.x, p.y, p.z], 'velocity_ned': [v.x, v.y, v.z],
            'velocity_c': ned_to_heading_frame(v.x, v.y, v.z, yaw), 'rpy': [roll, pitch, yaw],
            'age': (now_ns - _stamp_ns(estimate.header.stamp)) * 1e-9}
    else:
        out['estimate'] = None
    out['vehicle'] = None if status is None else {
        'armed': status.armed, 'landed': status.landed, 'failsafe': status.failsafe,
        'mode': status.mode, 'message': status.message}
    out['link'] = None if link is None else {
        'up': link.link_up, 'mocap_rate': link.mocap_rate, 'latency': link.mean_latency,
        'lost': link.dropped_loss + link.dropped_link_down}
    out['desired'] = None
    if setpoint is not None:
        sp = deserialize_message(setpoint, TrajectorySetpoint)
        if sp.mode in (TrajectorySetpoint.MODE_VELOCITY,
                       TrajectorySetpoint.MODE_POSITION_VELOCITY):
            v = sp.velocity
            vc = (ned_to_heading_frame(v.x, v.y, v.z, yaw)
                  if sp.frame == TrajectorySetpoint.FRAME_WORLD and yaw is not None
                  else [v.x, v.y, v.z])
            out['desired'] = {'velocity_c': vc, 'yaw': sp.yaw}
        else:
            out['desired'] = {'velocity_c': [0.0, 0.0, 0.0], 'yaw': sp.yaw}
    return out
