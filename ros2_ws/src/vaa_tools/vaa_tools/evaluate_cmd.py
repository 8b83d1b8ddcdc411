"""``vaa evaluate``: estimate accuracy against the simulator's ground truth.

vaa evaluate ESTIMATE_BAG --truth SIM_BAG [--start 10] [--end S] [--topic T] [--json]
vaa evaluate --baseline mahony --truth SIM_BAG     an attitude-only baseline on SIM_BAG
                                                   (mahony or madgwick)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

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

#: Attitude error bound of the printed convergence time [deg].
CONVERGENCE_THRESHOLD_DEG = 2.0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa evaluate``."""
    p = sub.add_parser(
        'evaluate', help='estimate errors against the simulator ground truth',
        description='Compare the estimator output of a bag (vaa_msgs/EstimatorState) with the '
                    'ground truth of the simulated flight (/sim/truth of the vaa sim bag): '
                    'tilt, yaw and attitude RMS [deg], velocity, wind and bias RMS, over '
                    '[--start, --end) seconds since the first truth stamp, initialised samples '
                    'only, and the time after which the attitude error stays below 2 deg. '
                    'With --baseline mahony or madgwick, that attitude-only MARG filter of the '
                    'ahrs package is run on the IMU and magnetometer of the truth bag instead.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('estimate', nargs='?', type=Path, metavar='ESTIMATE_BAG',
                   help='bag with the estimator output (omit with --baseline)')
    p.add_argument('--truth', type=Path, required=True, metavar='SIM_BAG',
                   help='bag written by vaa sim (with /sim/truth)')
    p.add_argument('--start', type=float, default=10.0,
                   help='start of the evaluation [s since the first truth stamp]')
    p.add_argument('--end', type=float, default=None,
                   help='end of the evaluation [s], exclusive; None = the end of the record')
    p.add_argument('--topic', default='/uav/estimator/state', help='estimate topic')
    p.add_argument('--baseline', choices=['mahony', 'madgwick'], default=None,
                   help='evaluate a baseline filter run on the truth bag\'s sensors')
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
    values = evaluate_bags(args.estimate, args.truth, args.start, args.end, args.topic,
                           args.baseline)
    if isinstance(values, str):
        return _error(values, 1)
    if args.json:
        print(json.dumps({k: _finite_or_none(v) for k, v in values.items()}))
        return 0
    print(f'estimate: {values["estimate"]}')
    print(f'truth:    {values["truth"]}')
    end = 'end' if args.end is None else f'{args.end:g}'
    print(f'interval: [{args.start:g}, {end}) s since the first truth stamp, initialised only')
    width = max(len(k) for k in ROWS)
    for key, (unit, fmt) in ROWS.items():
        if key not in values:
            continue
        value = values[key]
        text = fmt.format(value) if math.isfinite(value) else str(value)
        print(f'  {key:<{width}s} {text:>12s}  {unit}'.rstrip())
    return 0


def evaluate_bags(estimate: Path | None, truth_bag: Path, start: float, end: float | None,
                  topic: str, baseline: str | None) -> dict[str, Any] | str:
    """Metrics of an estimate bag (or a baseline run on the truth bag) against its truth.

    Args:
        estimate: The estimate bag, or ``None`` with ``baseline``.
        truth_bag: The simulator bag.
        start: Start of the evaluation [s since the first truth stamp].
        end: Its end [s], or ``None``.
        topic: The estimate topic.
        baseline: ``'mahony'``, ``'madgwick'`` or ``None``.

    Returns:
        ``estimate`` and ``truth`` (descriptions), the metrics of
        :func:`vaa_tools.evaluate.metrics`, ``attitude_convergence_s`` and, for
        a baseline, ``us_per_update``; or a one-line error message.
    """
    from vaa_tools import evaluate

    try:
        truth = evaluate.load_truth(truth_bag)
        extra: dict[str, Any] = {}
        if baseline == 'mahony':
            from vaa_tools import baseline as baselines

            est, extra['us_per_update'] = baselines.run_mahony(truth_bag)
            label = (f'baseline mahony (ahrs Mahony MARG, k_P {baselines.DEFAULT_K_P}, '
                     f'k_I {baselines.DEFAULT_K_I}) on {truth_bag}')
        elif baseline == 'madgwick':
            from vaa_tools import baseline as baselines

            est, extra['us_per_update'] = baselines.run_madgwick(truth_bag)
            label = (f'baseline madgwick (ahrs Madgwick MARG, gain '
                     f'{baselines.DEFAULT_MADGWICK_GAIN}) on {truth_bag}')
        else:
            est = evaluate.load_estimates(estimate, topic)
            label = f'{estimate} {topic} ({len(est)} messages)'
    except evaluate.EvaluationError as exc:
        return str(exc)
    truth_label = f'{truth_bag} {evaluate.TRUTH_TOPIC} ({len(truth)} samples)'
    values: dict[str, Any] = {'estimate': label, 'truth': truth_label}
    values.update(evaluate.metrics(truth, est, start, end))
    values['attitude_convergence_s'] = evaluate.convergence_time(
        truth, est, CONVERGENCE_THRESHOLD_DEG, 'attitude')
    values.update(extra)
    return values
