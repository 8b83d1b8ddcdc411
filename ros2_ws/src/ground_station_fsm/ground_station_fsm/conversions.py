"""The ground-station FSM's message encoding (the ROS boundary of its pure cores).

``SetpointEncoder`` serializes a :class:`~ground_station_fsm.trajectories.Setpoint`
(NED/FRD, SI units) as a ``vaa_msgs/TrajectorySetpoint`` with ``frame_id``
``ned``, packed with :class:`vaa_common.ros_cdr.CdrPacker`: building the Python
message and letting rclpy convert it cost 12 % of the node's CPU at 50 Hz.
"""

from __future__ import annotations

from ground_station_fsm.trajectories import Setpoint
from vaa_common.ros_cdr import CdrPacker
from vaa_msgs.msg import TrajectorySetpoint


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
