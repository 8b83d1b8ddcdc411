"""``vaa compare BAG``: our estimator and the ahrs baselines against the autopilot, per phase.

vaa compare BAG [--params FILE] [--start 10] [--end S] [--json] [-o REPORT_DIR]

BAG is a flight bag: one written by ``vaa import`` (with ``/reference/odom``,
the autopilot's own estimate: a reference, NOT truth) or by ``vaa sim``
(with ``/sim/truth``, used as truth when present). The command replays our
estimator on the bag into a temporary bag (:func:`run_ours`, the one call of
``vaa_estimator.ros_replay.replay``), runs ahrs' Mahony and Madgwick filters
with and without the magnetometer on its ``/uav/imu`` and ``/uav/mag``, and
prints one table: a row per estimator; tilt RMS, yaw RMS [deg] and ground
velocity RMS [m/s] (ours only: the baselines estimate attitude alone) over the
airborne part and per flight phase (rules in :mod:`vaa_tools.compare`).
Yaws are compared as they are: ours and the autopilot's are both referred to
true north through the declination, and the baselines are turned by the
site's declination (:func:`vaa_tools.baseline.bag_declination_deg`); the
filters without magnetometer have no heading reference and their yaw is not
scored.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

#: Inputs our replay reads (the kinds of vaa_estimator.ros_replay), by the import contract.

#: (key, row label, baseline name or None for ours, without magnetometer).
ESTIMATORS: tuple[tuple[str, str, str | None, bool], ...] = (
    ('ours', 'ours (av_estimator)', None, False),
    ('mahony', 'Mahony MARG', 'mahony', False),
    ('mahony_no_mag', 'Mahony IMU only', 'mahony', True),
    ('madgwick', 'Madgwick MARG', 'madgwick', False),
    ('madgwick_no_mag', 'Madgwick IMU only', 'madgwick', True),
)

#: The columns: scope, then (score key, header, format) per metric.
TABLE_SCOPES = ('airborne', 'ground', 'climb', 'cruise', 'manoeuvre')
METRICS = (('tilt_rms_deg', 'tilt', '{:.2f}'), ('yaw_rms_deg', 'yaw', '{:.2f}'),
           ('velocity_world_rms', 'v', '{:.3f}'))

REFERENCE_LABEL = 'reference (autopilot estimate, not truth)'
TRUTH_LABEL = 'truth (simulator, /sim/truth)'


class CompareError(Exception):
    """The bag cannot be compared (missing, no reference or truth, no overlap)."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa compare``."""
    from vaa_tools.compare import PHASE_RULE, RESET_RULE

    p = sub.add_parser(
        'compare', help="our estimator and the ahrs baselines against the autopilot's "
                        'estimate (or the truth), per flight phase',
        description='Score estimators on one flight bag: ours (av_estimator, replayed on the '
                    'bag with aiding auto: motion capture, else GPS, else none), and ahrs\' '
                    'Mahony and Madgwick with and without the magnetometer, against the bag\'s '
                    '/reference/odom, the autopilot\'s own estimate of an imported log (a '
                    'reference, NOT truth), or against /sim/truth in a vaa sim bag (truth). '
                    'Columns: tilt RMS, yaw RMS [deg] and ground velocity RMS [m/s] (ours only) '
                    'over the airborne part and per phase, from the reference: '
                    + PHASE_RULE + '. The estimates are sampled at the reference stamps '
                    '(within 20 ms), over [--start, --end) s since the first reference stamp. '
                    'Tilt is the angle between the estimated and the reference direction of '
                    'gravity in body axes (a heading difference does not enter it). '
                    'Yaws are compared as they are (ours and the autopilot\'s both refer to '
                    'true north through the declination; the baselines are turned by the '
                    'site\'s declination); the filters without magnetometer have no heading '
                    'reference and their yaw is not scored ("-"). Not scored: ' + RESET_RULE
                    + '.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('bag', type=Path, metavar='BAG',
                   help='flight bag (vaa import output, or a vaa sim bag)')
    p.add_argument('--params', type=Path, default=None, metavar='FILE',
                   help='ROS parameter YAML for our estimator (as vaa replay --params)')
    p.add_argument('--reference-topic', default='/reference/odom',
                   help='nav_msgs/Odometry topic of the autopilot\'s estimate')
    p.add_argument('--start', type=float, default=10.0,
                   help='start of the scoring [s since the first reference stamp]')
    p.add_argument('--end', type=float, default=None,
                   help='end of the scoring [s], exclusive; None = the end of the record')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('-o', '--output', type=Path, default=None, metavar='REPORT_DIR',
                   help='also write the table as REPORT_DIR/compare_BAGNAME.md')
    p.set_defaults(func=run)


