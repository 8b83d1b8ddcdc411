"""The ``radio_link`` node's rules around :class:`vaa_sim.link.RadioLink` (pure).

What the node adds to the link model, without ROS:

* **The time base.** The link runs on seconds since the node's first clock
  reading (the base of ``link_down_windows``). A reading of 0 ns means
  ``use_sim_time`` and no ``/clock`` yet: no time, nothing is relayed. A
  reading earlier than the previous one (a simulation restarted) starts the
  link over from that reading (:attr:`LinkRelay.jumped_back`).
* **Link changes.** :meth:`LinkRelay.link_change` says when the link went
  down or came back since the last look, for the node to log once.
* **Wake-ups.** Delivery is event driven: :meth:`LinkRelay.wake_after_ns`
  is how long the node's one timer sleeps until the earliest in-flight
  message is due (None: nothing in flight, the timer is cancelled), so each
  message goes out at its delivery time, not on the next tick of a fixed
  poll. An rclpy timer polling at 1 kHz costs about a quarter of a CPU core
  on its own (measured: 26-30 % with an empty callback); this costs one
  callback per delivered message.
* **Status.** :meth:`LinkRelay.status` gathers the counters and rates of
  ``vaa_msgs/LinkStatus``.
* **Parameters.** :data:`LINK_PARAMETERS` holds the text and range of each
  float parameter; :func:`link_params` builds :class:`LinkParams` from their
  values.

Clock readings are passed in as integer nanoseconds; no clocks, no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from vaa_sim.link import LinkParams, RadioLink, windows_from_flat

_DEFAULTS = LinkParams()
#: the node's float parameters: name, default, description (``ros2 param describe``), range.
LINK_PARAMETERS = (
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


def link_params(values: Mapping[str, float], windows_flat: Sequence[float]) -> LinkParams:
    """The link parameters of the node's parameter values (by name) and its flat outages [s].

    Raises:
        LinkError: A value out of its range or malformed windows (:class:`LinkParams`).
    """
    return LinkParams(
        latency_s=values['latency'], jitter_s=values['jitter'],
        loss_probability=values['loss_probability'],
        mocap_rate_cap_hz=values['mocap_rate_cap'],
        telemetry_rate_cap_hz=values['telemetry_rate_cap'],
        status_rate_cap_hz=values['status_rate_cap'],
        link_down_windows=windows_from_flat(windows_flat))


def describe(params: LinkParams, seed: int) -> str:
    """The node's start-up line: delays in ms, loss, caps, outages and the seed."""
    return (f'radio link: latency {params.latency_s * 1e3:.1f} +- {params.jitter_s * 1e3:.1f} '
            f'ms, loss {params.loss_probability:.2f}, mocap cap {params.mocap_rate_cap_hz:g} Hz, '
            f'telemetry cap {params.telemetry_rate_cap_hz:g} Hz, '
            f'status cap {params.status_rate_cap_hz:g} Hz, '
            f'{len(params.link_down_windows)} link-down window(s), seed {seed}')


@dataclass(frozen=True)
class LinkFigures:
    """The link's state at one time: the fields of ``vaa_msgs/LinkStatus`` but the stamp."""

    link_up: bool
    forwarded: int          # messages delivered since the start, every channel (count)
    dropped_loss: int       # lost in the air (count)
    dropped_rate_cap: int   # refused by a channel's rate cap (count)
    dropped_link_down: int  # offered or due inside a link-down window (count)
    mean_latency: float     # [s] over the link's statistics window; NaN when none delivered
    mocap_rate: float       # [Hz] delivered mocap messages over that window


class LinkRelay:
    """A :class:`RadioLink` on the node's clock: time base, link changes, wake-ups, status.

    Args:
        link: The link model (its parameters and random generator already set).
        caps: Rate cap [Hz] per channel (:meth:`vaa_sim.link.LinkParams.rate_caps`);
            a channel without one is not capped.
    """

    def __init__(self, link: RadioLink, caps: Mapping[str, float]) -> None:
        """Start with no time base and the link up."""
        self.link = link
        self.caps = dict(caps)
        self.start_ns: int | None = None
        self.last_ns = 0
        self.was_up = True
        #: whether the last :meth:`elapsed` found the clock gone back (the link started over)
        self.jumped_back = False

    def elapsed(self, now_ns: int) -> float | None:
        """Seconds since the first clock reading ``now_ns`` [ns]; None before sim time starts."""
        self.jumped_back = False
        if now_ns == 0:
            return None  # use_sim_time and no /clock yet
        if self.start_ns is None or now_ns < self.last_ns:
            if self.start_ns is not None:
                self.jumped_back = True
                self.link.reset()
            self.start_ns = now_ns
        self.last_ns = now_ns
        return (now_ns - self.start_ns) * 1e-9

    def link_change(self, t: float) -> bool | None:
        """The link's new state at ``t`` [s] when it changed since the last look, else None."""
        up = self.link.link_up(t)
        if up == self.was_up:
            return None
        self.was_up = up
        return up

    def offer(self, channel: str, t: float, payload: object) -> bool:
        """Hand one message of ``channel`` to the link at ``t`` [s]; True when it is in flight."""
        return self.link.offer(channel, t, payload, self.caps.get(channel))

    def due(self, t: float) -> list[tuple[str, object]]:
        """The ``(channel, payload)`` pairs whose delivery time has come at ``t`` [s]."""
        return self.link.due(t)

    def wake_after_ns(self, t: float) -> int | None:
        """[ns] from ``t`` [s] to the next delivery (at least 1); None: nothing in flight."""
        next_t = self.link.next_delivery()
        if next_t is None:
            return None
        return max(1, math.ceil((next_t - t) * 1e9))

    def status(self, t: float) -> LinkFigures:
        """The counters since the start and the recent rates at ``t`` [s]."""
        counters = self.link.counters()
        return LinkFigures(
            link_up=self.link.link_up(t), forwarded=counters.forwarded,
            dropped_loss=counters.dropped_loss, dropped_rate_cap=counters.dropped_rate_cap,
            dropped_link_down=counters.dropped_link_down,
            mean_latency=self.link.mean_latency(t), mocap_rate=self.link.mocap_rate(t))
