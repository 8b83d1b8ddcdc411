"""Control-period bookkeeping of the live simulator: lockstep, latency, missed periods, speed.

Pure (wall times and simulation times are passed in). The live ``sim`` node
publishes one IMU sample per control period (200 Hz) and the flight stack
answers each with a ``vaa_msgs/ActuatorCommand`` stamped with that sample's
stamp (the estimator stamps its state with the IMU stamp and the controller
its command with the state's). :class:`ControlPeriods` pairs the two:

* **lockstep** (the default, as PX4 SITL runs with its simulators): after
  publishing sample k the simulator waits until the command for k has
  arrived, or ``timeout`` s of wall time have passed (a *lockstep timeout*:
  the period is advanced with the previous command, counted as missed, and
  logged). Lockstep *engages* at the first command (before it, nobody
  flies: the vehicle is on the ground and the physics runs free) and
  *disengages* after ``disengage_after`` timeouts in a row (the controller
  is gone; the simulator then runs free, motors stopping after its
  ``actuator_timeout``, until a command comes again). Simulated time then
  runs slower than wall time on a slow machine, and the flight is the one
  a fast machine flies.
* **realtime** (free-running, ``--realtime``): the physics follows the wall
  clock; a sample whose command has not arrived when the next sample is
  published is a missed period, counted in ``PeriodStats.missed`` once a
  later command shows that the flight stack was still running. The samples
  after the last command (the stack stopped before the simulator, as at the
  end of every flight) are ``PeriodStats.unanswered_at_end`` instead.

Stamps are compared as integer nanoseconds with a tolerance of
``STAMP_TOLERANCE_NS`` (0.1 ms): the stamps pass through float seconds in
the estimator, which rounds them by up to a few hundred nanoseconds at
today's epoch, and samples are 5 ms apart.
"""

from __future__ import annotations

import collections
import dataclasses
import math

STAMP_TOLERANCE_NS = 100_000
#: [s] of simulated time over which recent misses and "at speed" are judged
RECENT_WINDOW = 2.0
#: [s] of wall time over which the real-time factor and the latency window are measured
RATE_WINDOW = 2.0
#: free-running: the share of a window's control periods that may be missed "at speed"
REALTIME_MISS_ALLOWANCE = 0.01


def percentile(values, q: float) -> float:
    """The q-th percentile (0-100, linear interpolation) of ``values``; NaN when empty."""
    data = sorted(values)
    if not data:
        return math.nan
    pos = (len(data) - 1) * q / 100.0
    low = int(math.floor(pos))
    high = min(low + 1, len(data) - 1)
    return data[low] + (data[high] - data[low]) * (pos - low)


@dataclasses.dataclass
class PeriodStats:
    """Totals since start (latencies and gaps in seconds of wall time)."""

    periods: int = 0
    missed: int = 0
    #: free-running: samples judged missed that no later command followed (yet)
    unanswered_at_end: int = 0
    lockstep_timeouts: int = 0
    latencies: list[float] = dataclasses.field(default_factory=list)
    gaps: list[float] = dataclasses.field(default_factory=list)