def _error(text: str, code: int) -> int:
    print(f'vaa compare: error: {" ".join(text.split())}', file=sys.stderr)
    return code


def run(args: argparse.Namespace) -> int:
    """Execute ``vaa compare``; returns the exit code."""
    if not math.isfinite(args.start) or args.start < 0.0:
        return _error('--start must be a finite time >= 0 s', 2)
    if args.end is not None and not args.end > args.start:
        return _error('--end must be after --start', 2)
    from vaa_tools.progress import Progress

    bar = Progress(f'vaa compare: replaying {args.bag.name}', 1.0)
    try:
        flight = compare_bag(args.bag, args.params, args.start, args.end, args.reference_topic,
                             progress=bar.update)
    except CompareError as exc:
        bar.close()
        return _error(str(exc), 1)
    bar.close()
    if args.json:
        print(json.dumps(_json_safe(flight)))
    else:
        print(format_text(flight))
    if args.output is not None:
        path = args.output / f'compare_{args.bag.name}.md'
        try:
            args.output.mkdir(parents=True, exist_ok=True)
            path.write_text(format_markdown(flight), encoding='utf-8')
        except OSError as exc:
            return _error(f'cannot write {path}: {exc}', 1)
        print(f'wrote {path}', file=sys.stderr if args.json else sys.stdout)
    scored = [e for e in flight['estimators'] if e['error'] is None]
    return 0 if scored else 1


def run_ours(bag: Path, out_bag: Path, params: Path | None, progress: Any = None
             ) -> tuple[Any, list[str]]:
    """Replay our estimator on ``bag`` into ``out_bag`` (aiding auto, the default topics).

    Returns:
        ``(ReplayResult, notes)``, the notes the replay's own lines (aiding,
        GPS latency, declination).

    Raises:
        vaa_estimator.ros_replay.ReplayError: If the bag cannot be replayed.
    """
    from vaa_estimator import ros_replay

    result = ros_replay.replay(bag, out_bag, dict(ros_replay.DEFAULT_TOPICS), params,
                               progress=progress, aiding='auto')
    return result, [str(n) for n in result.notes]


def _topics(bag: Path) -> set[str]:
    from vaa_bag import BagError, read_metadata

    try:
        info = read_metadata(bag)
    except BagError as exc:
        raise CompareError(str(exc)) from None
    return {t['topic_metadata']['name'] for t in info.get('topics_with_message_count', [])
            if t.get('message_count', 1)}


def load_against(bag: Path, reference_topic: str) -> tuple[Any, str]:
    """The trajectory to score against: /sim/truth if the bag has it, else the reference.

    Returns:
        ``(Trajectory, description)``.

    Raises:
        CompareError: If the bag has neither or it cannot be read.
    """
    from vaa_tools import evaluate

    topics = _topics(bag)
    try:
        if evaluate.TRUTH_TOPIC in topics:
            truth = evaluate.load_truth(bag)
            return evaluate.trajectory_of_truth(truth), (
                f'{TRUTH_LABEL}: {len(truth)} samples')
        if reference_topic in topics:
            ref = evaluate.load_reference(bag, reference_topic)
            dropped = f', {ref.dropped} invalid dropped' if ref.dropped else ''
            return ref, f'{REFERENCE_LABEL}: {reference_topic}, {len(ref)} samples{dropped}'
    except evaluate.EvaluationError as exc:
        raise CompareError(str(exc)) from None
    raise CompareError(f'{bag} has neither {reference_topic} (the autopilot\'s estimate of an '
                       f'imported flight) nor {evaluate.TRUTH_TOPIC} (a vaa sim bag)')


