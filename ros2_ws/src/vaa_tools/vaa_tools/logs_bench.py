"""``vaa bench logs LOG...``: our estimator on real flight logs, scored against the autopilot.

For every PX4 ULog (``.ulg``) and ArduPilot DataFlash log (``.bin``) given (files or
directories), in a temporary directory: ``vaa import``, then ``vaa compare`` (our
estimator replayed with the aiding the log allows, ahrs Mahony and Madgwick with and
without the magnetometer, all against the autopilot's own estimate, which is a
reference and not truth). One row per log, over the airborne part after ``--start``
seconds: ours (tilt, yaw, ground velocity RMS), the best attitude-only filter's tilt,
the ratio, the import and replay times, and whether each of issue 25's figures is met
(tilt <= 1 deg and <= 0.5 x the best attitude-only filter, yaw <= 3 deg, velocity
<= 0.3 m/s). It prints numbers; it never fails on them (exit 1 only when no log could
be scored). The EKF2 spread column is how far PX4's other EKF2 instances are from its
primary (:func:`ekf2_spread`): the reference's own uncertainty; the mag column how far
the logged magnetometer's heading is from the reference's yaw (RMS, deg,
:func:`mag_heading_vs_reference`).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path
from typing import Any

#: Issue 25's acceptance figures, over the airborne part after 10 s.
TILT_MAX_DEG = 1.0
TILT_RATIO_MAX = 0.5
YAW_MAX_DEG = 3.0
VELOCITY_MAX_M_S = 0.3
KINDS = {'.ulg': 'ulog', '.bin': 'dataflash'}


def add_parser(targets: argparse._SubParsersAction) -> None:
    """Register ``vaa bench logs``."""
    p = targets.add_parser(
        'logs', help='our estimator on real PX4/ArduPilot logs vs the autopilot and ahrs',
        description=__doc__.split('\n\n', 1)[1].replace('%', '%%'),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('logs', nargs='+', type=Path, metavar='LOG',
                   help='.ulg / .bin files, or directories holding them')
    p.add_argument('--start', type=float, default=10.0,
                   help='scoring starts this long after the first reference stamp [s]')
    p.add_argument('--params', type=Path, default=None, help='estimator parameter YAML')
    p.set_defaults(func=run)


def find_logs(paths: list[Path]) -> list[Path]:
    """The .ulg / .bin files named or inside the directories named, sorted, once each."""
    out: list[Path] = []
    for path in paths:
        if path.is_dir():
            out.extend(sorted(p for p in path.rglob('*') if p.suffix.lower() in KINDS))
        elif path.suffix.lower() in KINDS:
            out.append(path)
    return sorted(set(out))


def score_log(log: Path, start: float, params: Path | None) -> dict[str, Any]:
    """Import one log and compare it; the row of the table (``error`` set when it failed)."""
    import contextlib
    import io

    from vaa_tools import cli
    from vaa_tools.compare_cmd import CompareError, compare_bag

    row: dict[str, Any] = {'log': log.name, 'error': None}
    with tempfile.TemporaryDirectory(prefix='vaa_bench_logs_') as tmp:
        bag = Path(tmp) / 'bag'
        t0 = time.perf_counter()
        quiet = io.StringIO()
        with contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
            code = cli.main(['import', KINDS[log.suffix.lower()], str(log), '-o', str(bag)])
        row['import_s'] = time.perf_counter() - t0
        if code != 0:
            lines = [line for line in quiet.getvalue().splitlines() if 'error' in line]
            row['error'] = lines[-1] if lines else f'vaa import exit {code}'
            return row
        t0 = time.perf_counter()
        try:
            flight = compare_bag(bag, params, start, None)
        except CompareError as exc:
            row['error'] = ' '.join(str(exc).split())
            return row
        row['compare_s'] = time.perf_counter() - t0
        row['mag'] = mag_heading_vs_reference(bag, start)
    rows = {r['key']: r for r in flight['estimators']}
    ours = rows['ours']
    if ours['error'] or not ours['scores']:
        row['error'] = ours['error'] or 'no score'
        return row
    air = ours['scores']['airborne']
    row.update(airborne_s=flight['durations_s']['airborne'], tilt=air['tilt_rms_deg'],
               yaw=air['yaw_rms_deg'], velocity=air['velocity_world_rms'],
               notes=ours['notes'], excluded=flight.get('excluded', ''))
    baselines = [(r['scores']['airborne']['tilt_rms_deg'], r['label']) for k, r in rows.items()
                 if k != 'ours' and r['scores'] and
                 math.isfinite(r['scores']['airborne']['tilt_rms_deg'])]
    row['best_tilt'], row['best_label'] = min(baselines) if baselines else (math.nan, '-')
    row['spread'] = ekf2_spread(log, start) if log.suffix.lower() == '.ulg' else None
    return row


def ekf2_spread(log: Path, start: float) -> tuple[float, float] | None:
    """(min, max) over EKF2's other instances of their tilt RMS [deg] against its primary.

    PX4 runs several EKF2 instances (one per IMU and magnetometer pair) and logs each as
    ``estimator_attitude``; ``vehicle_attitude`` is the primary's (the instances that were
    ever primary, ``estimator_selector_status.primary_instance``, are left out). How far
    the autopilot's own instances are from the reference, over its airborne part (0.5 m
    above the start height) after ``start`` s, is how well the reference itself is known:
    a filter closer to it than that is at the reference's noise floor. None without instances.
    """
    import numpy as np
    from pyulog import ULog

    from vaa_tools.evaluate import attitude_errors

    try:
        ulog = ULog(str(log), ['vehicle_attitude', 'estimator_attitude',
                               'vehicle_local_position', 'estimator_selector_status'])
    except Exception:                     # noqa: BLE001 (pyulog raises anything)
        return None
    by_name: dict[str, list[Any]] = {}
    for data in ulog.data_list:
        by_name.setdefault(data.name, []).append(data)
    if not all(k in by_name for k in ('vehicle_attitude', 'estimator_attitude',
                                      'vehicle_local_position')):
        return None
    primary = by_name['vehicle_attitude'][0].data
    local = by_name['vehicle_local_position'][0].data
    t_p = primary['timestamp']
    q_p = np.stack([primary[f'q[{i}]'] for i in range(4)], axis=1)
    z0 = float(np.median(local['z'][:10]))
    primaries = set()                       # instances that were the primary at some time
    for sel in by_name.get('estimator_selector_status', []):
        primaries |= {int(i) for i in np.unique(sel.data['primary_instance'])}
    spreads = []
    for inst in by_name['estimator_attitude']:
        if inst.multi_id in primaries:
            continue
        e = inst.data
        q_e = np.stack([e[f'q[{i}]'] for i in range(4)], axis=1)
        idx = np.clip(np.searchsorted(t_p, e['timestamp']), 0, len(t_p) - 1)
        same = np.abs(t_p[idx].astype(np.int64) - e['timestamp'].astype(np.int64)) < 20_000
        z = np.interp(e['timestamp'], local['timestamp'], local['z'])
        use = same & (z < z0 - 0.5) & ((e['timestamp'] - t_p[0]) * 1e-6 >= start)
        if use.sum() >= 5:
            d = attitude_errors(q_p[idx[use]], q_e[use], heading_free_tilt=True)[0]
            spreads.append(float(np.sqrt(np.mean(d ** 2))))
    return (min(spreads), max(spreads)) if spreads else None


def mag_heading_vs_reference(bag: Path, start: float) -> float | None:
    """RMS [deg] of the logged magnetometer's heading minus the reference's yaw, airborne.

    The heading is the one the magnetometer gives with the reference's own tilt and
    the site's declination (:func:`vaa_tools.baseline.bag_declination_deg`), at every
    magnetometer sample within 60 ms of a reference sample that is scored (airborne,
    trusted, after ``start`` s). A large value says the autopilot's yaw does not follow
    this magnetometer (it learns the magnetometer's biases, or fuses samples the log
    does not hold): no filter that trusts the magnetometer can then match its yaw.
    """
    import numpy as np

    from vaa_common.frames import flu_to_frd
    from vaa_tools import baseline, compare, evaluate

    try:
        ref = evaluate.load_reference(bag)
        rows = evaluate.read_messages(bag, '/uav/mag', 'sensor_msgs/msg/MagneticField')
        declination = math.radians(baseline.bag_declination_deg(bag)[0])
    except evaluate.EvaluationError:
        return None
    if not rows:
        return None
    t_m = np.array([stamp for stamp, _ in rows], dtype=np.int64)
    m = np.array([flu_to_frd((msg.magnetic_field.x, msg.magnetic_field.y,
                              msg.magnetic_field.z)) for _, msg in rows])
    idx = np.clip(np.searchsorted(ref.stamp_ns, t_m), 0, len(ref) - 1)
    use = (np.abs(ref.stamp_ns[idx] - t_m) < 60_000_000) & compare.scope_masks(
        ref, start)['airborne'][idx]
    if np.count_nonzero(use) < 3:
        return None
    # the field in the reference's world frame points at the declination when the
    # magnetometer and the reference's heading agree: the angle left is their difference
    m_ned = np.einsum('nij,nj->ni', evaluate.quat_to_matrix(ref.q_ned_frd[idx[use]]), m[use])
    err = declination - np.arctan2(m_ned[:, 1], m_ned[:, 0])
    err = (err + math.pi) % (2.0 * math.pi) - math.pi
    return float(math.degrees(math.sqrt(float(np.mean(err ** 2)))))


def _checks(row: dict[str, Any]) -> str:
    tilt, best = row['tilt'], row['best_tilt']
    marks = [('tilt', tilt <= TILT_MAX_DEG),
             ('ratio', math.isfinite(best) and tilt <= TILT_RATIO_MAX * best),
             ('yaw', row['yaw'] <= YAW_MAX_DEG), ('v', row['velocity'] <= VELOCITY_MAX_M_S)]
    return ' '.join(name if ok else name.upper() + '!' for name, ok in marks)


def run(args: argparse.Namespace) -> int:
    """Score every log; print the table and how many meet every figure."""
    logs = find_logs(args.logs)
    if not logs:
        print('vaa bench logs: error: no .ulg or .bin log in ' + ', '.join(map(str, args.logs)))
        return 1
    print(f'vaa bench logs: {len(logs)} logs; airborne part after {args.start:g} s; against the '
          'autopilot\'s own estimate (a reference, NOT truth)')
    print(f'{"log":44s} {"air s":>6s} {"tilt":>6s} {"yaw":>6s} {"v m/s":>6s} {"bestAO":>7s} '
          f'{"ratio":>6s} {"EKF2 spread":>11s} {"mag":>5s} {"import":>7s} {"cmp":>6s}  checks '
          '(CAPS! = not met)')
    scored = met = 0
    for log in logs:
        row = score_log(log, args.start, args.params)
        if row['error']:
            print(f'{row["log"][:44]:44s} not scored: {row["error"]}')
            continue
        scored += 1
        checks = _checks(row)
        met += '!' not in checks
        ratio = row['tilt'] / row['best_tilt'] if row['best_tilt'] else math.nan
        mag = '-' if row['mag'] is None else f'{row["mag"]:.1f}'
        spread = ('-' if row['spread'] is None
                  else f'{row["spread"][0]:.2f}-{row["spread"][1]:.2f}')
        print(f'{row["log"][:44]:44s} {row["airborne_s"]:6.1f} {row["tilt"]:6.2f} '
              f'{row["yaw"]:6.2f} {row["velocity"]:6.3f} {row["best_tilt"]:7.2f} {ratio:6.2f} '
              f'{spread:>11s} {mag:>5s} {row["import_s"]:6.2f}s {row["compare_s"]:5.1f}s  '
              f'{checks}')
    print(f'{met} of {scored} scored logs meet every figure (tilt <= {TILT_MAX_DEG:g} deg and '
          f'<= {TILT_RATIO_MAX:g} x the best ahrs filter, yaw <= {YAW_MAX_DEG:g} deg, '
          f'velocity <= {VELOCITY_MAX_M_S:g} m/s)')
    return 0 if scored else 1
