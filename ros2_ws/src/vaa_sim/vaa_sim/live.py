"""The live ``sim`` node's rules without ROS: commands, pacing, lockstep, referee, reports.

Pure (numpy and stdlib; wall times and the epoch are passed in, nothing is
read from a clock, nothing is written). :class:`LiveSim` is shared by the
node's two threads, the physics thread that steps the simulation and the
executor thread that delivers commands and setpoints, and holds the lock
between them.

**Lockstep** (the default): after each IMU sample the physics waits for the
flight stack's ActuatorCommand stamped with that sample (at most
``lockstep_timeout`` s of wall time; a timeout is counted, logged and
reported), and never runs ahead of ``real_time_factor`` x wall time.
Simulated time is published on ``/clock`` every :attr:`LiveSim.clock_every`
IMU samples and every other node runs on ``use_sim_time``, so a slow machine
flies the same flight as a fast one, only slower. **Free-running**
(``scripts/start.sh --realtime``): the physics follows the wall clock.
:mod:`vaa_sim.lockstep` keeps the books of both; docs/SIMULATOR.md,
"Lockstep and real time".

**Pacing** (:meth:`LiveSim.pace`): ahead of the wall clock the physics
waits, except in engaged lockstep for a step that publishes nothing (its
command is already known: a burst of them costs one wake-up instead of one
per physics step; docs/SIMULATOR.md, "Pacing"). Behind, free-running slips
(and says so once); lockstep never catches up in a burst, it resumes pacing
from where it is.

**Motors** stop when no actuator command arrived for ``actuator_timeout`` s
of simulated time; a command with NaN or Inf thrust is refused.

The **referee** (:mod:`vaa_sim.referee`) judges the flight from the truth:
worst tilt, ground contacts outside a landing, tracking. At exit
:meth:`LiveSim.summary` gives the figures (the ``stats_file`` JSON) and
:func:`report_lines` the two lines the node prints.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vaa_sim.lockstep import ControlPeriods, percentile
from vaa_sim.referee import Referee
from vaa_sim.scenario import Scenario
from vaa_sim.simulation import Simulation, StepOutput, TruthSample

#: [Hz] of /sim/truth/low_rate (the ground station's attitude-error display)
LOW_RATE_TRUTH_HZ = 20.0
#: [s] of simulated time between /sim/status messages
STATUS_PERIOD = 0.5
#: [s] longest pacing sleep, so that a stop is noticed soon
MAX_SLEEP = 0.002
#: [s] of simulated time behind the wall clock after which pacing starts over (free-running)
SLIP_AFTER = 0.25
#: [s] the same in engaged lockstep
SLIP_AFTER_LOCKSTEP = 0.02


@dataclass(frozen=True)
class StatusFigures:
    """The figures of one ``vaa_msgs/SimStatus`` (times in s, angles in rad)."""

    lockstep: bool
    sim_time: float
    real_time_factor: float        # [-] over the last seconds of wall time; NaN: too early
    lockstep_engaged: bool
    control_periods: int
    periods_missed: int            # every sample judged missed so far
    periods_missed_recent: int
    at_speed: bool
    worst_tilt: float
    unsafe: bool
    message: str                   # the referee's verdict when unsafe, else ''
    latency_p50: float             # [s] IMU sample -> actuator command, recent
    latency_p99: float
    latency_max: float


#: The sim node's parameters: name, default, description (``ros2 param describe``), range.
#: All may be set while running (read_only false), as before; they take effect at start.
SIM_PARAMETERS: tuple[tuple[str, Any, str, float | None, float | None], ...] = (
    ('scenario', 'hover', 'scenario name or YAML path: vehicle, wind, sensors and faults '
     '(its mission is ignored live; the ground station flies)', None, None),
    ('seed', 0, 'random seed', 0, 2**31 - 1),
    ('real_time_factor', 1.0, 'simulated seconds per wall-clock second (at most, in lockstep)',
     0.1, 10.0),
    ('actuator_timeout', 0.5, '[s] of simulated time: motors stop when no /uav/actuators '
     'arrived for this long', 0.05, 5.0),
    ('lockstep', True, "wait for the flight stack's command after every IMU sample (false: "
     'free-running on the wall clock)', None, None),
    ('lockstep_timeout', 0.5, '[s] of wall time a lockstep period waits for its command '
     'before it is missed', 0.01, 10.0),
    ('publish_clock', True, 'publish /clock with the simulation time (for use_sim_time)',
     None, None),
    ('clock_rate', 50.0, '[Hz] /clock messages per simulated second (the resolution of '
     'sim-time timers)', 10.0, 1000.0),
    ('stats_file', '', "write the flight's timing and referee figures as JSON here at exit "
     "('' = none)", None, None),
    ('fail_on_unsafe', True, 'exit with code 1 when the referee judged the flight unsafe',
     None, None),
)


class LiveSim:
    """A :class:`Simulation` with its referee and control periods, as the live node runs it.

    Args:
        scenario: The loaded scenario (its mission is ignored live).
        seed: Seed of the simulation's random generator.
        real_time_factor: Simulated seconds per wall second (at most, in lockstep).
        actuator_timeout: [s] of simulated time a command keeps the motors running.
        lockstep: Wait for the flight stack's command after every IMU sample.
        lockstep_timeout: [s] of wall time a lockstep period waits for its command.
        clock_rate: [Hz] /clock messages per simulated second.
        wall: [s] monotonic wall time now (the summary's origin until :meth:`start`).
    """

    def __init__(self, scenario: Scenario, seed: int, *, real_time_factor: float,
                 actuator_timeout: float, lockstep: bool, lockstep_timeout: float,
                 clock_rate: float, wall: float) -> None:
        """Build the simulation, the referee and the control-period books."""
        self.scenario = scenario
        self.sim = Simulation(scenario.sim, np.random.default_rng(seed), scenario.faults)
        self.sim.set_rc(scenario.rc)
        self.referee = Referee()
        self.periods = ControlPeriods(lockstep, lockstep_timeout)
        self.rtf = real_time_factor
        self.actuator_timeout = actuator_timeout
        self.lock = threading.Lock()
        imu_rate = scenario.sim.imu.rate
        #: IMU samples per /clock message and per /sim/truth/low_rate message
        self.clock_every = max(1, round(imu_rate / clock_rate))
        self.low_rate_every = max(1, round(imu_rate / LOW_RATE_TRUTH_HZ))
        self.epoch_ns = 0          # [ns] wall clock of simulation time 0 (start)
        self.epoch = 0.0           # [s] the same
        self.imu_count = 0         # IMU samples published
        self._command = [0.0, 0.0, 0.0, 0.0]
        self._armed = False
        self._command_sim_t = -1e9     # simulation time of the newest command's arrival
        self._wall_start = wall        # [s] origin of the summary's wall time
        self._wall0 = wall             # [s] pacing origin (moves when the physics slips)
        self._status_next = 0.0
        self._slip_noticed = False
        #: set at the first slip of a free-running simulation; the node clears it once logged
        self.slipped_first = False

    # -- the executor thread's side
    def command(self, thrust: Sequence[float], armed: bool, stamp_ns: int,
                wall: float) -> bool | None:
        """Keep a motor command [N] stamped ``stamp_ns``; None: refused (NaN/Inf).

        Returns whether lockstep has just (re)engaged.
        """
        thrust = list(thrust)
        if not all(math.isfinite(v) for v in thrust):
            return None
        with self.lock:
            self._command, self._armed = thrust, bool(armed)
            self._command_sim_t = self.sim.t
            return self.periods.command(stamp_ns, wall, self.sim.t)

    def setpoint(self, mode: int, position_ned: Sequence[float]) -> None:
        """Score a position setpoint against the truth (the referee's tracking figure)."""
        with self.lock:
            self.referee.setpoint(mode, position_ned)

    # -- the physics thread's side
    def start(self, epoch_ns: int, wall: float) -> None:
        """Simulation time 0 is now: ``epoch_ns`` [ns] wall clock, ``wall`` [s] monotonic."""
        self.epoch_ns = epoch_ns
        self.epoch = epoch_ns * 1e-9
        self._wall_start = self._wall0 = wall

    def pace(self, wall: float) -> float:
        """[s] to sleep before the next step at monotonic ``wall`` [s]; 0.0: step now."""
        sim, periods = self.sim, self.periods
        target = (wall - self._wall0) * self.rtf
        if target < sim.t and not (periods.lockstep and periods.engaged
                                   and sim.next_step_is_quiet()):
            return min(MAX_SLEEP, (sim.t - target) / self.rtf)
        if target - sim.t > SLIP_AFTER or (periods.engaged
                                           and target - sim.t > SLIP_AFTER_LOCKSTEP):
            if not periods.lockstep and not self._slip_noticed:
                self._slip_noticed = True
                self.slipped_first = True
            self._wall0 = wall - sim.t / self.rtf
        return 0.0

    def step(self) -> StepOutput:
        """One physics step with the latest command; motors off when it is stale or unarmed."""
        sim = self.sim
        with self.lock:
            command, armed = self._command, self._armed
            fresh = sim.t - self._command_sim_t < self.actuator_timeout
        return sim.step(command, armed and fresh)

    def stamp_ns(self) -> int:
        """[ns] wall-clock stamp of the simulation time now."""
        return self.epoch_ns + round(self.sim.t * 1e9)

    def clock_due(self) -> bool:
        """Whether this IMU sample also goes out on /clock."""
        return self.imu_count % self.clock_every == 0

    def low_rate_due(self) -> bool:
        """Whether this IMU period's truth also goes out on /sim/truth/low_rate."""
        return self.imu_count % self.low_rate_every == 0

    def imu_published(self, stamp_ns: int, wall: float) -> None:
        """The IMU sample ``stamp_ns`` went out at monotonic ``wall`` [s]."""
        with self.lock:
            self.periods.published(stamp_ns, wall, self.sim.t)

    def truth(self, truth: TruthSample) -> None:
        """Show the referee the true state."""
        state = truth.state
        with self.lock:
            self.referee.truth(self.sim.t, state.position_ned, state.velocity_ned,
                               state.q_ned_frd, state.landed)

    def period_done(self) -> None:
        """Count the IMU period just published."""
        self.imu_count += 1

    def status_due(self) -> bool:
        """Whether a /sim/status is due (every ``STATUS_PERIOD`` s of simulated time)."""
        if self.sim.t >= self._status_next:
            self._status_next = self.sim.t + STATUS_PERIOD
            return True
        return False

    @property
    def waits_for_command(self) -> bool:
        """Whether the physics now waits for the command of each IMU sample."""
        return self.periods.lockstep and self.periods.engaged

    def answered(self, stamp_ns: int) -> bool:
        """Whether the wait for sample ``stamp_ns`` is over (its command came or lockstep left)."""
        with self.lock:
            return self.periods.answered(stamp_ns) or not self.periods.engaged

    def timed_out(self) -> bool:
        """Count a lockstep wait that expired; True when lockstep has just disengaged."""
        with self.lock:
            return self.periods.timed_out(self.sim.t)

    # -- reports
    def status(self) -> StatusFigures:
        """Mode, real-time factor, missed periods, recent latency and the referee, now."""
        periods, referee, stats = self.periods, self.referee, self.periods.stats
        with self.lock:
            latency = periods.recent_latency()
            figures = dict(
                lockstep=periods.lockstep, sim_time=self.sim.t,
                real_time_factor=periods.real_time_factor(), lockstep_engaged=periods.engaged,
                control_periods=stats.periods,
                # live: every sample judged missed so far, confirmed by a later command or not
                periods_missed=stats.missed + stats.unanswered_at_end,
                periods_missed_recent=periods.recent_misses(),
                at_speed=periods.at_speed(self.sim.t), worst_tilt=referee.worst_tilt,
                unsafe=referee.unsafe, message=referee.verdict() if referee.unsafe else '')
        return StatusFigures(**figures, latency_p50=percentile(latency, 50),
                             latency_p99=percentile(latency, 99),
                             latency_max=max(latency) if latency else math.nan)

    def summary(self, wall: float) -> dict[str, Any]:
        """The flight's figures at monotonic ``wall`` [s] (the ``stats_file`` JSON)."""
        with self.lock:
            stats, referee = self.periods.stats, self.referee
            wall_time = wall - self._wall_start
            lat = [v * 1e3 for v in stats.latencies]
            return {
                'mode': 'lockstep' if self.periods.lockstep else 'realtime',
                'scenario': self.scenario.name,
                'sim_time': self.sim.t,
                'wall_time': wall_time,
                'real_time_factor': self.sim.t / wall_time if wall_time > 0 else math.nan,
                'control_periods': stats.periods,
                'periods_missed': stats.missed,
                'periods_unanswered_at_end': stats.unanswered_at_end,
                'lockstep_timeouts': stats.lockstep_timeouts,
                'latency_ms': {'p50': percentile(lat, 50), 'p99': percentile(lat, 99),
                               'max': max(lat) if lat else math.nan, 'count': len(lat)},
                'actuator_gap_ms_p99': percentile([g * 1e3 for g in stats.gaps], 99),
                'worst_tilt_deg': math.degrees(referee.worst_tilt),
                'tracking_rms_m': referee.tracking_rms,
                'landings': sum(c.landing for c in referee.touchdowns),
                'ground_contacts_outside_landing': len(referee.contacts_outside_landing),
                'unsafe': referee.unsafe,
                'verdict': referee.verdict(),
            }


def report_lines(summary: dict[str, Any]) -> tuple[str, str]:
    """The timing line and the referee's line of a :meth:`LiveSim.summary`."""
    lat = summary['latency_ms']
    timing = (f"sim: {summary['mode']}: {summary['sim_time']:.1f} s simulated in "
              f"{summary['wall_time']:.1f} s (x{summary['real_time_factor']:.2f} real time), "
              f"{summary['control_periods']} control periods, "
              f"{summary['periods_missed']} missed"
              + (f" ({summary['periods_unanswered_at_end']} unanswered after the last "
                 "command)" if summary['periods_unanswered_at_end'] else '')
              + "; IMU -> actuator command "
              f"p50 {lat['p50']:.2f} ms, p99 {lat['p99']:.2f} ms, max {lat['max']:.2f} ms")
    return timing, f"sim: referee: {summary['verdict']}"
