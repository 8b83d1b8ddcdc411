"""Emulation of the ground station <-> vehicle radio link (pure core of ``radio_link``).

In Bangura et al. (ACRA 2015) the ground station forwards the Vicon pose,
the setpoints and the commands to the PX4 over a 915 MHz 3DR radio whose
throughput caps the mocap stream at 40 Hz; telemetry flows back over the same
radio. :class:`RadioLink` reproduces what that link does to a message stream,
channel by channel (a channel is one topic: ``mocap``, ``setpoint``, ...). Each
channel has its own rate-cap schedule, FIFO and counters, so two topics never
compete for one cap: the vehicle's estimator state (``telemetry``) and its
controller status (``status``) each get their own (:meth:`LinkParams.rate_caps`).

1. **Link down.** A message offered inside a link-down window, or whose
   delivery would fall inside one, is dropped (``dropped_link_down``).
2. **Rate cap.** A channel with a cap of ``f`` Hz sends at most ``f``
   messages a second. The cap is a schedule with period ``T = 1/f``: a
   message is accepted when ``t >= next_allowed`` and
   ``t >= last_accepted + T/2``, and then
   ``next_allowed = max(next_allowed, t - T) + T``. In steady state the
   schedule advances by exactly ``T`` whatever the input rate, so a 100 Hz
   input gives 40.0 Hz, not the 33 or 50 Hz that "at least T since the
   last accepted message" or rounding to whole input periods would give.
   The ``t - T`` floor stops credit from piling up while the input is quiet
   (a token bucket two tokens deep, the least depth that is exact for every
   input rate above the cap), and the ``T/2`` spacing keeps the one extra
   message a pause allows from following its predecessor at once. So no one-second
   window holds more than ``f + 1`` messages. Dropped: ``dropped_rate_cap``.
3. **Loss.** An accepted message is lost in the air with probability
   ``loss_probability`` (``dropped_loss``); it has used its radio slot, so
   with a 40 Hz cap and 30 % loss 28 Hz arrive.
4. **Latency and jitter.** The delay is ``latency_s + u * jitter_s`` with
   ``u`` uniform in ``[-1, 1]``, floored at zero. A channel is a FIFO, like
   the radio's serial stream: a message is never delivered before an earlier
   one of its channel (``delivery = max(t + delay, previous delivery)``),
   which keeps every delay within ``[max(0, latency - jitter),
   latency + jitter]``.

Time ``t`` is float seconds on one time base of the caller's choosing (the
node uses seconds since its start, so that link-down windows are relative to
it) and must not go backwards (:meth:`RadioLink.reset` starts over).
Randomness comes from the injected ``numpy.random.Generator``: two
draws per message that passes the rate cap, so the same seed and the same
input give the same outcome. No clocks, no I/O, no ROS.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: Channel whose delivered rate :meth:`RadioLink.mocap_rate` reports.
MOCAP_CHANNEL = 'mocap'
#: Vehicle -> ground estimator state.
TELEMETRY_CHANNEL = 'telemetry'
#: Vehicle -> ground controller status.
STATUS_CHANNEL = 'status'

#: Slack (s) on the rate-cap comparison, so that float sums landing a few ulps
#: after an input sample do not push acceptance to the next sample.
_TIME_EPSILON = 1e-9


class LinkError(ValueError):
    """An invalid link parameter or call (bad value, time going backwards)."""


def _finite(name: str, value: object) -> float:
    """``value`` as a float, or LinkError if it is not a finite real number."""
    if isinstance(value, bool):
        raise LinkError(f'{name} must be a number, got {value!r}')
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise LinkError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(number):
        raise LinkError(f'{name} must be finite, got {value!r}')
    return number


def _positive(name: str, value: object) -> float:
    """``value`` as a float, or LinkError if it is not finite and > 0."""
    number = _finite(name, value)
    if number <= 0:
        raise LinkError(f'{name} must be > 0, got {value!r}')
    return number


def windows_from_flat(flat: Sequence[float]) -> tuple[tuple[float, float], ...]:
    """Pair a flat ``[start0, end0, start1, end1, ...]`` list (s) into windows.

    Args:
        flat: Window bounds in seconds, an even number of them.

    Returns:
        The ``(start_s, end_s)`` pairs, in the given order.

    Raises:
        LinkError: If the list has an odd length.
    """
    values = list(flat)
    if len(values) % 2:
        raise LinkError(
            f'link_down_windows needs pairs [start0, end0, start1, end1, ...], '
            f'got {len(values)} values')
    return tuple((float(values[i]), float(values[i + 1])) for i in range(0, len(values), 2))


class PeriodicSchedule:
    """Says when a periodic report is due, polled from a faster tick.

    A report is due at the first poll at or after its due time (within half a
    tick), then every ``period_s`` after that due time, so the spacing stays
    ``period_s`` however late a poll was; after a gap longer than a period it
    restarts from the poll. Used by the radio link's status, because rclpy's
    EventsExecutor (7.1.6) can dispatch a timer twice in a process that
    re-arms another timer, and the second ``rcl_timer_call`` then skips the
    next period: a skipped tick only delays a report by one tick.
    """

    def __init__(self, period_s: float, tick_s: float) -> None:
        """Report every ``period_s`` (s), polled every ``tick_s`` (s), 0 < tick <= period."""
        if not 0.0 < tick_s <= period_s:
            raise LinkError(f'need 0 < tick ({tick_s}) <= period ({period_s})')
        self.period_s = period_s
        self.slack_s = 0.5 * tick_s
        self.next_s: float | None = None

    def due(self, t: float) -> bool:
        """True when the report of time ``t`` (s) should go out now."""
        if self.next_s is None or t < self.next_s - self.period_s - self.slack_s:
            self.next_s = t                      # the first poll, or time went back
        if t < self.next_s - self.slack_s:
            return False
        self.next_s += self.period_s
        if self.next_s <= t:                     # a gap longer than a period
            self.next_s = t + self.period_s
        return True


@dataclass(frozen=True)
class LinkParams:
    """Parameters of the emulated radio link, validated on construction.

    Attributes:
        latency_s: Mean one-way delay (s), >= 0.
        jitter_s: Half-width of the uniform delay spread (s), >= 0; the delay
            is floored at zero.
        loss_probability: Probability that an accepted message is lost, in [0, 1].
        mocap_rate_cap_hz: Highest mocap rate the radio carries (Hz), > 0;
            40 Hz for the paper's 3DR radio.
        telemetry_rate_cap_hz: Highest rate of the vehicle -> ground estimator
            state (Hz), > 0; 10 Hz is plenty for a display and leaves the
            radio's throughput to the mocap stream.
        status_rate_cap_hz: Highest rate of the vehicle -> ground controller
            status (Hz), > 0; the controller sends 20 Hz, 10 Hz keeps a state
            change within 0.1 s at the ground and halves its share of the radio.
        link_down_windows: ``(start_s, end_s)`` intervals (s, on the caller's
            time base) during which nothing gets through; ``start_s < end_s``.

    Raises:
        LinkError: On a value out of range, a non-number, NaN or Inf.
    """

    latency_s: float = 0.010
    jitter_s: float = 0.002
    loss_probability: float = 0.0
    mocap_rate_cap_hz: float = 40.0
    telemetry_rate_cap_hz: float = 10.0
    status_rate_cap_hz: float = 10.0
    link_down_windows: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        """Check every field and normalise the windows to a tuple of float pairs."""
        rules = (
            ('latency_s', lambda v: v >= 0, '>= 0'),
            ('jitter_s', lambda v: v >= 0, '>= 0'),
            ('loss_probability', lambda v: 0 <= v <= 1, 'in [0, 1]'),
            ('mocap_rate_cap_hz', lambda v: v > 0, '> 0'),
            ('telemetry_rate_cap_hz', lambda v: v > 0, '> 0'),
            ('status_rate_cap_hz', lambda v: v > 0, '> 0'),
        )
        for name, ok, rule in rules:
            value = _finite(name, getattr(self, name))
            if not ok(value):
                raise LinkError(f'{name} must be {rule}, got {value!r}')
            object.__setattr__(self, name, value)
        windows = []
        for i, window in enumerate(self.link_down_windows):
            try:
                start, end = window
            except (TypeError, ValueError):
                raise LinkError(
                    f'link_down_windows[{i}] must be a (start_s, end_s) pair, '
                    f'got {window!r}') from None
            start = _finite(f'link_down_windows[{i}] start', start)
            end = _finite(f'link_down_windows[{i}] end', end)
            if not start < end:
                raise LinkError(
                    f'link_down_windows[{i}] must have start < end, got ({start}, {end})')
            windows.append((start, end))
        object.__setattr__(self, 'link_down_windows', tuple(windows))

    def rate_caps(self) -> dict[str, float]:
        """The capped channels and their caps (Hz); a channel not listed has no cap."""
        return {MOCAP_CHANNEL: self.mocap_rate_cap_hz,
                TELEMETRY_CHANNEL: self.telemetry_rate_cap_hz,
                STATUS_CHANNEL: self.status_rate_cap_hz}


@dataclass
class ChannelCounters:
    """What happened to the messages of one channel since the start (counts)."""

    offered: int = 0
    forwarded: int = 0
    dropped_loss: int = 0
    dropped_rate_cap: int = 0
    dropped_link_down: int = 0


@dataclass
class _Channel:
    counters: ChannelCounters = field(default_factory=ChannelCounters)
    next_allowed: float = -math.inf   # rate-cap schedule (s)
    last_accepted: float = -math.inf  # rate cap: last message through (s)
    last_delivery: float = -math.inf  # FIFO: no delivery before this (s)
    delivered_at: deque[float] = field(default_factory=deque)  # recent deliveries (s)


class RadioLink:
    """Rate cap, loss, latency, jitter and outages of the radio, per channel.

    Args:
        params: Validated link parameters.
        rng: Source of the loss and jitter draws (inject a seeded one).
        stats_window_s: Window (s) of :meth:`mean_latency` and :meth:`delivered_rate`.

    Raises:
        LinkError: If ``stats_window_s`` is not a positive finite number.
    """

    def __init__(self, params: LinkParams, rng: np.random.Generator,
                 stats_window_s: float = 1.0) -> None:
        """Create an idle link; see the class docstring for the arguments."""
        self.stats_window_s = _positive('stats_window_s', stats_window_s)
        self.params = params
        self._rng = rng
        self.reset()

    def reset(self) -> None:
        """Forget in-flight messages, schedules, statistics and counters (time restarts)."""
        self._channels: dict[str, _Channel] = {}
        self._queue: list[tuple[float, int, str, float, object]] = []
        self._seq = 0
        self._latest_t = -math.inf
        self._latencies: deque[tuple[float, float]] = deque()  # (delivery s, latency s)

    # ---- traffic ----------------------------------------------------------------------

    def offer(self, channel: str, t: float, payload: object,
              rate_cap_hz: float | None = None) -> bool:
        """Hand a message to the radio at time ``t`` (s).

        Args:
            channel: Stream name; caps, order and counters are per channel.
            t: Time the message reaches the radio (s).
            payload: Delivered unchanged by :meth:`due`.
            rate_cap_hz: Highest rate of this channel (Hz, > 0), or None for no cap.

        Returns:
            True if the message is on its way, False if it was dropped (link
            down, rate cap or loss; the matching counter is incremented).

        Raises:
            LinkError: On a non-finite or backwards ``t`` or a cap that is not > 0.
        """
        t = self._advance(t)
        if rate_cap_hz is not None:
            rate_cap_hz = _positive('rate_cap_hz', rate_cap_hz)
        ch = self._channel(channel)
        ch.counters.offered += 1
        if not self.link_up(t):
            ch.counters.dropped_link_down += 1
            return False
        if rate_cap_hz is not None:
            period = 1.0 / rate_cap_hz
            if (t < ch.next_allowed - _TIME_EPSILON
                    or t < ch.last_accepted + 0.5 * period - _TIME_EPSILON):
                ch.counters.dropped_rate_cap += 1
                return False
            ch.next_allowed = max(ch.next_allowed, t - period) + period
            ch.last_accepted = t
        lost = self._rng.random() < self.params.loss_probability
        spread = self._rng.uniform(-1.0, 1.0) * self.params.jitter_s
        if lost:
            ch.counters.dropped_loss += 1
            return False
        delivery = max(t + max(0.0, self.params.latency_s + spread), ch.last_delivery)
        if not self.link_up(delivery):
            ch.counters.dropped_link_down += 1
            return False
        ch.last_delivery = delivery
        heapq.heappush(self._queue, (delivery, self._seq, channel, t, payload))
        self._seq += 1
        return True

    def due(self, t: float) -> list[tuple[str, object]]:
        """Take the messages whose delivery time is ``<= t`` (s).

        Args:
            t: Current time (s).

        Returns:
            ``(channel, payload)`` pairs in delivery order (ties in offer order).

        Raises:
            LinkError: On a non-finite or backwards ``t``.
        """
        t = self._advance(t)
        out: list[tuple[str, object]] = []
        while self._queue and self._queue[0][0] <= t:
            delivery, _, channel, offered_t, payload = heapq.heappop(self._queue)
            ch = self._channels[channel]
            ch.counters.forwarded += 1
            ch.delivered_at.append(delivery)
            self._latencies.append((delivery, delivery - offered_t))
            out.append((channel, payload))
        self._prune(t)
        return out

    # ---- state and statistics ---------------------------------------------------------

    def link_up(self, t: float) -> bool:
        """Whether ``t`` (s) lies outside every link-down window ``[start, end)``."""
        return not any(start <= t < end for start, end in self.params.link_down_windows)

    @property
    def in_flight(self) -> int:
        """Messages accepted and not yet delivered."""
        return len(self._queue)

    def next_delivery(self) -> float | None:
        """Delivery time (s) of the earliest in-flight message, None when none is in flight."""
        return self._queue[0][0] if self._queue else None

    def channels(self) -> list[str]:
        """Names of the channels seen so far, in first-use order."""
        return list(self._channels)

    def counters(self, channel: str | None = None) -> ChannelCounters:
        """Counters of one channel, or summed over all channels when ``channel`` is None."""
        if channel is not None:
            ch = self._channels.get(channel)
            return ChannelCounters(**vars(ch.counters)) if ch else ChannelCounters()
        total = ChannelCounters()
        for ch in self._channels.values():
            for name, value in vars(ch.counters).items():
                setattr(total, name, getattr(total, name) + value)
        return total

    def mean_latency(self, t: float) -> float:
        """Mean applied latency (s) of the messages delivered in ``(t - window, t]``; NaN if none.

        Like every call taking ``t``, raises LinkError if ``t`` goes backwards.
        """
        self._prune(self._advance(t))
        if not self._latencies:
            return math.nan
        return sum(lat for _, lat in self._latencies) / len(self._latencies)

    def delivered_rate(self, channel: str, t: float) -> float:
        """Messages of ``channel`` delivered in ``(t - window, t]``, divided by the window (Hz)."""
        self._prune(self._advance(t))
        ch = self._channels.get(channel)
        return len(ch.delivered_at) / self.stats_window_s if ch else 0.0

    def mocap_rate(self, t: float) -> float:
        """Delivered rate (Hz) of the :data:`MOCAP_CHANNEL` over the last window."""
        return self.delivered_rate(MOCAP_CHANNEL, t)

    # ---- internals --------------------------------------------------------------------

    def _advance(self, t: float) -> float:
        t = _finite('t', t)
        if t < self._latest_t:
            raise LinkError(
                f'time went backwards: {t} s after {self._latest_t} s (call reset() first)')
        self._latest_t = t
        return t

    def _channel(self, name: str) -> _Channel:
        ch = self._channels.get(name)
        if ch is None:
            ch = self._channels[name] = _Channel()
        return ch

    def _prune(self, t: float) -> None:
        horizon = t - self.stats_window_s
        while self._latencies and self._latencies[0][0] <= horizon:
            self._latencies.popleft()
        for ch in self._channels.values():
            while ch.delivered_at and ch.delivered_at[0] <= horizon:
                ch.delivered_at.popleft()

