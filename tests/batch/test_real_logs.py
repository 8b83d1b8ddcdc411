"""Real PX4 logs end to end: vaa import, vaa replay with GNSS aiding, vaa compare against EKF2.

The logs are the redistributable ones in data/flight_logs (README there): a PX4 v1.9
SITL position-mode flight (44 deg of tilt), a PX4 v1.15 SITL take-off and landing and
a real CubeOrange on the ground. The bounds are the issue's acceptance figures
(docs/REAL_FLIGHTS.md has the real outdoor flights, which cannot be kept here).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vaa_bag import BagWriter, iter_messages, read_metadata
from vaa_estimator.ros_replay import replay
from vaa_tools import cli, evaluate
from vaa_tools.compare_cmd import compare_bag

LOGS = Path(__file__).resolve().parents[2] / 'data' / 'flight_logs'


def _import(log: str, out: Path) -> Path:
    assert cli.main(['import', 'ulog', str(LOGS / log), '-o', str(out)]) == 0
    return out


@pytest.fixture(scope='module')
def position_flight(tmp_path_factory) -> Path:
    return _import('px4_sitl_v1.9_position.ulg', tmp_path_factory.mktemp('pos') / 'bag')


def _airborne(flight: dict, key: str) -> dict:
    row = next(r for r in flight['estimators'] if r['key'] == key)
    assert row['error'] is None, row['error']
    return row['scores']['airborne']


def test_on_a_px4_position_flight_ours_is_within_a_degree_of_ekf2_and_half_the_best_ahrs(
        position_flight):
    flight = compare_bag(position_flight, None, 10.0, None)
    assert not flight['reference_is_truth']
    ours = _airborne(flight, 'ours')
    best = min(_airborne(flight, r['key'])['tilt_rms_deg'] for r in flight['estimators']
               if r['key'] != 'ours')
    assert ours['samples'] > 300
    assert ours['tilt_rms_deg'] <= 1.0 and ours['tilt_rms_deg'] <= 0.5 * best
    assert ours['yaw_rms_deg'] <= 3.0
    assert ours['velocity_world_rms'] <= 0.3


def _nan_free(bag: Path) -> tuple[int, int]:
    est = evaluate.load_estimates(bag)
    values = np.concatenate([est.q_ned_frd.ravel(), est.velocity_world_ned.ravel()])
    return int(np.count_nonzero(~np.isfinite(values))), len(est.stamp_ns)


def test_a_real_ground_log_and_a_px4_v1_15_log_replay_without_nan(tmp_path):
    for log in ('px4_cubeorange_v1.11_ground.ulg', 'px4_sitl_v1.15_takeoff_land.ulg'):
        bag = _import(log, tmp_path / f'{log}.bag')
        result = replay(bag, tmp_path / f'{log}.est', {})
        assert result.aiding == 'gps' and result.initialized_at is not None
        bad, n = _nan_free(tmp_path / f'{log}.est')
        assert n > 1000 and bad == 0


def test_a_px4_v1_15_take_off_and_landing_is_within_half_a_degree_of_ekf2(tmp_path):
    bag = _import('px4_sitl_v1.15_takeoff_land.ulg', tmp_path / 'bag')
    ours = _airborne(compare_bag(bag, None, 0.0, None), 'ours')
    assert ours['tilt_rms_deg'] <= 0.5 and ours['yaw_rms_deg'] <= 3.0


def _without(bag: Path, out: Path, topic: str, start_s: float, end_s: float) -> Path:
    """A copy of ``bag`` with ``topic`` left out in [start, end) s after its first message."""
    meta = read_metadata(bag)
    types = {t['topic_metadata']['name']: t['topic_metadata']['type']
             for t in meta['topics_with_message_count']}
    t0 = None
    with BagWriter(out, custom_data=meta.get('custom_data')) as writer:
        for name, type_name in types.items():
            writer.add_topic(name, type_name)
        for name, _type, data, log_ns, _pub in iter_messages(bag):
            t0 = log_ns if t0 is None else t0
            if name == topic and start_s <= (log_ns - t0) * 1e-9 < end_s:
                continue
            writer.write(name, data, log_ns)
    return out


def test_a_gnss_outage_degrades_the_estimate_boundedly_and_aiding_resumes(position_flight,
                                                                         tmp_path):
    cut = _without(position_flight, tmp_path / 'cut', '/uav/gps/velocity', 30.0, 40.0)
    result = replay(cut, tmp_path / 'est', {})
    assert result.aiding == 'gps'
    flight_all = compare_bag(cut, None, 10.0, None)
    outage = compare_bag(cut, None, 30.0, 40.0)
    after = compare_bag(cut, None, 45.0, None)
    assert _airborne(outage, 'ours')['tilt_rms_deg'] < 3.0           # bounded without aid
    assert _airborne(after, 'ours')['velocity_world_rms'] < 0.3      # aided again
    assert math.isfinite(_airborne(flight_all, 'ours')['tilt_rms_deg'])
    state = list(iter_messages(tmp_path / 'est', topics=['/uav/estimator/state']))
    assert len(state) > 1000


def test_without_gnss_the_replay_is_attitude_only_and_says_so(position_flight, tmp_path):
    cut = _without(position_flight, tmp_path / 'nogps', '/uav/gps/velocity', 0.0, 1e9)
    result = replay(cut, tmp_path / 'est', {}, aiding='auto')
    assert result.aiding == 'none' and any('attitude' in n for n in result.notes)
    bad, n = _nan_free(tmp_path / 'est')
    assert bad == 0 and n > 1000


def test_a_truncated_real_ulog_imports_what_it_holds_or_says_why_in_one_line(tmp_path, capsys):
    raw = (LOGS / 'px4_sitl_v1.9_position.ulg').read_bytes()
    for size in (64, 4096, len(raw) // 2):
        (tmp_path / f'cut{size}.ulg').write_bytes(raw[:size])
        code = cli.main(['import', 'ulog', str(tmp_path / f'cut{size}.ulg'), '-o',
                         str(tmp_path / f'cut{size}')])
        err = capsys.readouterr().err
        if code == 0:
            assert (tmp_path / f'cut{size}' / 'metadata.yaml').exists()
        else:
            errors = [line for line in err.splitlines() if line.startswith('vaa import: error')]
            assert code == 1 and len(errors) == 1


def test_vaa_bench_logs_prints_a_row_per_log_and_how_many_meet_the_figures(capsys):
    assert cli.main(['bench', 'logs', str(LOGS)]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith('px4_')]
    assert len(rows) == 3
    assert any(r.startswith('px4_cubeorange') and 'not scored' in r for r in rows)  # ground
    scored = [r for r in rows if 'not scored' not in r]
    assert len(scored) == 2 and all('tilt' in r.lower() for r in scored)
    assert 'scored logs meet every figure' in out.splitlines()[-1]
