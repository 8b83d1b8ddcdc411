"""Scores of attitude and velocity estimates against a reference trajectory, per flight phase.

The pure core of ``vaa compare`` and ``vaa evaluate --reference`` (numpy
arrays in, numbers out; no I/O). The reference is the autopilot's own
estimate of an imported flight (PX4 EKF2, ArduPilot EKF3: ``/reference/odom``),
which is NOT truth, or the simulator's truth; both arrive as a
:class:`vaa_tools.evaluate.Trajectory` in NED/FRD.

Sampling: the estimate is taken at each reference stamp: interpolated (slerp
for the attitude, linear for the velocity) between the two estimate samples
around the stamp when both are within 20 ms of it, else the nearer sample if
it is within 20 ms; otherwise (or when that sample is not initialised) the
stamp is not scored.

Errors per scored stamp (:func:`vaa_tools.evaluate.attitude_errors`): tilt
[deg], the angle between the estimated and the reference direction of gravity
in body axes (``R^T e3``), so that a heading difference does not count as tilt
(``vaa evaluate --truth`` takes the angle between the body down axes in the
world, which a heading error turns on a tilted vehicle: 2 theta sin(psi / 2)
for tilt theta and heading error psi; the two agree for small heading
errors); yaw [deg], the difference of the headings of the body x axes,
wrapped to [-180, 180); ground velocity [m/s], the norm of ``v_est - v_ref``
in NED. Both yaws are taken as they are: ours is referred to
true north through the magnetic declination, and so are EKF2's and EKF3's, so a
declination mismatch shows up as a yaw offset.

Flight phases, from the reference alone, per reference sample:

- airborne: the reference position is more than 0.5 m above its first
  position, or its ground speed ``|v|`` exceeds 0.5 m/s;
- ground: not airborne;
- climb: airborne and ``|v_down|`` > 0.5 m/s (climbing or descending);
- manoeuvre: airborne, not climb, and the horizontal acceleration exceeds
  1.5 m/s^2 or the tilt rate 30 deg/s. The acceleration is low-passed over
  1 s: the change of the horizontal velocity across the second centred on
  the sample, divided by that second (the mean of the acceleration over it).
  The tilt rate is the angle the body down axis turns through across the
  0.1 s centred on the sample, divided by 0.1 s. Both windows are clipped
  at the ends of the record;
- cruise: the rest of the airborne part.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_tools.evaluate import Trajectory, attitude_errors, quat_slerp, quat_to_matrix

#: An estimate sample farther than this from a reference stamp is not used [ns].
SAMPLE_TOLERANCE_NS = 20_000_000

#: Phase thresholds (see the module docstring).
AIRBORNE_HEIGHT_M = 0.5
AIRBORNE_SPEED_M_S = 0.5
CLIMB_SPEED_M_S = 0.5
MANOEUVRE_ACCEL_M_S2 = 1.5
ACCEL_WINDOW_S = 1.0
MANOEUVRE_TILT_RATE_DEG_S = 30.0
TILT_RATE_WINDOW_S = 0.1

#: The phases, in display order; ``airborne`` is climb + cruise + manoeuvre.
PHASES = ('ground', 'climb', 'cruise', 'manoeuvre')
#: Every subset scored: the whole interval, the airborne part, each phase.
SCOPES = ('all', 'airborne', *PHASES)

#: One sentence each, for ``--help`` and the printed tables.
AIRBORNE_RULE = ('airborne: the reference more than 0.5 m above its start height or faster '
                 'than 0.5 m/s')
PHASE_RULE = ('ground = not airborne; climb = |v_down| > 0.5 m/s; manoeuvre = not climb and '
              'horizontal acceleration (mean over 1 s) > 1.5 m/s^2 or tilt rate (over 0.1 s) '
              '> 30 deg/s; cruise = the rest of the airborne part (' + AIRBORNE_RULE + ')')

#: Keys of one scope's scores, in display order.
#: A jump of the reference larger than this [deg] discards the reference before it.
RESET_EXCLUDE_DEG = 5.0
RESET_RULE = ('the autopilot\'s estimate is not scored against before a jump it made to itself of '
              'more than 5 deg (EKF2 realigns its yaw in flight and changes its primary '
              'instance: it says it was that far off), back to its previous jump')

SCORE_KEYS = ('samples', 'tilt_rms_deg', 'max_tilt_deg', 'yaw_rms_deg', 'max_yaw_deg',
              'velocity_world_rms', 'velocity_samples')


# --------------------------------------------------------------------------- phases
def airborne(position_ned: np.ndarray, velocity_ned: np.ndarray) -> np.ndarray:
    """Whether each sample is airborne: > 0.5 m above the first position or |v| > 0.5 m/s.

    Args:
        position_ned: Positions [m] NED, ``(N, 3)`` (height above start is ``z0 - z``).
        velocity_ned: Ground velocities [m/s] NED, ``(N, 3)``.

    Returns:
        ``(N,)`` bool.
    """
    position_ned = np.asarray(position_ned, dtype=float)
    height = position_ned[0, 2] - position_ned[:, 2]
    speed = np.linalg.norm(np.asarray(velocity_ned, dtype=float), axis=1)
    return (height > AIRBORNE_HEIGHT_M) | (speed > AIRBORNE_SPEED_M_S)


def _across(t: np.ndarray, values: np.ndarray, window_s: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``values`` at ``t -/+ window/2`` (clipped to the record, interpolated) and the span [s]."""
    lo_t = np.clip(t - 0.5 * window_s, t[0], t[-1])
    hi_t = np.clip(t + 0.5 * window_s, t[0], t[-1])
    lo = np.column_stack([np.interp(lo_t, t, values[:, k]) for k in range(values.shape[1])])
    hi = np.column_stack([np.interp(hi_t, t, values[:, k]) for k in range(values.shape[1])])
    return lo, hi, hi_t - lo_t


