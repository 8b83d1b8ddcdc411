"""vaa report writes one self-contained page that headless Chromium renders with every image."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from browser import check_report

REPO = Path(__file__).resolve().parents[1]


def vaa(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'vaa_tools.cli', *args], capture_output=True,
                          text=True, timeout=300, check=False)


@pytest.fixture(scope='module')
def sim_flight(tmp_path_factory) -> Path:
    """`vaa sim --scenario figure8 --stack paper` for 25 s."""
    bag = tmp_path_factory.mktemp('report') / 'f8'
    result = vaa('sim', '--scenario', 'figure8', '--stack', 'paper', '--duration', '25',
                 '-o', str(bag))
    assert result.returncode == 0, result.stderr
    return bag


def test_the_report_of_a_simulated_flight_loads_every_figure_without_network(sim_flight,
                                                                           tmp_path):
    out = tmp_path / 'rep'
    result = vaa('report', str(sim_flight), '-o', str(out))
    assert result.returncode == 0, result.stderr
    page = out / 'index.html'
    text = page.read_text(encoding='utf-8')
    seen = check_report(page, 'report_sim_figure8')
    assert seen['requests'] == []
    assert len(seen['images']) == 10                     # every vaa plot figure
    assert all(complete and width > 0 for complete, width, _ in seen['images'])
    assert [alt.split(':')[0] for *_, alt in seen['images']][:4] == [
        'Fig. 6', 'Fig. 7', 'Fig. 8', 'Fig. 9']
    assert seen['headings'][:2] == ['States flown',
                                    'Estimate against truth (vaa evaluate, after 10 s)']
    assert 'figure8' in text and 'tilt rms deg' in text and '/uav/estimator/state' in text
    assert f'vaa report {sim_flight} -o {out}' in text      # the command line that made it


def test_the_report_of_a_bag_with_only_the_imu_says_what_it_could_not_draw(sim_flight,
                                                                          tmp_path):
    from vaa_bag import BagWriter, iter_messages

    imu_only = tmp_path / 'imu_only'
    with BagWriter(imu_only) as bag:
        bag.add_topic('/uav/imu', 'sensor_msgs/msg/Imu')
        for m in iter_messages(sim_flight, topics=['/uav/imu']):
            bag.write('/uav/imu', m.data, m.log_time_ns)
    result = vaa('report', str(imu_only), '-o', str(tmp_path / 'rep'))
    assert result.returncode == 0, result.stderr
    assert 'fig7_attitude skipped: no /uav/estimator/state' in result.stdout
    seen = check_report(tmp_path / 'rep' / 'index.html', 'report_imu_only')
    assert len(seen['images']) == 1 and seen['images'][0][0] and seen['images'][0][1] > 0
    assert 'Not drawn: fig6_drag' in (tmp_path / 'rep' / 'index.html').read_text()


def test_vaa_report_of_a_missing_bag_is_one_line_and_exit_1(tmp_path):
    result = vaa('report', str(tmp_path / 'nothing'), '-o', str(tmp_path / 'rep'))
    assert result.returncode == 1
    assert result.stderr.strip().startswith('vaa report: error:')
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / 'rep').exists()
