"""``vaa evaluate``: estimate accuracy against the simulator's truth or the autopilot's estimate.

vaa evaluate ESTIMATE_BAG --truth SIM_BAG [--start 10] [--end S] [--topic T] [--json]
vaa evaluate --baseline mahony --truth SIM_BAG     an attitude-only baseline on SIM_BAG
                                                   (mahony or madgwick; --no-mag: IMU only)
vaa evaluate ESTIMATE_BAG --reference REF_BAG [--reference-topic /reference/odom]
                                                   against the autopilot's own estimate of
                                                   an imported flight: a reference, not truth
vaa evaluate --baseline madgwick --reference REF_BAG
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

#: Unit and format of each printed value.
ROWS: dict[str, tuple[str, str]] = {
    'samples': ('', '{:.0f}'),
    'tilt_rms_deg': ('deg', '{:.3f}'),
    'max_tilt_deg': ('deg', '{:.3f}'),
    'yaw_rms_deg': ('deg', '{:.3f}'),
    'max_yaw_deg': ('deg', '{:.3f}'),
    'attitude_rms_deg': ('deg', '{:.3f}'),
    'velocity_world_rms': ('m/s', '{:.4f}'),
    'velocity_body_rms': ('m/s', '{:.4f}'),
    'wind_horizontal_rms': ('m/s', '{:.4f}'),
    'gyro_bias_rms': ('rad/s', '{:.5f}'),
    'accel_bias_rms': ('m/s^2', '{:.4f}'),
    'drag_coefficient_rms': ('s/m', '{:.5f}'),
    'attitude_convergence_s': ('s', '{:.3f}'),
    'us_per_update': ('us', '{:.1f}'),
}

#: Rows of the table against a reference (scores of vaa_tools.compare), unit and format.
REFERENCE_ROWS: dict[str, tuple[str, str]] = {
    'samples': ('', '{:.0f}'),
    'tilt_rms_deg': ('deg', '{:.3f}'),
    'max_tilt_deg': ('deg', '{:.3f}'),
    'yaw_rms_deg': ('deg', '{:.3f}'),
    'max_yaw_deg': ('deg', '{:.3f}'),
    'velocity_world_rms': ('m/s', '{:.4f}'),
    'velocity_samples': ('', '{:.0f}'),
}

#: What a reference is, in every table and JSON object scored against one.
REFERENCE_LABEL = "against the autopilot's estimate (reference, not truth)"

#: Attitude error bound of the printed convergence time [deg].
CONVERGENCE_THRESHOLD_DEG = 2.0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa evaluate``."""
    from vaa_tools.compare import AIRBORNE_RULE

    p = sub.add_parser(
        'evaluate', help='estimate errors against the simulator ground truth',
        description='Compare the estimator output of a bag (vaa_msgs/EstimatorState) with the '
                    'ground truth of the simulated flight (/sim/truth of the vaa sim bag): '
                    'tilt, yaw and attitude RMS [deg], velocity, wind and bias RMS, over '
                    '[--start, --end) seconds since the first truth stamp, initialised samples '
                    'only, and the time after which the attitude error stays below 2 deg. '
                    'With --reference instead, against the autopilot\'s own estimate of an '
                    'imported flight (nav_msgs/Odometry, map ENU / base_link FLU, its twist the '
                    'body ground velocity): a reference, NOT truth. The estimate is sampled at '
                    'the reference stamps (interpolated, or the nearest sample, within 20 ms); '
                    'tilt RMS and max, yaw RMS (the wrapped heading difference; both yaws are '
                    'referred to true north, compared as they are) [deg] and ground velocity '
                    'RMS [m/s], over [--start, --end) s since the first reference stamp and '
                    'over its airborne part (' + AIRBORNE_RULE + '); the tilt there is the '
                    'angle between the gravity directions in body axes (no heading error '
                    'enters it). '
                    'With --baseline mahony or madgwick, that attitude-only MARG filter of the '
                    'ahrs package is run on the IMU and magnetometer of the truth (or '
                    'reference) bag instead; --no-mag runs it on the IMU alone (its heading is '
                    'then arbitrary and its yaw is not scored).',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('estimate', nargs='?', type=Path, metavar='ESTIMATE_BAG',
                   help='bag with the estimator output (omit with --baseline)')
    against = p.add_mutually_exclusive_group(required=True)
    against.add_argument('--truth', type=Path, metavar='SIM_BAG',
                         help='bag written by vaa sim (with /sim/truth)')
    against.add_argument('--reference', type=Path, metavar='REF_BAG',
                         help='imported flight bag with the autopilot\'s estimate '
                              '(a reference, not truth)')
    p.add_argument('--reference-topic', default='/reference/odom',
                   help='nav_msgs/Odometry topic of the reference in REF_BAG')
    p.add_argument('--start', type=float, default=10.0,
                   help='start of the evaluation [s since the first truth or reference stamp]')
    p.add_argument('--end', type=float, default=None,
                   help='end of the evaluation [s], exclusive; None = the end of the record')
    p.add_argument('--topic', default='/uav/estimator/state', help='estimate topic')
    p.add_argument('--baseline', choices=['mahony', 'madgwick'], default=None,
                   help='evaluate a baseline filter run on the truth (reference) bag\'s sensors')
    p.add_argument('--no-mag', action='store_true',
                   help='run the baseline without the magnetometer (updateIMU; yaw not scored)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=run)


def _error(text: str, code: int) -> int:
    print(f'vaa evaluate: error: {" ".join(text.split())}', file=sys.stderr)
    return code


def _finite_or_none(value: Any) -> Any:
    """JSON has no NaN or Infinity: write them as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run(args: argparse.Namespace) -> int:
    """Execute ``vaa evaluate``; returns the exit code."""
    if (args.estimate is None) == (args.baseline is None):
        return _error('give ESTIMATE_BAG or --baseline (one of them)', 2)
    if not math.isfinite(args.start) or args.start < 0.0:
        return _error('--start must be a finite time >= 0 s', 2)
    if args.end is not None and not args.end > args.start:
        return _error('--end must be after --start', 2)
    if args.no_mag and args.baseline is None:
        return _error('--no-mag applies to --baseline only', 2)
    if args.reference is not None:
        return _run_reference(args)
    values = evaluate_bags(args.estimate, args.truth, args.start, args.end, args.topic,
                           args.baseline, args.no_mag)
    if isinstance(values, str):
        return _error(values, 1)
    if args.json:
        print(json.dumps({k: _finite_or_none(v) for k, v in values.items()}))
        return 0
    print(f'estimate: {values["estimate"]}')
    print(f'truth:    {values["truth"]}')
    end = 'end' if args.end is None else f'{args.end:g}'
    print(f'interval: [{args.start:g}, {end}) s since the first truth stamp, initialised only')
    if args.no_mag:
        print('no magnetometer: yaw not scored, tilt between the gravity directions in body '
              'axes')
    width = max(len(k) for k in ROWS)
    for key, (unit, fmt) in ROWS.items():
        if key not in values:
            continue
        value = values[key]
        text = fmt.format(value) if math.isfinite(value) else str(value)
        print(f'  {key:<{width}s} {text:>12s}  {unit}'.rstrip())
    return 0


def evaluate_bags(estimate: Path | None, truth_bag: Path, start: float, end: float | None,
                  topic: str, baseline: str | None, no_mag: bool = False) -> dict[str, Any] | str:
    """Metrics of an estimate bag (or a baseline run on the truth bag) against its truth.

    Args:
        estimate: The estimate bag, or ``None`` with ``baseline``.
        truth_bag: The simulator bag.
        start: Start of the evaluation [s since the first truth stamp].
        end: Its end [s], or ``None``.
        topic: The estimate topic.
        baseline: ``'mahony'``, ``'madgwick'`` or ``None``.
        no_mag: Run the baseline without the magnetometer (its yaw is then NaN
            and its tilt heading-free: see vaa_tools.evaluate.attitude_errors).

    Returns:
        ``estimate`` and ``truth`` (descriptions), the metrics of
        :func:`vaa_tools.evaluate.metrics`, ``attitude_convergence_s`` and, for
        a baseline, ``us_per_update``; or a one-line error message.
    """
    from vaa_tools import baseline as baselines
    from vaa_tools import evaluate

    try:
        truth = evaluate.load_truth(truth_bag)
        extra: dict[str, Any] = {}
        if baseline is not None:
            est, extra['us_per_update'], label = run_baseline(
                baseline, truth_bag, no_mag, baselines.DEFAULT_DECLINATION_DEG)
        else:
            est = evaluate.load_estimates(estimate, topic)
            label = f'{estimate} {topic} ({len(est)} messages)'
    except evaluate.EvaluationError as exc:
        return str(exc)
    truth_label = f'{truth_bag} {evaluate.TRUTH_TOPIC} ({len(truth)} samples)'
    values: dict[str, Any] = {'estimate': label, 'truth': truth_label}
    values.update(evaluate.metrics(truth, est, start, end, heading_free_tilt=no_mag))
    values['attitude_convergence_s'] = evaluate.convergence_time(
        truth, est, CONVERGENCE_THRESHOLD_DEG, 'attitude')
    if no_mag:
        values.update(dict.fromkeys(('yaw_rms_deg', 'max_yaw_deg', 'attitude_rms_deg',
                                     'attitude_convergence_s'), math.nan))
    values.update(extra)
    return values


#: The baselines, by their ``--baseline`` name.
BASELINES = ('mahony', 'madgwick')


def run_baseline(name: str, bag: Path, no_mag: bool, declination_deg: float
                 ) -> tuple[Any, float, str]:
    """Run one ahrs baseline on a bag's ``/uav/imu`` (and ``/uav/mag``).

    Args:
        name: ``'mahony'`` or ``'madgwick'``.
        bag: The bag with the sensors.
        no_mag: Without the magnetometer (``updateIMU``).
        declination_deg: Declination [deg, east positive] from magnetic to true north.

    Returns:
        ``(estimates, us_per_update, label)``.

    Raises:
        vaa_tools.evaluate.EvaluationError: If a topic is missing.
        ValueError: For an unknown name.
    """
    from vaa_tools import baseline as baselines

    mag = 'IMU only, no magnetometer' if no_mag else 'MARG'
    if name == 'mahony':
        est, us = baselines.run_mahony(bag, declination_deg=declination_deg,
                                       use_mag=not no_mag)
        label = (f'baseline mahony (ahrs Mahony {mag}, k_P {baselines.DEFAULT_K_P}, '
                 f'k_I {baselines.DEFAULT_K_I}) on {bag}')
    elif name == 'madgwick':
        est, us = baselines.run_madgwick(bag, declination_deg=declination_deg,
                                         use_mag=not no_mag)
        label = (f'baseline madgwick (ahrs Madgwick {mag}, gain '
                 f'{baselines.DEFAULT_MADGWICK_GAIN}) on {bag}')
    else:
        raise ValueError(f'unknown baseline {name!r}; known: {", ".join(BASELINES)}')
    return est, us, label


def reference_scores(est: Any, ref: Any, start: float, end: float | None,
                     no_yaw: bool = False) -> dict[str, dict[str, float]] | str:
    """Scores of estimates against a reference per scope (vaa_tools.compare), or an error.

    Args:
        est: :class:`vaa_tools.evaluate.Estimates`.
        ref: :class:`vaa_tools.evaluate.Trajectory`.
        start: Start [s since the first reference stamp].
        end: End [s], exclusive, or ``None``.
        no_yaw: Blank the yaw scores (a filter without a heading reference).

    Returns:
        Scope -> scores, or a one-line message when no estimate sample lies
        within 20 ms of a reference stamp in ``[start, end)``.
    """
    from vaa_tools import compare

    masks = compare.scope_masks(ref, start, end)
    if not np.any(masks['all']):
        return f'the reference has no sample in [{start:g}, {end if end is not None else "end"}) s'
    sampled = compare.sample_at(est.stamp_ns, est.q_ned_frd, est.velocity_world_ned,
                                est.initialized, ref.stamp_ns)
    if not np.any(sampled.valid & masks['all']):
        return ('no initialised estimate sample within 20 ms of a reference stamp in '
                f'[{start:g}, {end if end is not None else "end"}) s: the estimate '
                f'({_span(est.stamp_ns)}) and the reference ({_span(ref.stamp_ns)}) do not '
                'overlap in time')
    out = compare.scores(ref, sampled, masks)
    if no_yaw:
        for row in out.values():
            row['yaw_rms_deg'] = row['max_yaw_deg'] = math.nan
    return out


def _span(stamp_ns: np.ndarray) -> str:
    return f'stamps {stamp_ns[0] * 1e-9:.3f} to {stamp_ns[-1] * 1e-9:.3f} s'


def _run_reference(args: argparse.Namespace) -> int:
    """``vaa evaluate ... --reference REF_BAG``: the table against the autopilot's estimate."""
    from vaa_tools import baseline as baselines
    from vaa_tools import compare, evaluate

    try:
        ref = evaluate.load_reference(args.reference, args.reference_topic)
        if args.baseline is not None:
            declination, source = baselines.bag_declination_deg(args.reference)
            est, us, label = run_baseline(args.baseline, args.reference, args.no_mag,
                                          declination)
            label += f', declination {declination:+.2f} deg ({source})'
        else:
            est = evaluate.load_estimates(args.estimate, args.topic)
            label = f'{args.estimate} {args.topic} ({len(est)} messages)'
    except evaluate.EvaluationError as exc:
        return _error(str(exc), 1)
    scores = reference_scores(est, ref, args.start, args.end, no_yaw=args.no_mag)
    if isinstance(scores, str):
        return _error(scores, 1)
    dropped = f', {ref.dropped} invalid dropped' if ref.dropped else ''
    ref_label = f'{args.reference} {args.reference_topic} ({len(ref)} samples{dropped})'
    durations = compare.durations(ref, compare.scope_masks(ref, args.start, args.end))
    if args.json:
        values: dict[str, Any] = {'estimate': label, 'reference': ref_label,
                                  'against': REFERENCE_LABEL, 'reference_is_truth': False}
        for scope in ('all', 'airborne'):
            prefix = '' if scope == 'all' else 'airborne_'
            values.update({prefix + k: v for k, v in scores[scope].items()})
        values['airborne_s'] = durations['airborne']
        if args.baseline is not None:
            values['us_per_update'] = us
        print(json.dumps({k: _finite_or_none(v) for k, v in values.items()}))
        return 0
    print(REFERENCE_LABEL)
    print(f'estimate:  {label}')
    print(f'reference: {ref_label}')
    end = 'end' if args.end is None else f'{args.end:g}'
    print(f'interval:  [{args.start:g}, {end}) s since the first reference stamp '
          f'({durations["all"]:.1f} s); the estimate at the reference stamps (within 20 ms)')
    print(f'airborne:  {durations["airborne"]:.1f} s ({compare.AIRBORNE_RULE})')
    if args.no_mag:
        print('yaw:       not scored (no magnetometer: the heading is arbitrary)')
    width = max(len(k) for k in REFERENCE_ROWS)
    print(f'  {"":<{width}s} {"all":>12s} {"airborne":>12s}')
    for key, (unit, fmt) in REFERENCE_ROWS.items():
        cells = [scores[scope][key] for scope in ('all', 'airborne')]
        text = [fmt.format(v) if math.isfinite(v) else str(v) for v in cells]
        print(f'  {key:<{width}s} {text[0]:>12s} {text[1]:>12s}  {unit}'.rstrip())
    return 0