def compare_bag(bag: Path, params: Path | None, start: float, end: float | None,
                reference_topic: str = '/reference/odom', progress: Any = None
                ) -> dict[str, Any]:
    """Score every estimator of :data:`ESTIMATORS` on one flight bag.

    Args:
        bag: The flight bag.
        params: Parameter file for our estimator, or ``None``.
        start: Start [s since the first reference stamp].
        end: End [s], exclusive, or ``None``.
        reference_topic: The autopilot's estimate (used when the bag has no /sim/truth).
        progress: Called with the replay's progress in [0, 1].

    Returns:
        The flight: ``bag``, ``against`` (what the scores are against),
        ``reference_is_truth``, ``interval``, ``declination_deg`` and
        ``declination_source`` (for the baselines), ``phase_rule``,
        ``durations_s`` per scope, and ``estimators``: per estimator ``key``,
        ``label``, ``notes``, ``error`` (``None``, or why it has no scores)
        and ``scores`` (scope -> :func:`vaa_tools.compare.scores` row).

    Raises:
        CompareError: If the bag or its reference cannot be read, or the
            reference has no sample in the interval.
    """
    from vaa_estimator.ros_replay import ReplayError
    from vaa_tools import baseline, compare, evaluate
    from vaa_tools.evaluate_cmd import reference_scores, run_baseline

    bag = Path(bag)
    ref, against = load_against(bag, reference_topic)
    masks = compare.scope_masks(ref, start, end)
    if not masks['all'].any():
        raise CompareError(f'{bag}: the reference has no sample in [{start:g}, '
                           f'{"end" if end is None else f"{end:g}"}) s '
                           f'(it lasts {(ref.stamp_ns[-1] - ref.stamp_ns[0]) * 1e-9:.1f} s)')
    try:
        declination, source = baseline.bag_declination_deg(bag)
    except evaluate.EvaluationError as exc:
        raise CompareError(str(exc)) from None
    rows: list[dict[str, Any]] = []
    for key, label, name, no_mag in ESTIMATORS:
        row: dict[str, Any] = {'key': key, 'label': label, 'notes': [], 'error': None,
                               'scores': None, 'yaw_scored': not no_mag,
                               'velocity_scored': name is None}
        try:
            if name is None:
                with tempfile.TemporaryDirectory(prefix='vaa_compare_') as tmp:
                    _, row['notes'] = run_ours(bag, Path(tmp) / 'ours', params, progress)
                    est = evaluate.load_estimates(Path(tmp) / 'ours')
            else:
                est, _, _ = run_baseline(name, bag, no_mag, declination)
        except (ReplayError, evaluate.EvaluationError) as exc:
            row['error'] = ' '.join(str(exc).split())
            rows.append(row)
            continue
        scores = reference_scores(est, ref, start, end, no_yaw=no_mag)
        if isinstance(scores, str):
            row['error'] = scores
        else:
            row['scores'] = scores
        rows.append(row)
    return {
        'bag': str(bag), 'against': against, 'reference_is_truth': bool(ref.is_truth),
        'interval': {'start_s': start, 'end_s': end},
        'declination_deg': declination, 'declination_source': source,
        'phase_rule': compare.PHASE_RULE, 'durations_s': compare.durations(ref, masks),
        'excluded': _excluded(ref),
        'estimators': rows,
    }


# --------------------------------------------------------------------------- output
def _cell(row: dict[str, Any], scope: str, key: str, fmt: str) -> str:
    if row['scores'] is None:
        return '-'
    value = row['scores'][scope][key]
    return fmt.format(value) if isinstance(value, float) and math.isfinite(value) else '-'


def _excluded(ref: Any) -> str:
    """What :func:`vaa_tools.compare.trusted` leaves out of the scores, in one line."""
    from vaa_tools import compare

    big = [(t, d) for t, d in ref.resets if d > compare.RESET_EXCLUDE_DEG]
    if not big:
        return 'nothing (the reference made no jump of more than 5 deg to itself)'
    t0 = ref.stamp_ns[0]
    jumps = ', '.join(f'{d:.0f} deg at {(t - t0) * 1e-9:.1f} s' for t, d in big)
    left = np.count_nonzero(~compare.trusted(ref)) / max(len(ref), 1)
    return f'{100 * left:.0f} % of the reference, before its jumps of {jumps}'


