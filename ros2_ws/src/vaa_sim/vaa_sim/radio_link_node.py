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
link itself (cap, loss, latency, jitter, outages) is :mod:`vaa_sim.link`.
Time is the node clock (``use_sim_time`` honoured) in seconds since the
node's first clock reading, the base of ``link_down_windows``; if that clock
jumps back (a simulation restarted) the link starts over.

Delivery is event driven: one timer on the node clock is re-armed for the
earliest in-flight message (and cancelled when none is in flight), so each
message goes out at its delivery time, not on the next tick of a fixed
poll. An rclpy timer polling at 1 kHz costs about a quarter of a CPU core
on its own (measured: 26-30 % with an empty callback); this costs one
callback per delivered message.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_node import run_node
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    LinkStatus,
    TrajectorySetpoint,
    VehicleCommand,
)
from vaa_sim.link import (
    MOCAP_CHANNEL,
    STATUS_CHANNEL,
    TELEMETRY_CHANNEL,
    LinkError,
    LinkParams,
    PeriodicSchedule,
    RadioLink,
    windows_from_flat,
)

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

_DEFAULTS = LinkParams()
#: parameter, default, description, range.
FLOAT_PARAMETERS = (
    ('latency', _DEFAULTS.latency_s, 'Mean one-way delay [s].', 0.0, 1.0),
    ('jitter', _DEFAULTS.jitter_s,
     'Half-width of the uniform delay spread [s]; per-topic order is kept.', 0.0, 0.5),
    ('loss_probability', _DEFAULTS.loss_probability,
     'Probability that a message passing the rate cap is lost [-].', 0.0, 1.0),
    ('mocap_rate_cap', _DEFAULTS.mocap_rate_cap_hz,
     'Highest forwarded mocap rate [Hz] (40 Hz: the 3DR radio of the paper).', 0.1, 1000.0),
    ('telemetry_rate_cap', _DEFAULTS.telemetry_rate_cap_hz,
     'Highest forwarded /uav/estimator/state rate to the ground [Hz].', 0.1, 1000.0),
    ('status_rate_cap', _DEFAULTS.status_rate_cap_hz,
     'Highest forwarded /uav/control/status rate to the ground [Hz] (it is sent at 20 Hz).',
     0.1, 1000.0),
)


class RadioLinkNode(Node):
    """Relays the ground-station and vehicle topics through an emulated radio link."""

    def __init__(self, **node_options) -> None:
        """Declare the parameters, build the link, create the routes and timers."""
        super().__init__('radio_link', **node_options)
        params, seed = self.declare_link_parameters()
        self.link = RadioLink(params, np.random.default_rng(seed))
        self.caps = params.rate_caps()
        self.start_ns: int | None = None
        self.last_ns = 0
        self.was_up = True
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
        self.get_logger().info(
            f'radio link: latency {params.latency_s * 1e3:.1f} +- {params.jitter_s * 1e3:.1f} ms, '
            f'loss {params.loss_probability:.2f}, mocap cap {params.mocap_rate_cap_hz:g} Hz, '
            f'telemetry cap {params.telemetry_rate_cap_hz:g} Hz, '
            f'status cap {params.status_rate_cap_hz:g} Hz, '
            f'{len(params.link_down_windows)} link-down window(s), seed {seed}')

    def declare_link_parameters(self) -> tuple[LinkParams, int]:
        """Declare the parameters (read-only, with units and ranges); build LinkParams."""
        values = {}
        for name, default, description, low, high in FLOAT_PARAMETERS:
            descriptor = ParameterDescriptor(
                description=description, read_only=True,
                floating_point_range=[FloatingPointRange(from_value=low, to_value=high)])
            values[name] = self.declare_parameter(name, default, descriptor).value
        windows_descriptor = ParameterDescriptor(
            description='Outages [s since node start], flat: [start0, end0, start1, end1, ...].',
            read_only=True)
        # An empty array has no type in YAML or on the command line: declare the type only.
        self.declare_parameter('link_down_windows', Parameter.Type.DOUBLE_ARRAY,
                               windows_descriptor)
        windows = self.get_parameter_or(
            'link_down_windows', Parameter('link_down_windows', value=[])).value
        seed = self.declare_parameter('seed', 0, ParameterDescriptor(
            description='Seed of the loss and jitter draws.', read_only=True,
            integer_range=[IntegerRange(from_value=0, to_value=2**31 - 1, step=1)])).value
        params = LinkParams(
            latency_s=values['latency'], jitter_s=values['jitter'],
            loss_probability=values['loss_probability'],
            mocap_rate_cap_hz=values['mocap_rate_cap'],
            telemetry_rate_cap_hz=values['telemetry_rate_cap'],
            status_rate_cap_hz=values['status_rate_cap'],
            link_down_windows=windows_from_flat(windows or []))
        return params, seed

    def elapsed(self) -> float | None:
        """Seconds since the first clock reading; None before sim time starts."""
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == 0:
            return None  # use_sim_time and no /clock yet
        if self.start_ns is None or now_ns < self.last_ns:
            if self.start_ns is not None:
                self.get_logger().warning('clock jumped back: the radio link starts over')
                self.link.reset()
            self.start_ns = now_ns
        self.last_ns = now_ns
        return (now_ns - self.start_ns) * 1e-9

    def receive_callback(self, channel: str, data: bytes) -> None:
        """Hand one serialized message to the link; wake up for its delivery."""
        t = self.elapsed()
        if t is None:
            return
        self.log_link_change(t)
        if self.link.offer(channel, t, data, self.caps.get(channel)):
            self.deliver(t)

    def deliver_callback(self) -> None:
        """Timer: publish the messages whose delivery time has come."""
        t = self.elapsed()
        if t is not None:
            self.deliver(t)

    def deliver(self, t: float) -> None:
        """Publish what is due at ``t`` (s); re-arm the timer for the next delivery."""
        for channel, data in self.link.due(t):
            self.pubs[channel].publish(data)
        next_t = self.link.next_delivery()
        if next_t is None:
            self.delivery_timer.cancel()
            return
        self.delivery_timer.timer_period_ns = max(1, math.ceil((next_t - t) * 1e9))
        self.delivery_timer.reset()

    def log_link_change(self, t: float) -> None:
        """Log when the link goes down or comes back."""
        up = self.link.link_up(t)
        if up != self.was_up:
            self.was_up = up
            if up:  # rclpy refuses two severities from one call site
                self.get_logger().info(f'link up again at {t:.3f} s')
            else:
                self.get_logger().warning(f'link down at {t:.3f} s')

    def status_callback(self) -> None:
        """Timer tick: publish the link statistics when a status is due (once a second)."""
        t = self.elapsed()
        if t is None or not self.status_schedule.due(t):
            return
        self.log_link_change(t)
        counters = self.link.counters()
        msg = LinkStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.link_up = self.link.link_up(t)
        msg.forwarded = counters.forwarded
        msg.dropped_loss = counters.dropped_loss
        msg.dropped_rate_cap = counters.dropped_rate_cap
        msg.dropped_link_down = counters.dropped_link_down
        msg.mean_latency = self.link.mean_latency(t)
        msg.mocap_rate = self.link.mocap_rate(t)
        self.status_pub.publish(msg)


NODE_CLASS = RadioLinkNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the radio link until SIGINT; exit code 2 on bad parameters."""
    run_node(RadioLinkNode, 'radio_link', args, config_errors=(LinkError,))


if __name__ == '__main__':
    main()
