"""vaa sim --set: scenario values overridden from the command line, bad ones refused."""

from vaa_tools import cli
from vaa_tools.evaluate import read_messages


def test_a_set_value_reaches_the_simulated_vehicle(tmp_path):
    bag = tmp_path / 'heavy'
    assert cli.main(['sim', '--scenario', 'foreign_hover', '--duration', '1', '-o', str(bag),
                     '--set', 'sim.vehicle.mass=1.95', '--set', 'sim.wind.mean_ned=[0, 0, 0]',
                     '--set', 'sim.wind.gust_std=[0, 0, 0]']) == 0
    truth = read_messages(bag, '/sim/truth')
    # an airborne start, trimmed: the thrust carries the new mass in calm air
    assert abs(truth[0][1].thrust - 1.95 * 9.80665) < 0.05


def test_a_bad_set_is_one_line_and_exit_1(tmp_path, capsys):
    for item in ('sim.vehicle.masss=1', 'nokey', 'sim.vehicle.mass=[1, 2'):
        assert cli.main(['sim', '--scenario', 'hover', '-o', str(tmp_path / 'x'),
                         '--set', item]) == 1
        err = capsys.readouterr().err
        assert err.startswith('vaa sim: error:') and err.count('\n') == 1
