"""``vaa bench controller``: tracking figures of the velocity controller vs a PID baseline.

Both controllers fly in the batch simulator on the real estimator
(vaa_sim.paper_stack: av_estimator + mc_quat_pos_control + flight
controller cores; only the velocity law differs, the attitude loop and the
mixer are shared). Ground truth is read only to score the flight, through a
wrapper that records it beside the mission's setpoint.

Figures (issue 5, targets in brackets), on ``velocity_steps`` (1 m/s steps
in x and y, -0.5/+0.5 m/s in z, a 90 deg yaw step, 3 m/s mean wind):

* settling time: from the step until the velocity stays within 10 % of the
  step size of the new setpoint (< 1.5 s);
* overshoot: the largest excursion past the new setpoint, in % of the step
  (< 20 %);
* steady-state error: |mean velocity - setpoint| over the last 0.5 s before
  the next step (< 0.05 m/s);
* yaw error 2 s after the 90 deg step (< 2 deg);

and on ``figure8`` (position + velocity feed-forward setpoints): the RMS of
the position error against the setpoint over the figure-eight (< 0.15 m).
The "wind + mass" case flies a vehicle 20 % heavier than the controllers
believe (1.8 kg vs 1.5 kg).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from vaa_common.rotations import yaw_of_quaternion

#: (start [s], end [s], axis, setpoint before, setpoint after) of velocity_steps' steps
VELOCITY_STEPS = (
    (8.0, 11.0, 0, 0.0, 1.0), (11.0, 14.0, 0, 1.0, 0.0),
    (14.0, 17.0, 1, 0.0, 1.0), (17.0, 20.0, 1, 1.0, 0.0),
    (20.0, 22.0, 2, 0.0, -0.5), (22.0, 24.0, 2, -0.5, 0.5),
)
YAW_STEP = (26.0, math.radians(90.0))          # [s], [rad]
FIGURE8_WINDOW = (10.0, 48.0)                   # [s] the figure-eight of scenarios/figure8.yaml
AXES = 'xyz'


@dataclasses.dataclass
class Trace:
    """Truth and setpoint at every truth sample (200 Hz)."""

    t: np.ndarray
    position_ned: np.ndarray
    velocity_ned: np.ndarray
    yaw: np.ndarray
    setpoint_position_ned: np.ndarray
    setpoint_velocity_ned: np.ndarray


class ScoringStack:
    """Wraps a flight stack; records truth and setpoints for scoring (the stack never sees it)."""

    def __init__(self, stack: Any):
        """Record into lists until ``trace()``."""
        self.stack = stack
        self._rows: list[tuple] = []
        if hasattr(stack, 'on_mocap'):
            self.on_mocap = stack.on_mocap

    def update(self, out: Any, setpoint: Any) -> tuple[list[float], bool]:
        """Forward to the stack; keep the truth sample and the setpoint."""
        if out.truth is not None:
            s = out.truth.state
            yaw = yaw_of_quaternion(s.q_ned_frd)
            self._rows.append((out.truth.t, tuple(s.position_ned), tuple(s.velocity_ned), yaw,
                               tuple(setpoint.position_ned), tuple(setpoint.velocity_ned)))
        return self.stack.update(out, setpoint)

    def trace(self) -> Trace:
        """The recorded samples as arrays."""
        t, p, v, yaw, sp_p, sp_v = zip(*self._rows, strict=True)
        return Trace(np.array(t), np.array(p), np.array(v), np.array(yaw), np.array(sp_p),
                     np.array(sp_v))


@dataclasses.dataclass(frozen=True)
class StepFigures:
    """Figures of one velocity step."""

    axis: str
    before: float
    after: float
    settling_time: float        # [s]; inf if it never settles
    overshoot: float            # [%] of the step
    steady_state_error: float   # [m/s]


def step_figures(trace: Trace, start: float, end: float, axis: int, before: float,
                 after: float) -> StepFigures:
    """Settling time, overshoot and steady-state error of one step (module docstring)."""
    sel = (trace.t >= start) & (trace.t < end)
    t = trace.t[sel] - start
    v = trace.velocity_ned[sel, axis]
    size = abs(after - before)
    sign = 1.0 if after > before else -1.0
    outside = np.abs(v - after) > 0.1 * size
    settling = math.inf
    if not outside[-1]:
        last_out = np.flatnonzero(outside)
        settling = float(t[last_out[-1] + 1]) if last_out.size else 0.0
    overshoot = max(0.0, float(np.max(sign * (v - after)))) / size * 100.0
    tail = t >= t[-1] - 0.5
    return StepFigures(AXES[axis], before, after, settling, overshoot,
                       abs(float(np.mean(v[tail])) - after))


def yaw_error_deg(trace: Trace, at: float, target: float, after: float = 2.0) -> float:
    """|yaw - target| [deg] ``after`` s after the yaw step at ``at``."""
    i = int(np.searchsorted(trace.t, at + after))
    return abs(math.degrees(math.remainder(float(trace.yaw[i]) - target, 2 * math.pi)))


def position_rms(trace: Trace, start: float, end: float) -> float:
    """RMS [m] of the 3-D position error against the setpoint between ``start`` and ``end``."""
    sel = (trace.t >= start) & (trace.t < end)
    err = trace.position_ned[sel] - trace.setpoint_position_ned[sel]
    return math.sqrt(float(np.mean(np.sum(err ** 2, axis=1))))


def fly(scenario_name: str, velocity_law: str, mass_factor: float, seed: int,
        duration: float) -> Trace:
    """Fly a scenario on the real estimator with the given velocity law; return the trace."""
    from vaa_controller.flight_controller import FlightControlParams
    from vaa_sim import ros_batch, scenario
    from vaa_sim.paper_stack import EstimatorControllerStack

    sc = scenario.load(scenario_name)
    vehicle = dataclasses.replace(sc.sim.vehicle, mass=sc.sim.vehicle.mass * mass_factor)
    sc = dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, vehicle=vehicle))
    control = baseline_params() if velocity_law == 'pid' else FlightControlParams()
    stack = ScoringStack(EstimatorControllerStack(control=control))
    ros_batch.run_batch(sc, duration, seed, None, flight_stack=stack)
    return stack.trace()


def baseline_params():
    """The PID baseline with PX4's default position gain (MPC_XY_P 0.95, MPC_Z_P 1.0)."""
    from vaa_controller.flight_controller import FlightControlParams

    return FlightControlParams(velocity_law='pid', kp_position=(0.95, 0.95, 1.0))