def horizontal_acceleration(t: np.ndarray, velocity_ned: np.ndarray,
                            window_s: float = ACCEL_WINDOW_S) -> np.ndarray:
    """Horizontal acceleration [m/s^2] averaged over ``window_s`` centred on each sample.

    Args:
        t: Times [s], ascending, ``(N,)``.
        velocity_ned: Ground velocities [m/s] NED, ``(N, 3)``.
        window_s: The averaging window [s].

    Returns:
        ``|v_xy(t + w/2) - v_xy(t - w/2)| / w``, ``(N,)`` (w clipped at the ends; 0 if empty).
    """
    lo, hi, span = _across(np.asarray(t, float), np.asarray(velocity_ned, float)[:, :2],
                           window_s)
    change = np.linalg.norm(hi - lo, axis=1)
    return np.where(span > 0, change / np.where(span > 0, span, 1.0), 0.0)


def tilt_rate_deg_s(t: np.ndarray, q_ned_frd: np.ndarray,
                    window_s: float = TILT_RATE_WINDOW_S) -> np.ndarray:
    """Rate [deg/s] at which the body down axis turns, over ``window_s`` centred on each sample.

    Args:
        t: Times [s], ascending, ``(N,)``.
        q_ned_frd: Attitudes ``(N, 4)``, ``(w, x, y, z)``.
        window_s: The window [s].

    Returns:
        The angle between the down axes at ``t -/+ w/2`` divided by ``w``, ``(N,)``.
    """
    down = quat_to_matrix(np.asarray(q_ned_frd, float))[:, :, 2]
    lo, hi, span = _across(np.asarray(t, float), down, window_s)
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(lo, hi), axis=1),
                                  np.sum(lo * hi, axis=1)))
    return np.where(span > 0, angle / np.where(span > 0, span, 1.0), 0.0)


