"""radio_link node: the 915 MHz 3DR radio between the ground station and the vehicle.

Routes (absolute names, change them with ``-r from:=to``):

=======================  =======================  ==================  =======  ==================
from                     to                       type                QoS      rate cap
=======================  =======================  ==================  =======  ==================
/gs/mocap/pose           /uav/mocap/pose          PoseStamped         SENSOR   mocap_rate_cap
/gs/setpoint             /uav/setpoint            TrajectorySetpoint  CONTROL  none
/gs/command              /uav/command             VehicleCommand      CONTROL  none
/uav/estimator/telemetry /gs/estimator/state      EstimatorState      CONTROL  telemetry_rate_cap
/uav/control/status      /gs/control/status       ControllerStatus    CONTROL  status_rate_cap
=======================  =======================  ==================  =======  ==================

The last two routes are the telemetry back to the ground station, each capped
at 10 Hz by default: enough for a display and the ground-station FSM, and it
leaves the radio to the mocap stream. Each route is its own link channel, with
its own cap schedule: the estimator telemetry and the 20 Hz controller
status never compete for one cap. The estimator state comes from
``/uav/estimator/telemetry``, the estimator's own decimated copy of
``/uav/estimator/state`` (20 Hz, its ``telemetry_rate``), as a flight
controller chooses its telemetry stream rates on board: the radio (and the
ground) never subscribe the 200 Hz state.
``/gs/link/status`` (vaa_msgs/LinkStatus, CONTROL) reports the counters once
a second; ``mean_latency`` is NaN while nothing was delivered in the last second.

Messages are relayed as serialized CDR (raw subscriptions), so what arrives is
byte for byte what was sent: header stamps stay the measurement times. The
link itself (cap, loss, latency, jitter, outages) is :mod:`vaa_sim.link`;
its time base (the node clock, ``use_sim_time`` honoured, in seconds since
the node's first clock reading, the base of ``link_down_windows``; a clock
that jumps back starts the link over), its event-driven delivery (one timer
re-armed for the earliest in-flight message) and the parameters' texts and
ranges are :mod:`vaa_sim.relay`.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter

from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare, declare_table, descriptor
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    LinkStatus,
    TrajectorySetpoint,
    VehicleCommand,
)
from vaa_sim.conversions import link_status_message
from vaa_sim.link import (
    MOCAP_CHANNEL,
    STATUS_CHANNEL,
    TELEMETRY_CHANNEL,
    LinkError,
    LinkParams,
    PeriodicSchedule,
    RadioLink,
)
from vaa_sim.relay import LINK_PARAMETERS, LinkRelay, describe, link_params

#: channel, message type, subscribed topic, published topic, QoS.
ROUTES = (
    (MOCAP_CHANNEL, PoseStamped, '/gs/mocap/pose', '/uav/mocap/pose', SENSOR),
    ('setpoint', TrajectorySetpoint, '/gs/setpoint', '/uav/setpoint', CONTROL),
    ('command', VehicleCommand, '/gs/command', '/uav/command', CONTROL),
    (TELEMETRY_CHANNEL, EstimatorState, '/uav/estimator/telemetry', '/gs/estimator/state',
     CONTROL),
    (STATUS_CHANNEL, ControllerStatus, '/uav/control/status', '/gs/control/status', CONTROL),
)
STATUS_PERIOD_S = 1.0
STATUS_TICK_S = 0.1   # the status timer polls a PeriodicSchedule (see there for why)

class RadioLinkNode(Node):
    """Relays the ground-station and vehicle topics through an emulated radio link."""

    def __init__(self, **node_options) -> None:
        """Declare the parameters, build the link, create the routes and timers."""
        super().__init__('radio_link', **node_options)
        params, seed = self.declare_link_parameters()
        self.relay = LinkRelay(RadioLink(params, np.random.default_rng(seed)), params.rate_caps())
        self.elapsed()
        self.pubs = {}
        for channel, msg_type, source, target, qos in ROUTES:
            self.pubs[channel] = self.create_publisher(msg_type, target, qos)
            self.create_subscription(msg_type, source, partial(self.receive_callback, channel),
                                     qos, raw=True)
        self.status_pub = self.create_publisher(LinkStatus, '/gs/link/status', CONTROL)
        self.status_schedule = PeriodicSchedule(STATUS_PERIOD_S, STATUS_TICK_S)
        self.delivery_timer = self.create_timer(1.0, self.deliver_callback, autostart=False)
        self.create_timer(STATUS_TICK_S, self.status_callback)
        self.get_logger().info(describe(params, seed))

    def declare_link_parameters(self) -> tuple[LinkParams, int]:
        """Declare the parameters (read-only, with units and ranges); build LinkParams."""
        values = declare_table(self, LINK_PARAMETERS)
        # An empty array has no type in YAML or on the command line: declare the type only.
        self.declare_parameter('link_down_windows', Parameter.Type.DOUBLE_ARRAY, descriptor(
            'Outages [s since node start], flat: [start0, end0, start1, end1, ...].'))
        windows = self.get_parameter_or(
            'link_down_windows', Parameter('link_down_windows', value=[])).value
        seed = declare(self, 'seed', 0, 'Seed of the loss and jitter draws.', 0, 2**31 - 1,
                       step=1)
        return link_params(values, windows or []), seed

    def elapsed(self) -> float | None:
        """Seconds since the first clock reading; None before sim time starts."""
        t = self.relay.elapsed(self.get_clock().now().nanoseconds)
        if self.relay.jumped_back:
            self.get_logger().warning('clock jumped back: the radio link starts over')
        return t

    def receive_callback(self, channel: str, data: bytes) -> None:
        """Hand one serialized message to the link; wake up for its delivery."""
        t = self.elapsed()
        if t is None:
            return
        self.log_link_change(t)
        if self.relay.offer(channel, t, data):
            self.deliver(t)

    def deliver_callback(self) -> None:
        """Timer: publish the messages whose delivery time has come."""
        t = self.elapsed()
        if t is not None:
            self.deliver(t)

    def deliver(self, t: float) -> None:
        """Publish what is due at ``t`` (s); re-arm the timer for the next delivery."""
        for channel, data in self.relay.due(t):
            self.pubs[channel].publish(data)
        wake_ns = self.relay.wake_after_ns(t)
        if wake_ns is None:
            self.delivery_timer.cancel()
            return
        self.delivery_timer.timer_period_ns = wake_ns
        self.delivery_timer.reset()

    def log_link_change(self, t: float) -> None:
        """Log when the link goes down or comes back."""
        up = self.relay.link_change(t)
        if up:  # rclpy refuses two severities from one call site
            self.get_logger().info(f'link up again at {t:.3f} s')
        elif up is not None:
            self.get_logger().warning(f'link down at {t:.3f} s')

    def status_callback(self) -> None:
        """Timer tick: publish the link statistics when a status is due (once a second)."""
        t = self.elapsed()
        if t is None or not self.status_schedule.due(t):
            return
        self.log_link_change(t)
        stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(link_status_message(self.relay.status(t), stamp))


NODE_CLASS = RadioLinkNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the radio link until SIGINT; exit code 2 on bad parameters."""
    run_node(RadioLinkNode, 'radio_link', args, config_errors=(LinkError,))


if __name__ == '__main__':
    main()
