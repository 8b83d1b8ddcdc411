"""``vaa calibrate drag|mag-current BAG [-o PARAMS.yaml]``: offline calibrations (calibrate.py).

The written YAML is an av_estimator parameter file: ``vaa replay --params`` and
the node (``scripts/start.sh`` parameter files) load it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa calibrate``."""
    p = sub.add_parser('calibrate', help='drag coefficient and magnetometer calibration',
                       description='Calibrations from a flight bag; each prints its result and '
                                   'writes an av_estimator parameter YAML with -o.')
    kinds = p.add_subparsers(dest='kind', metavar='KIND')
    kinds.required = True
    d = kinds.add_parser(
        'drag', help='rotor-drag coefficient c (paper Fig. 6)',
        description='Regress a_x/a_z and a_y/a_z (/uav/imu) on the body velocity from the '
                    'motion capture (/uav/mocap/pose: positions differentiated, rotated by its '
                    'attitude), in flight (-a_z > 4 m/s^2), on 0.1 s means: c [s/m] with its '
                    '95 %% confidence interval (Newey-West), R^2 and the residual. Fly in still '
                    'air, back and forth (vaa sim --scenario shuttle_x does). Without motion '
                    'capture, on a bag with /uav/gps/velocity (vaa import of a PX4 or ArduPilot '
                    'log): the estimator is replayed with GNSS aiding, its ground velocity and '
                    'attitude give the body velocity, and a constant wind is fitted with c; fly '
                    'legs in several headings.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    d.add_argument('bag', type=Path, metavar='BAG')
    d.add_argument('-o', '--output', type=Path, default=None,
                   help='write drag_coefficient and drag_coefficient_std to this YAML')
    d.set_defaults(func=run_drag)
    m = kinds.add_parser(
        'mag-current', help='magnetometer hard iron and motor-current coefficients',
        description='Fit m = R^T B + h + K i per axis (/uav/mag, /uav/esc, and the attitude '
                    'of /uav/mocap/pose when the vehicle turns): hard iron h [T] and the 3 x 4 '
                    'current coefficients K [T/A] with 95 %% intervals. A ground run with the '
                    'motors swept one at a time (vaa sim --scenario motor_test) gives K; a '
                    'flight with turns and tilts also gives h.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    m.add_argument('bag', type=Path, metavar='BAG')
    m.add_argument('-o', '--output', type=Path, default=None,
                   help='write mag_hard_iron and mag_current_coefficients to this YAML')
    m.set_defaults(func=run_mag)


def _error(kind: str, text: str) -> int:
    print(f'vaa calibrate {kind}: error: {" ".join(text.split())}', file=sys.stderr)
    return 1


def _write(kind: str, path: Path | None, text: str) -> int:
    if path is None:
        return 0
    try:
        path.write_text(text, encoding='utf-8')
    except OSError as exc:
        return _error(kind, f'cannot write {path}: {exc}')
    print(f'parameters: {path}')
    return 0


def run_drag(args: argparse.Namespace) -> int:
    """Execute ``vaa calibrate drag``."""
    from vaa_tools import calibrate

    try:
        fit = calibrate.calibrate_drag(args.bag)
    except (calibrate.CalibrationError, calibrate.EvaluationError) as exc:
        return _error('drag', str(exc))
    print(f'c = {fit.c:.5f} s/m, 95 % CI [{fit.ci95[0]:.5f}, {fit.ci95[1]:.5f}] '
          f'(std {fit.c_std:.5f}), R^2 {fit.r2:.3f}, residual RMS {fit.residual_rms:.4f}, '
          f'{fit.samples} samples of 0.1 s; intercepts {fit.intercept[0]:+.4f}, '
          f'{fit.intercept[1]:+.4f}')
    if fit.wind_ne is not None:
        print(f'velocity: GNSS (no motion capture), through the estimator; wind fitted with c: '
              f'{fit.wind_ne[0]:+.2f} m/s north, {fit.wind_ne[1]:+.2f} m/s east')
    return _write('drag', args.output, calibrate.drag_yaml(fit))


def run_mag(args: argparse.Namespace) -> int:
    """Execute ``vaa calibrate mag-current``."""
    from vaa_tools import calibrate

    try:
        fit = calibrate.calibrate_mag_current(args.bag)
    except (calibrate.CalibrationError, calibrate.EvaluationError) as exc:
        return _error('mag-current', str(exc))
    mode = 'flight (with the mocap attitude)' if fit.with_attitude else 'ground run'
    print(f'{mode}: {fit.samples} samples, residual RMS {fit.residual_rms * 1e6:.3f} uT')
    if fit.hard_iron_frd is not None and fit.hard_iron_ci95 is not None:
        print('hard iron [uT, FRD]: ' + ', '.join(
            f'{v * 1e6:+.3f} +- {h * 1e6:.3f}'
            for v, h in zip(fit.hard_iron_frd, fit.hard_iron_ci95, strict=True)))
    else:
        print('hard iron: not separable from the field without turning (offset '
              + ', '.join(f'{v * 1e6:+.2f}' for v in fit.offset_frd) + ' uT)')
    print('current coefficients [uT/A], rows x y z (FRD), columns motors 0-3, +- 95 %:')
    for axis, (row, ci) in enumerate(zip(fit.coefficients, fit.coefficients_ci95,
                                         strict=True)):
        print(f'  {"xyz"[axis]}: ' + '  '.join(f'{v * 1e6:+.4f} +- {h * 1e6:.4f}'
                                                for v, h in zip(row, ci, strict=True)))
    return _write('mag-current', args.output, calibrate.mag_yaml(fit))
