"""What the Foxglove live view carries (pure): the topics, their types, the derived setpoint pose.

``foxglove_bridge_node`` serves these to the Foxglove app through the
``foxglove-sdk`` WebSocket server, as CDR with the ``ros2msg`` schemas rosbag2
embeds, so the layout ``docs/foxglove/vaa.json`` works the same on a live graph
and on a recorded bag. A ROS topic is subscribed only while a Foxglove client
subscribes to its channel: with no viewer the bridge costs the graph nothing
but its process.

``/foxglove/setpoint_pose`` is derived (there is no pose topic of the setpoint):
the position and yaw of ``/uav/setpoint`` (NED, yaw about down) as a
geometry_msgs/PoseStamped in ``map`` (ENU, FLU body), converted by
``vaa_common.frames``, so the 3D panel draws it next to the vehicle.
"""

from __future__ import annotations

import math

from vaa_common.frames import ned_to_enu, q_ned_frd_to_q_enu_flu

#: topic -> type of every topic the layout shows (the ground station's view, the
#: vehicle's estimator and controller, and the simulator's truth when there is one)
TOPICS: dict[str, str] = {
    '/uav/estimator/odom': 'nav_msgs/msg/Odometry',
    '/uav/estimator/state': 'vaa_msgs/msg/EstimatorState',
    '/sim/truth/odom': 'nav_msgs/msg/Odometry',
    '/sim/truth': 'vaa_msgs/msg/SimTruth',
    '/uav/setpoint': 'vaa_msgs/msg/TrajectorySetpoint',
    '/gs/fsm/state': 'vaa_msgs/msg/FsmState',
    '/gs/control/status': 'vaa_msgs/msg/ControllerStatus',
    '/gs/link/status': 'vaa_msgs/msg/LinkStatus',
    '/sim/status': 'vaa_msgs/msg/SimStatus',
}
SETPOINT_POSE = '/foxglove/setpoint_pose'
SETPOINT_POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
DEFAULT_PORT = 8790          # the phone page takes 8765-8785
MAX_RATE_HZ = 50.0           # default: at most this many messages per second per topic


def setpoint_pose_enu(position_ned: tuple[float, float, float], yaw: float
                      ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """(position ENU [m], q_enu_flu (w, x, y, z)) of a setpoint's NED position and yaw [rad]."""
    q_ned_frd = (math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0))
    position = tuple(float(v) for v in ned_to_enu(position_ned))
    q = tuple(float(v) for v in q_ned_frd_to_q_enu_flu(q_ned_frd))
    return (position[0], position[1], position[2]), (q[0], q[1], q[2], q[3])


class RateLimit:
    """Lets through at most ``rate_hz`` per second (0 or less: everything)."""

    def __init__(self, rate_hz: float) -> None:
        """``rate_hz``: messages per second."""
        self.period = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self._next = -math.inf

    def allow(self, now: float) -> bool:
        """Whether a message at ``now`` [s] goes through."""
        if now < self._next:
            return False
        self._next = max(now, self._next) + self.period
        return True