@dataclasses.dataclass(frozen=True)
class CaseFigures:
    """Everything printed for one controller in one case."""

    steps: tuple[StepFigures, ...]
    yaw_error: float            # [deg]
    figure8_rms: float          # [m]

    def worst(self) -> tuple[float, float, float]:
        """(max settling time, max overshoot, max steady-state error) over the steps."""
        return (max(s.settling_time for s in self.steps), max(s.overshoot for s in self.steps),
                max(s.steady_state_error for s in self.steps))


def evaluate_case(velocity_law: str, mass_factor: float, seed: int,
                  fly_fn: Callable[..., Trace] = fly) -> CaseFigures:
    """Fly velocity_steps and figure8 and compute the figures."""
    steps_trace = fly_fn('velocity_steps', velocity_law, mass_factor, seed, 32.0)
    steps = tuple(step_figures(steps_trace, *s) for s in VELOCITY_STEPS)
    yaw = yaw_error_deg(steps_trace, *YAW_STEP)
    f8 = fly_fn('figure8', velocity_law, mass_factor, seed, FIGURE8_WINDOW[1])
    return CaseFigures(steps, yaw, position_rms(f8, *FIGURE8_WINDOW))


def format_case(name: str, figures: CaseFigures) -> list[str]:
    """Lines of the report for one controller in one case."""
    lines = [f'  {name}']
    for s in figures.steps:
        lines.append(f'    v_{s.axis} {s.before:+.1f} -> {s.after:+.1f} m/s: settling '
                     f'{s.settling_time:5.2f} s  overshoot {s.overshoot:5.1f} %  '
                     f'steady-state {s.steady_state_error:.3f} m/s')
    settle, over, ss = figures.worst()
    lines.append(f'    worst step: settling {settle:.2f} s [< 1.5]  overshoot {over:.1f} % [< 20]'
                 f'  steady-state {ss:.3f} m/s [< 0.05]')
    lines.append(f'    yaw error 2 s after the 90 deg step: {figures.yaw_error:.2f} deg [< 2]')
    lines.append(f'    figure8 position RMS: {figures.figure8_rms:.3f} m [< 0.15]')
    return lines


def run(args: Any) -> int:
    """Print the figures for each case and controller."""
    cases = (('nominal (3 m/s wind, mass as believed)', 1.0),
             ('wind + mass (3 m/s wind, vehicle 20 % heavier than believed)', 1.2))
    print(f'vaa bench controller: batch simulator, real estimator, seed {args.seed}')
    for title, factor in cases:
        if args.case == 'mass' and factor == 1.0:
            continue
        print(title)
        for law, name in (('paper', 'paper (Lyapunov, Sec. 4)'),
                          ('pid', 'PID baseline (PX4-style)')):
            for line in format_case(name, evaluate_case(law, factor, args.seed)):
                print(line, flush=True)
    return 0


def add_parser(targets: Any) -> None:
    """Register the ``controller`` target of ``vaa bench``."""
    import argparse

    c = targets.add_parser(
        'controller', help='velocity-step and figure-eight tracking vs a PID baseline',
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument('--seed', type=int, default=1)
    c.add_argument('--case', choices=('all', 'mass'), default='all',
                   help='all cases, or only the wind + mass-error case')
    c.set_defaults(func=run)