def _header_lines(flight: dict[str, Any]) -> list[tuple[str, str]]:
    end = flight['interval']['end_s']
    first = 'truth' if flight['reference_is_truth'] else 'reference'
    interval = (f'[{flight["interval"]["start_s"]:g}, {"end" if end is None else f"{end:g}"}) '
                f's since the first {first} stamp; estimates at the {first} stamps '
                '(within 20 ms)')
    d = flight['durations_s']
    phases = (f'airborne {d["airborne"]:.1f} s = climb {d["climb"]:.1f} + cruise '
              f'{d["cruise"]:.1f} + manoeuvre {d["manoeuvre"]:.1f}; ground {d["ground"]:.1f} s')
    lines = [('against', flight['against']), ('interval', interval), ('phases', phases),
             ('rule', flight['phase_rule']),
             ('not scored', flight['excluded']),
             ('declination', f'{flight["declination_deg"]:+.2f} deg for the baselines '
                             f'({flight["declination_source"]})')]
    for row in flight['estimators']:
        for note in row['notes']:
            lines.append((row['key'], note))
    return lines


def _footnotes(flight: dict[str, Any]) -> list[str]:
    notes = ['RMS errors; tilt (between the gravity directions in body axes) and yaw [deg], '
             'v = ground velocity [m/s] (ours only: the baselines estimate attitude alone); '
             'yaw "-" for the filters without magnetometer (no heading reference); "-" also '
             'where a phase has no sample.']
    if not flight['reference_is_truth']:
        notes.append('The reference is the autopilot\'s own estimate, not truth: a '
                     'difference is not an error of ours alone.')
    for row in flight['estimators']:
        if row['error'] is not None:
            notes.append(f'{row["label"]}: not scored: {row["error"]}')
    return notes


def format_text(flight: dict[str, Any]) -> str:
    """The table for a terminal (fixed-width columns)."""
    out = [f'vaa compare: {flight["bag"]}']
    out += [f'  {k + ":":<13s}{v}' for k, v in _header_lines(flight)]
    name_w, cell_w = 20, 6
    group_w = len(METRICS) * (cell_w + 1) - 1
    d = flight['durations_s']
    out.append('')
    out.append(f'{"":<{name_w}s}' + ''.join(
        f' | {f"{s} {d[s]:.0f} s":^{group_w}s}' for s in TABLE_SCOPES))
    out.append(f'{"estimator":<{name_w}s}' + ''.join(
        ' | ' + ' '.join(f'{h:>{cell_w}s}' for _, h, _ in METRICS) for _ in TABLE_SCOPES))
    out.append('-' * len(out[-1]))
    for row in flight['estimators']:
        out.append(f'{row["label"]:<{name_w}s}' + ''.join(
            ' | ' + ' '.join(f'{_cell(row, s, k, f):>{cell_w}s}' for k, _, f in METRICS)
            for s in TABLE_SCOPES))
    out.append('')
    out += _footnotes(flight)
    return '\n'.join(out)


def format_markdown(flight: dict[str, Any]) -> str:
    """The table as a markdown page."""
    out = [f'# vaa compare: `{flight["bag"]}`', '']
    out += [f'- **{k}**: {v}' for k, v in _header_lines(flight)]
    d = flight['durations_s']
    header = ['estimator'] + [f'{s} ({d[s]:.0f} s) {h} [{"m/s" if k.startswith("v") else "deg"}]'
                              for s in TABLE_SCOPES for k, h, _ in METRICS]
    out += ['', '| ' + ' | '.join(header) + ' |',
            '|' + '|'.join(['---'] + ['---:'] * (len(header) - 1)) + '|']
    for row in flight['estimators']:
        cells = [row['label']] + [_cell(row, s, k, f) for s in TABLE_SCOPES
                                  for k, _, f in METRICS]
        out.append('| ' + ' | '.join(cells) + ' |')
    out.append('')
    out += [f'- {n}' for n in _footnotes(flight)]
    return '\n'.join(out) + '\n'


def _json_safe(value: Any) -> Any:
    """NaN and infinities as null (JSON has none), recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value
