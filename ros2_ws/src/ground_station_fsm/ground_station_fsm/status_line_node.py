"""The ``status_line`` node: a one-line live status of the graph on stdout (status_line.py).

It hears the vehicle as the ground station does, through the radio, and never
subscribes a 200 Hz stream (it must not take CPU from the flight stack it
watches):

=======================  ================  =========  =======  =====================
topic                    type              rate       QoS      use
=======================  ================  =========  =======  =====================
/gs/fsm/state            FsmState          on change  LATCHED  state code and name
/gs/control/status       ControllerStatus  10 Hz      CONTROL  armed, mode, failsafe
/gs/estimator/state      EstimatorState    10 Hz      CONTROL  position, speed, attitude
/sim/truth/low_rate      SimTruth          20 Hz      CONTROL  attitude error
/sim/status              SimStatus         2 Hz       CONTROL  real time, referee
=======================  ================  =========  =======  =====================

The last two exist in simulation only. The position and speed are the
estimator's (``position_world``, ``velocity_world``, NED), as the ground
station receives them over the radio. The estimates and the truth samples
are kept (stamp, attitude) for
about 1.6 s; at each check the newest estimate that two truth samples
bracket is scored against the truth slerped to its stamp
(status_line.attitude_error_deg); until one is, the previous error stays. A
stamp going back (a simulation restarted) empties its buffer.
Parameters: ``period`` [s] (0.2-60, default 2) between lines when something
changed, ``heartbeat`` [s] (1-600, default 10) between identical lines.
"""

from __future__ import annotations

import sys
from collections import deque

from rclpy.node import Node

from ground_station_fsm.status_line import (
    Snapshot,
    Stamped,
    Throttle,
    attitude_error_deg,
    change_key,
    format_line,
)
from vaa_common.qos import CONTROL, LATCHED
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_msgs.msg import ControllerStatus, EstimatorState, FsmState, SimStatus, SimTruth

#: estimates (10 Hz) and truth samples (20 Hz) kept: about 1.6 s of each.
ESTIMATES_KEPT = 16
TRUTH_KEPT = 32


def _q(msg) -> tuple[float, float, float, float]:
    return (msg.w, msg.x, msg.y, msg.z)


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _append(buffer: deque[Stamped], sample: Stamped) -> None:
    """Append in stamp order; a stamp going back starts the buffer over."""
    if buffer and sample[0] < buffer[-1][0]:
        buffer.clear()
    buffer.append(sample)


class StatusLineNode(Node):
    """Collects the latest of each topic; prints through the throttle."""

    def __init__(self, **node_options) -> None:
        """Parameters, subscriptions, a 5 Hz check."""
        super().__init__('status_line', **node_options)

        period = declare(self, 'period', 2.0, '[s] between changed lines', 0.2, 60.0)
        heartbeat = declare(self, 'heartbeat', 10.0, '[s] between same lines', 1.0, 600.0)
        self.throttle = Throttle(period, heartbeat)
        self.snap = Snapshot()
        self.estimates: deque[Stamped] = deque(maxlen=ESTIMATES_KEPT)
        self.truth: deque[Stamped] = deque(maxlen=TRUTH_KEPT)
        self.create_subscription(FsmState, '/gs/fsm/state', self.on_fsm, LATCHED)
        self.create_subscription(ControllerStatus, '/gs/control/status', self.on_status,
                                 CONTROL)
        self.create_subscription(EstimatorState, '/gs/estimator/state', self.on_state, CONTROL)
        self.create_subscription(SimTruth, '/sim/truth/low_rate', self.on_truth, CONTROL)
        self.create_subscription(SimStatus, '/sim/status', self.on_sim_status, CONTROL)
        self.create_timer(0.2, self.tick)

    def on_fsm(self, msg: FsmState) -> None:
        """FSM state code and name."""
        self.snap.fsm_state, self.snap.fsm_name = int(msg.state), msg.name

    def on_status(self, msg: ControllerStatus) -> None:
        """Armed, controller mode, failsafe."""
        self.snap.armed, self.snap.control_mode = bool(msg.armed), int(msg.mode)
        self.snap.failsafe = int(msg.failsafe)

    def on_state(self, msg: EstimatorState) -> None:
        """Estimated position and velocity (NED); the attitude is kept for scoring."""
        v, p = msg.velocity_world, msg.position_world
        self.snap.velocity_ned = (v.x, v.y, v.z)
        self.snap.position_ned = (p.x, p.y, p.z)
        _append(self.estimates, (_stamp_s(msg), _q(msg.attitude)))

    def on_truth(self, msg: SimTruth) -> None:
        """Keep the simulator's true attitude with its stamp (an IMU sample time)."""
        _append(self.truth, (_stamp_s(msg), _q(msg.attitude)))

    def on_sim_status(self, msg: SimStatus) -> None:
        """Real-time factor, missed control periods, the referee's verdict."""
        self.snap.real_time_factor = float(msg.real_time_factor)
        self.snap.sim_mode = int(msg.mode)
        self.snap.periods_missed_recent = int(msg.periods_missed_recent)
        self.snap.unsafe, self.snap.unsafe_message = bool(msg.unsafe), msg.message

    def tick(self) -> None:
        """Score the attitude, then print when due."""
        error = attitude_error_deg(self.estimates, self.truth)
        if error is not None:
            self.snap.attitude_error_deg = error
        if self.throttle.due(self.get_clock().now().nanoseconds * 1e-9, change_key(self.snap)):
            print(format_line(self.snap), file=sys.stdout, flush=True)


NODE_CLASS = StatusLineNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run until SIGINT."""
    run_node(StatusLineNode, 'status_line', args)


if __name__ == '__main__':
    main()
