"""The foreign-vehicle set: the estimator's default configuration on vehicles it was not tuned for.

Each case is a batch simulation of one of the ``foreign_*`` scenarios (a
flight that starts in the air, in a 3 m/s gusty wind, with IMU biases of
0.1 m/s^2 and 0.01 rad/s) flown by the truth-fed stand-in autopilot, with
one of the vehicles below; then ``vaa replay`` of its ``/uav/imu``,
``/uav/mag`` and ``/uav/mocap/pose`` only (no ESC telemetry, as in a bag
from elsewhere) with the default estimator parameters, scored against the
simulator's truth after 10 s, next to the ahrs Mahony and Madgwick filters
on the same IMU and magnetometer data.

Vehicles (the estimator assumes the Iris: 1.5 kg, c = 0.05 s/m, drag
proportional to thrust):

- ``light``: the scenarios' own vehicle: 1.05 kg (-30 %), c = 0.1 s/m (x2),
  rotor-speed drag model, smaller rotors, less thrust.
- ``heavy``: 1.95 kg (+30 %), c = 0.025 s/m (x0.5), thrust drag model.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: vehicle name -> scenario overrides (dotted keys, see vaa_sim.scenario.apply_overrides).
VEHICLES: dict[str, dict[str, Any]] = {
    'light': {},
    'heavy': {
        'sim.vehicle.mass': 1.95,
        'sim.vehicle.inertia': [0.0379, 0.0379, 0.0718],
        'sim.vehicle.drag_coefficient': 0.025,
        'sim.vehicle.drag_model': 'thrust',
        'sim.vehicle.motor_time_constant': 0.02,
        'sim.vehicle.max_thrust': 10.34,
        'sim.vehicle.rotor_radius': 0.127,
    },
}

#: flight -> scenario name.
FLIGHTS: dict[str, str] = {
    'hover': 'foreign_hover',
    'figure8': 'foreign_figure8',
    'aggressive': 'foreign_aggressive',
    'mocap_lost': 'foreign_mocap_lost',
}

#: Start of the scoring [s since the first truth sample], and of the mocap-lost window.
SCORE_START = 10.0
MOCAP_LOST_AT = 15.0
#: When the drag coefficient is read for its convergence [s of flight].
DRAG_READ_AT = 30.0

REPLAY_TOPICS = {'imu': '/uav/imu', 'mag': '/uav/mag', 'mocap': '/uav/mocap/pose'}


class FlightError(RuntimeError):
    """The simulated flight itself was not a valid case (the vehicle touched the ground)."""


@dataclasses.dataclass(frozen=True)
class CaseResult:
    """Scores of one (flight, vehicle, seed) case. Angles in deg, speeds in m/s."""

    flight: str
    vehicle: str
    seed: int
    tilt_rms: float
    max_tilt: float
    yaw_rms: float
    wind_rms: float
    mahony_tilt_rms: float
    madgwick_tilt_rms: float
    yaw_rms_without_mocap: float      # NaN unless the flight loses the mocap
    drag_true: float                  # [s/m] the simulated c
    drag_at_30s: float                # [s/m] the estimate at DRAG_READ_AT
    drag_end: float                   # [s/m] the estimate at the end
    wind_rms_observable: float        # [m/s] wind RMS while the estimator says it is observable
    true_max_tilt: float              # [deg] of the simulated vehicle (how aggressive it flew)
    true_max_speed: float             # [m/s] ground speed of the simulated vehicle

    @property
    def drag_error_at_30s(self) -> float:
        """Relative error of c at 30 s [-]."""
        return abs(self.drag_at_30s / self.drag_true - 1.0)


def run_case(flight: str, vehicle: str, seed: int, workdir: str | Path | None = None,
             params_file: str | Path | None = None,
             overrides: Mapping[str, Any] | None = None, baselines: bool = True) -> CaseResult:
    """Simulate, replay and score one case (a temporary directory unless ``workdir``).

    ``baselines=False`` skips the Mahony and Madgwick runs (their fields are NaN).
    """
    from vaa_estimator.ros_replay import replay
    from vaa_sim import ros_batch, scenario
    from vaa_tools import baseline, evaluate

    sc = scenario.load(FLIGHTS[flight], {**VEHICLES[vehicle], **(overrides or {})})
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(workdir) if workdir is not None else Path(tmp)
        sim_bag = root / f'{flight}_{vehicle}_{seed}'
        est_bag = root / f'{flight}_{vehicle}_{seed}_est'
        result = ros_batch.run_batch(sc, sc.duration, seed, sim_bag)
        truth = evaluate.load_truth(sim_bag)
        if result.landed or result.crashed or truth.position_ned[:, 2].max() > -0.2:
            raise FlightError(f'{flight} {vehicle} seed {seed}: the simulated vehicle came '
                              f'down to {-truth.position_ned[:, 2].max():.2f} m; not a case')
        replay(sim_bag, est_bag, REPLAY_TOPICS, params_file)
        est = evaluate.load_estimates(est_bag)
        wind_obs = _observable_wind_rms(truth, est_bag, est)
        ours = evaluate.metrics(truth, est, start=SCORE_START)
        nan = {'tilt_rms_deg': math.nan}
        mahony = (evaluate.metrics(truth, baseline.run_mahony(sim_bag)[0], start=SCORE_START)
                  if baselines else nan)
        madgwick = (evaluate.metrics(truth, baseline.run_madgwick(sim_bag)[0],
                                     start=SCORE_START) if baselines else nan)
        lost = math.nan
        if any(f.kind == 'mocap_dropout' for f in sc.faults.faults):
            lost = evaluate.metrics(truth, est, start=MOCAP_LOST_AT)['yaw_rms_deg']
        t_est = est.t - truth.t[0]
        c = est.drag_coefficient
        at = int(np.searchsorted(t_est, DRAG_READ_AT))
        r_true = evaluate.quat_to_matrix(truth.q_ned_frd)
        true_tilt = float(np.degrees(np.arccos(np.clip(r_true[:, 2, 2], -1.0, 1.0))).max())
        true_speed = float(np.linalg.norm(truth.velocity_ned, axis=1).max())
    return CaseResult(
        flight, vehicle, seed, ours['tilt_rms_deg'], ours['max_tilt_deg'], ours['yaw_rms_deg'],
        ours['wind_horizontal_rms'], mahony['tilt_rms_deg'], madgwick['tilt_rms_deg'], lost,
        float(truth.drag_coefficient[0]), float(c[min(at, len(c) - 1)]), float(c[-1]),
        wind_obs, true_tilt, true_speed)


def _observable_wind_rms(truth, est_bag: Path, est) -> float:
    """Horizontal wind RMS [m/s] after SCORE_START over the samples flagged wind_observable."""
    from vaa_tools import evaluate

    rows = evaluate.read_messages(est_bag, evaluate.ESTIMATE_TOPIC)
    flags = np.array([bool(m.wind_observable) for _, m in rows])
    aligned = evaluate.align(truth, est.stamp_ns)
    keep = flags & aligned.valid & (aligned.t >= SCORE_START)
    if not keep.any():
        return math.nan
    err = est.wind_ned[keep, :2] - aligned.truth.wind_ned[keep, :2]
    return float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))


def run_case_args(args: tuple) -> CaseResult:
    """:func:`run_case` of a tuple (for a process pool)."""
    return run_case(*args)


HEADER = ('flight', 'vehicle', 'seed', 'true tilt/speed', 'tilt', 'max tilt', 'Mahony',
          'Madgwick', 'yaw', 'yaw no mocap', 'wind', 'wind obs.', 'c true', 'c 30 s', 'c end')


def table_rows(results: list[CaseResult]) -> list[tuple[str, ...]]:
    """One row of text per case, in HEADER order."""
    def f(x: float, fmt: str) -> str:
        return '-' if not math.isfinite(x) else fmt.format(x)

    return [(r.flight, r.vehicle, str(r.seed),
             f'{r.true_max_tilt:.0f} deg {r.true_max_speed:.1f} m/s',
             f(r.tilt_rms, '{:.2f}'), f(r.max_tilt, '{:.2f}'),
             f(r.mahony_tilt_rms, '{:.2f}'), f(r.madgwick_tilt_rms, '{:.2f}'),
             f(r.yaw_rms, '{:.2f}'), f(r.yaw_rms_without_mocap, '{:.2f}'),
             f(r.wind_rms, '{:.2f}'), f(r.wind_rms_observable, '{:.2f}'),
             f(r.drag_true, '{:.3f}'), f(r.drag_at_30s, '{:.3f}'),
             f(r.drag_end, '{:.3f}')) for r in results]