class ControlPeriods:
    """Pairs published IMU samples with arriving commands (see the module docstring)."""

    def __init__(self, lockstep: bool, timeout: float = 0.5, disengage_after: int = 3) -> None:
        """``timeout`` [s] wall per lockstep wait; ``disengage_after`` timeouts in a row."""
        if timeout <= 0.0 or disengage_after < 1:
            raise ValueError('lockstep timeout must be > 0 s and disengage_after >= 1')
        self.lockstep = lockstep
        self.timeout = timeout
        self.disengage_after = disengage_after
        self.engaged = False
        self.stats = PeriodStats()
        self.latest_command_ns = -1          # stamp of the newest command [ns]
        self._pending: collections.OrderedDict[int, float] = collections.OrderedDict()
        self._judged: set[int] = set()        # realtime: pending samples already counted missed
        self._last_sim: float | None = None   # [s] simulated time of the last sample
        self._period = 0.0                    # [s] between samples (from their times)
        self._last_arrival: float | None = None
        self._timeouts_in_row = 0
        self._recent_misses: collections.deque[float] = collections.deque()  # sim times
        self._first_command_sim: float | None = None
        self._recent_latency: collections.deque[tuple[float, float]] = collections.deque()
        self._speed: collections.deque[tuple[float, float]] = collections.deque()  # (wall, sim)

    # -- the simulator's side
    def published(self, stamp_ns: int, wall: float, sim_t: float) -> None:
        """Sample ``stamp_ns`` went out at ``wall``; in realtime, the earlier ones are judged.

        A sample judged missed stays pending for a while, so a late command
        still gives its latency.
        """
        stats = self.stats
        if not self.lockstep and self._first_command_sim is not None:
            for key in self._pending:
                if key not in self._judged:
                    self._judged.add(key)
                    stats.unanswered_at_end += 1
                    self._recent_misses.append(sim_t)
        stats.periods += 1
        if self._last_sim is not None and sim_t > self._last_sim:
            self._period = sim_t - self._last_sim
        self._last_sim = sim_t
        self._pending[stamp_ns] = wall
        while len(self._pending) > 64:
            self._judged.discard(self._pending.popitem(last=False)[0])
        self._speed.append((wall, sim_t))
        while len(self._speed) > 2 and wall - self._speed[1][0] >= RATE_WINDOW:
            self._speed.popleft()
        while self._recent_misses and sim_t - self._recent_misses[0] > RECENT_WINDOW:
            self._recent_misses.popleft()

    def answered(self, stamp_ns: int) -> bool:
        """Whether the command for sample ``stamp_ns`` (or a later one) has arrived."""
        return self.latest_command_ns >= stamp_ns - STAMP_TOLERANCE_NS

    def timed_out(self, sim_t: float) -> bool:
        """A lockstep wait expired: count it; True when lockstep has just disengaged."""
        stats = self.stats
        stats.missed += 1
        stats.lockstep_timeouts += 1
        self._recent_misses.append(sim_t)
        self._timeouts_in_row += 1
        if self.engaged and self._timeouts_in_row >= self.disengage_after:
            self.engaged = False
            return True
        return False

    # -- the flight stack's side
    def command(self, stamp_ns: int, wall: float, sim_t: float) -> bool:
        """A command stamped ``stamp_ns`` arrived at ``wall``; True when lockstep (re)engages."""
        stats = self.stats
        stats.missed += stats.unanswered_at_end       # the stack is still running
        stats.unanswered_at_end = 0
        if self._last_arrival is not None:
            stats.gaps.append(wall - self._last_arrival)
        self._last_arrival = wall
        if stamp_ns > self.latest_command_ns:
            self.latest_command_ns = stamp_ns
        for key in [k for k in self._pending if k <= stamp_ns + STAMP_TOLERANCE_NS]:
            latency = wall - self._pending.pop(key)
            self._judged.discard(key)
            if abs(key - stamp_ns) <= STAMP_TOLERANCE_NS:
                self.stats.latencies.append(latency)
                self._recent_latency.append((wall, latency))
        while self._recent_latency and wall - self._recent_latency[0][0] > RATE_WINDOW:
            self._recent_latency.popleft()
        self._timeouts_in_row = 0
        if self._first_command_sim is None:
            self._first_command_sim = sim_t
        if self.lockstep and not self.engaged:
            self.engaged = True
            return True
        return False

    # -- reports
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second over the last ``RATE_WINDOW`` s (NaN: too early)."""
        if len(self._speed) < 2:
            return math.nan
        (w0, s0), (w1, s1) = self._speed[0], self._speed[-1]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else math.nan

    def recent_misses(self) -> int:
        """Periods missed in the last ``RECENT_WINDOW`` s of simulated time."""
        return len(self._recent_misses)

    def recent_latency(self) -> list[float]:
        """[s] latencies of the last ``RATE_WINDOW`` s of wall time."""
        return [v for _, v in self._recent_latency]

    def at_speed(self, sim_t: float) -> bool:
        """Commands have come for ``RECENT_WINDOW`` s of simulated time, all in time.

        Lockstep: no period of the window was missed. Free-running, where the
        flight stack races the wall clock, at most ``REALTIME_MISS_ALLOWANCE``
        of the window's periods may have been late (a loaded machine misses
        one now and then; a starved stack misses most).
        """
        if self._first_command_sim is None or sim_t - self._first_command_sim < RECENT_WINDOW:
            return False
        if self.lockstep:
            return self.engaged and not self._recent_misses
        window = RECENT_WINDOW / self._period if self._period else math.inf
        return len(self._recent_misses) <= REALTIME_MISS_ALLOWANCE * window
