"""vaa calibrate drag without motion capture: GNSS velocity through the estimator, wind fitted."""

from __future__ import annotations

import pytest

from vaa_bag import BagWriter, iter_messages, read_metadata
from vaa_sim import ros_batch, scenario
from vaa_tools import calibrate, cli


@pytest.fixture(scope='module')
def outdoor_flight(tmp_path_factory):
    """The light foreign vehicle (c = 0.1 s/m, drag proportional to thrust here) flying an
    aggressive figure-eight in a 3 m/s gusty wind, with a 5 Hz GNSS receiver."""
    bag = tmp_path_factory.mktemp('gnss_drag') / 'fag'
    case = scenario.load('foreign_aggressive', {'sim.mocap.gps_enabled': True,
                                                'sim.mocap.gps_rate': 5.0,
                                                'sim.vehicle.drag_model': 'thrust'})
    ros_batch.run_batch(case, 40.0, 3, bag)
    return bag


def test_the_gnss_drag_fit_holds_the_simulated_c_in_a_gusty_wind(outdoor_flight):
    fit, _wind = calibrate.calibrate_drag_gnss(outdoor_flight)
    assert fit.ci95[0] - 0.01 <= 0.1 <= fit.ci95[1] + 0.01      # within 10 % of its interval
    assert abs(fit.c - 0.1) < 0.01


def _without_mocap(bag, out):
    """A copy of ``bag`` without its motion-capture topics (an outdoor flight's bag)."""
    meta = read_metadata(bag)
    topics = [t['topic_metadata'] for t in meta['topics_with_message_count']]
    keep = {t['name']: t['type'] for t in topics if 'mocap' not in t['name']}
    with BagWriter(out) as writer:
        for name, type_name in keep.items():
            writer.add_topic(name, type_name)
        for name, _type, data, log_ns, _pub in iter_messages(bag, topics=list(keep)):
            writer.write(name, data, log_ns)
    return out


def test_vaa_calibrate_drag_without_mocap_says_it_used_gnss_and_the_wind(outdoor_flight,
                                                                         tmp_path, capsys):
    bag = _without_mocap(outdoor_flight, tmp_path / 'no_mocap')
    out = tmp_path / 'drag.yaml'
    assert cli.main(['calibrate', 'drag', str(bag), '-o', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'GNSS' in printed and 'wind fitted' in printed
    assert 'drag_coefficient' in out.read_text()