def classify_phases(ref: Trajectory) -> np.ndarray:
    """The phase of each reference sample: ``ground``, ``climb``, ``cruise`` or ``manoeuvre``.

    Precedence: ground (not airborne), then climb, then manoeuvre, else cruise
    (thresholds in the module docstring).

    Args:
        ref: The reference trajectory.

    Returns:
        ``(N,)`` array of phase names.
    """
    t = (ref.stamp_ns - ref.stamp_ns[0]) * 1e-9
    up = airborne(ref.position_ned, ref.velocity_ned)
    climb = np.abs(ref.velocity_ned[:, 2]) > CLIMB_SPEED_M_S
    manoeuvre = ((horizontal_acceleration(t, ref.velocity_ned) > MANOEUVRE_ACCEL_M_S2)
                 | (tilt_rate_deg_s(t, ref.q_ned_frd) > MANOEUVRE_TILT_RATE_DEG_S))
    phase = np.full(len(t), 'cruise', dtype='<U9')
    phase[manoeuvre] = 'manoeuvre'
    phase[climb] = 'climb'
    phase[~up] = 'ground'
    return phase


def scope_masks(ref: Trajectory, start: float = 0.0, end: float | None = None
                ) -> dict[str, np.ndarray]:
    """Per scope (:data:`SCOPES`), which reference samples lie in it and in ``[start, end)``.

    Args:
        ref: The reference.
        start: Start [s since the first reference stamp].
        end: End [s], exclusive; ``None`` = the end of the record.

    Returns:
        Scope name -> ``(N,)`` bool.
    """
    t = (ref.stamp_ns - ref.stamp_ns[0]) * 1e-9
    keep = (t >= start) & trusted(ref)
    if end is not None:
        keep &= t < end
    phase = classify_phases(ref)
    masks = {'all': keep, 'airborne': keep & (phase != 'ground')}
    for name in PHASES:
        masks[name] = keep & (phase == name)
    return masks


def trusted(ref: Trajectory) -> np.ndarray:
    """Which reference samples to score against (:data:`RESET_RULE`), ``(N,)`` bool."""
    ok = np.ones(len(ref), dtype=bool)
    previous = np.iinfo(np.int64).min
    for stamp, size_deg in ref.resets:
        if size_deg > RESET_EXCLUDE_DEG:
            ok &= ~((ref.stamp_ns >= previous) & (ref.stamp_ns < stamp))
        previous = stamp
    return ok


def durations(ref: Trajectory, masks: dict[str, np.ndarray]) -> dict[str, float]:
    """Time [s] of each scope: samples x the median reference period."""
    period = float(np.median(np.diff(ref.stamp_ns))) * 1e-9 if len(ref) > 1 else 0.0
    return {name: float(np.count_nonzero(mask)) * period for name, mask in masks.items()}


# --------------------------------------------------------------------------- sampling
@dataclasses.dataclass(frozen=True)
class Sampled:
    """An estimate at the reference stamps.

    Attributes:
        valid: An initialised estimate sample lies within 20 ms, ``(N,)`` bool.
        q_ned_frd: The attitude there (NaN where not valid), ``(N, 4)``.
        velocity_ned: The ground velocity there [m/s] NED (NaN where not valid), ``(N, 3)``.
    """

    valid: np.ndarray
    q_ned_frd: np.ndarray
    velocity_ned: np.ndarray


