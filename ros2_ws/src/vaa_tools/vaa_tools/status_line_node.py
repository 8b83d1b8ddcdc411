"""The ``status_line`` node: a one-line live status of the graph on stdout (status_line.py).

Subscribes /gs/fsm/state, /uav/control/status, /uav/estimator/state,
/uav/estimator/odom and (simulation only) /sim/truth. The three 200 Hz
streams are taken raw (serialized bytes, no Python decoding per message) and
only the latest of each is decoded at the 5 Hz check: the node must not take
CPU from the flight stack it watches. Parameters: ``period``
[s] (0.2-60, default 2) between lines when something changed, ``heartbeat``
[s] (1-600, default 10) between identical lines.
"""

from __future__ import annotations

import sys

from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from vaa_common.frames import enu_to_ned
from vaa_common.qos import CONTROL, LATCHED
from vaa_common.ros_node import run_node
from vaa_msgs.msg import ControllerStatus, EstimatorState, FsmState, SimTruth
from vaa_tools.status_line import (
    Snapshot,
    Throttle,
    change_key,
    format_line,
    quaternion_angle_deg,
)


def _q(msg) -> tuple[float, float, float, float]:
    return (msg.w, msg.x, msg.y, msg.z)


class StatusLineNode(Node):
    """Collects the latest of each topic; prints through the throttle."""

    def __init__(self, **node_options) -> None:
        """Parameters, subscriptions, a 5 Hz check."""
        super().__init__('status_line', **node_options)

        def rng(text, low, high):
            return ParameterDescriptor(description=text, read_only=True, floating_point_range=[
                FloatingPointRange(from_value=low, to_value=high)])

        period = self.declare_parameter('period', 2.0, rng('[s] between changed lines',
                                                           0.2, 60.0)).value
        heartbeat = self.declare_parameter('heartbeat', 10.0, rng('[s] between same lines',
                                                                  1.0, 600.0)).value
        self.throttle = Throttle(period, heartbeat)
        self.snap = Snapshot()
        self._q_est = None
        self.create_subscription(FsmState, '/gs/fsm/state', self.on_fsm, LATCHED)
        self.create_subscription(ControllerStatus, '/uav/control/status', self.on_status,
                                 CONTROL)
        self._raw: dict[str, bytes] = {}
        for topic, cls in (('/uav/estimator/state', EstimatorState),
                           ('/uav/estimator/odom', Odometry), ('/sim/truth', SimTruth)):
            self.create_subscription(cls, topic, self._keeper(topic), CONTROL, raw=True)
        self.create_timer(0.2, self.tick)

    def _keeper(self, topic: str):
        def keep(data: bytes) -> None:
            self._raw[topic] = data
        return keep

    def on_fsm(self, msg: FsmState) -> None:
        """FSM state code and name."""
        self.snap.fsm_state, self.snap.fsm_name = int(msg.state), msg.name

    def on_status(self, msg: ControllerStatus) -> None:
        """Armed, controller mode, failsafe."""
        self.snap.armed, self.snap.control_mode = bool(msg.armed), int(msg.mode)
        self.snap.failsafe = int(msg.failsafe)

    def on_state(self, msg: EstimatorState) -> None:
        """Estimated velocity (NED) and attitude."""
        v = msg.velocity_world
        self.snap.velocity_ned = (v.x, v.y, v.z)
        self._q_est = _q(msg.attitude)

    def on_odom(self, msg: Odometry) -> None:
        """Estimated position (map ENU -> NED)."""
        p = msg.pose.pose.position
        self.snap.position_ned = tuple(float(c) for c in enu_to_ned((p.x, p.y, p.z)))

    def on_truth(self, msg: SimTruth) -> None:
        """Attitude error of the estimate against the simulator's truth."""
        if self._q_est is not None:
            self.snap.attitude_error_deg = quaternion_angle_deg(self._q_est, _q(msg.attitude))

    def tick(self) -> None:
        """Decode the latest of the raw streams, then print when due."""
        raw = self._raw
        if '/uav/estimator/state' in raw:
            self.on_state(deserialize_message(raw['/uav/estimator/state'], EstimatorState))
        if '/uav/estimator/odom' in raw:
            self.on_odom(deserialize_message(raw['/uav/estimator/odom'], Odometry))
        if '/sim/truth' in raw:
            self.on_truth(deserialize_message(raw['/sim/truth'], SimTruth))
        if self.throttle.due(self.get_clock().now().nanoseconds * 1e-9, change_key(self.snap)):
            print(format_line(self.snap), file=sys.stdout, flush=True)


def main(args=None) -> None:
    """Run until SIGINT."""
    run_node(StatusLineNode, 'status_line', args)


if __name__ == '__main__':
    main()