def sample_at(est_stamp_ns: np.ndarray, est_q_ned_frd: np.ndarray, est_velocity_ned: np.ndarray,
              est_initialized: np.ndarray, stamp_ns: np.ndarray,
              tolerance_ns: int = SAMPLE_TOLERANCE_NS) -> Sampled:
    """The estimate at ``stamp_ns``: interpolated when bracketed within tolerance, else nearest.

    Args:
        est_stamp_ns: Estimate stamps [ns], ascending, ``(M,)``.
        est_q_ned_frd: Estimated attitudes ``(M, 4)``.
        est_velocity_ned: Estimated ground velocities [m/s] NED ``(M, 3)`` (NaN if none).
        est_initialized: Whether each estimate sample is initialised, ``(M,)``.
        stamp_ns: The reference stamps [ns], ``(N,)``.
        tolerance_ns: The largest distance to a usable estimate sample [ns].

    Returns:
        The sampled estimate.
    """
    es = np.asarray(est_stamp_ns, dtype=np.int64)
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    n = len(stamp_ns)
    q_out = np.full((n, 4), np.nan)
    v_out = np.full((n, 3), np.nan)
    if len(es) == 0:
        return Sampled(np.zeros(n, dtype=bool), q_out, v_out)
    ok = np.asarray(est_initialized, dtype=bool) & np.isfinite(est_q_ned_frd).all(axis=1)
    hi = np.clip(np.searchsorted(es, stamp_ns, side='left'), 0, len(es) - 1)
    lo = np.clip(np.searchsorted(es, stamp_ns, side='right') - 1, 0, len(es) - 1)
    d_lo = np.abs(stamp_ns - es[lo])
    d_hi = np.abs(es[hi] - stamp_ns)
    near_lo = (d_lo <= tolerance_ns) & ok[lo]
    near_hi = (d_hi <= tolerance_ns) & ok[hi]
    both = near_lo & near_hi & (es[lo] <= stamp_ns) & (stamp_ns <= es[hi])
    nearest = np.where(near_lo & (~near_hi | (d_lo <= d_hi)), lo, hi)
    valid = near_lo | near_hi
    a = np.where(both, lo, nearest)
    b = np.where(both, hi, nearest)
    span = (es[b] - es[a]).astype(float)
    s = np.where(span > 0, (stamp_ns - es[a]) / np.where(span > 0, span, 1.0), 0.0)
    q = quat_slerp(est_q_ned_frd[a], est_q_ned_frd[b], s)
    v = (1.0 - s)[:, None] * est_velocity_ned[a] + s[:, None] * est_velocity_ned[b]
    q_out[valid] = q[valid]
    v_out[valid] = v[valid]
    return Sampled(valid, q_out, v_out)


# --------------------------------------------------------------------------- scores
def _rms(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(err)))) if err.size else math.nan


def scores(ref: Trajectory, est: Sampled, masks: dict[str, np.ndarray]
           ) -> dict[str, dict[str, float]]:
    """Error statistics of a sampled estimate against the reference, per scope.

    Args:
        ref: The reference.
        est: The estimate at the reference stamps (:func:`sample_at`).
        masks: Scope name -> reference samples in it (:func:`scope_masks`).

    Returns:
        Scope -> ``samples`` (scored stamps), ``tilt_rms_deg``, ``max_tilt_deg``,
        ``yaw_rms_deg``, ``max_yaw_deg`` (largest absolute) [deg],
        ``velocity_world_rms`` [m/s] over the scored stamps with a finite
        estimated velocity, and ``velocity_samples`` (their number); NaN
        when there is none.
    """
    tilt = np.full(len(ref), np.nan)
    yaw = np.full(len(ref), np.nan)
    v = est.valid
    if np.any(v):
        tilt[v], yaw[v], _ = attitude_errors(ref.q_ned_frd[v], est.q_ned_frd[v],
                                             heading_free_tilt=True)
    v_err = np.linalg.norm(est.velocity_ned - ref.velocity_ned, axis=1)
    out: dict[str, dict[str, float]] = {}
    for name, mask in masks.items():
        use = mask & est.valid
        vel = use & np.isfinite(v_err)
        row: dict[str, float] = dict.fromkeys(SCORE_KEYS, math.nan)
        row['samples'] = int(np.count_nonzero(use))
        row['velocity_samples'] = int(np.count_nonzero(vel))
        if row['samples']:
            row['tilt_rms_deg'] = _rms(tilt[use])
            row['max_tilt_deg'] = float(np.max(tilt[use]))
            row['yaw_rms_deg'] = _rms(yaw[use])
            row['max_yaw_deg'] = float(np.max(np.abs(yaw[use])))
            row['velocity_world_rms'] = _rms(v_err[vel])
        out[name] = row
    return out
