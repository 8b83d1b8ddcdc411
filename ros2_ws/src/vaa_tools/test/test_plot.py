"""vaa plot draws the paper's figures from a bag, with labels, legends and the bag's data."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use('Agg')

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import transforms3d.euler as te  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

from vaa_bag import BagWriter, iter_messages  # noqa: E402
from vaa_tools import cli, plot  # noqa: E402
from vaa_tools.calibrate import calibrate_drag  # noqa: E402
from vaa_tools.evaluate import quat_to_euler_zyx  # noqa: E402


@pytest.fixture(scope='module')
def flight_bag(tmp_path_factory) -> Path:
    """20 s of the figure-eight flown by the estimator and controller cores (vaa sim --stack
    paper): takeoff, waypoints, figure8 in the FSM states."""
    from vaa_sim import ros_batch, scenario
    from vaa_sim.paper_stack import EstimatorControllerStack

    out = tmp_path_factory.mktemp('plot') / 'f8'
    ros_batch.run_batch(scenario.load('figure8'), 20.0, 3, out,
                        flight_stack=EstimatorControllerStack())
    return out


@pytest.fixture(scope='module')
def drawn(flight_bag):
    flight = plot.load_flight(flight_bag)
    figures, skipped = plot.draw_all(flight)
    return flight, figures, skipped


def decoded(bag: Path, topic: str) -> list:
    """Messages of one topic decoded by mcap_ros2 (not rosbags, which vaa plot uses)."""
    out = []
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, msg in reader.iter_decoded_messages(topics=[topic]):
            out.append(msg)
    return out


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_every_figure_is_drawn_from_a_paper_stack_bag(drawn):
    _, figures, skipped = drawn
    assert skipped == {}
    assert set(figures) == {spec.name for spec in plot.FIGURES}


def test_every_panel_has_axis_labels_a_legend_and_the_fsm_bands(drawn):
    _, figures, _ = drawn
    for name, fig in figures.items():
        for ax in fig.axes:
            if not ax.lines and not ax.collections:
                continue
            assert ax.get_ylabel(), f'{name}: a panel without a y label'
            if ax.get_legend() is not None:
                assert all(t.get_text() for t in ax.get_legend().get_texts()), name
        time_axes = [ax for ax in fig.axes if ax.get_xlabel().startswith('time [s]')]
        assert time_axes, f'{name}: no time axis'
        states = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
        assert {'FSM: takeoff', 'FSM: figure8'} <= set(states), f'{name}: {states}'
        assert fig._suptitle is not None and fig._suptitle.get_text()


def legend_of(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def line(ax, label: str):
    return next(ln for ln in ax.lines if ln.get_label() == label)


def test_the_attitude_figure_plots_the_bags_estimate_as_euler_angles(drawn, flight_bag):
    flight, figures, _ = drawn
    msgs = decoded(flight_bag, '/uav/estimator/state')
    t = np.array([stamp_s(m) for m in msgs]) - flight.t0
    # transforms3d: quat2euler(w, x, y, z, 'rzyx') = (yaw, pitch, roll)
    euler = np.degrees([te.quat2euler((m.attitude.w, m.attitude.x, m.attitude.y,
                                       m.attitude.z), 'rzyx') for m in msgs])
    roll_ax, pitch_ax, yaw_ax = figures['fig7_attitude'].axes[:3]
    assert legend_of(roll_ax) == ['roll estimate', 'roll mocap', 'roll truth']
    for ax, k, name in ((roll_ax, 2, 'roll'), (pitch_ax, 1, 'pitch'), (yaw_ax, 0, 'yaw')):
        est = line(ax, f'{name} estimate')
        np.testing.assert_allclose(est.get_xdata(), t, atol=1e-6)
        np.testing.assert_allclose(est.get_ydata(), euler[:, k], atol=1e-6)
        assert ax.get_ylabel() == f'{name} [deg]'


def test_the_velocity_figure_plots_the_40_hz_mocap_velocity_of_the_bag(drawn, flight_bag):
    flight, figures, _ = drawn
    msgs = [m for m in decoded(flight_bag, '/uav/velocity/measured') if m.world_valid]
    t = np.array([stamp_s(m) for m in msgs]) - flight.t0
    axes = figures['fig8_velocity'].axes
    for ax, axis in zip(axes[:3], 'xyz', strict=True):
        label = {'x': 'v_N', 'y': 'v_E', 'z': 'v_D'}[axis]
        mocap = line(ax, f'{label} mocap (40 Hz)')
        np.testing.assert_allclose(mocap.get_xdata(), t, atol=1e-6)
        np.testing.assert_allclose(mocap.get_ydata(),
                                   [getattr(m.velocity_world, axis) for m in msgs])
        assert 35.0 < len(t) / 20.0 < 41.0                # about 40 Hz over 20 s
    assert 'RMS' in figures['fig8_velocity']._suptitle.get_text()


def test_the_drag_figure_draws_the_calibration_fit(drawn, flight_bag):
    _, figures, _ = drawn
    fit = calibrate_drag(flight_bag)
    ax = figures['fig6_drag'].axes[0]
    fitted = line(ax, f'c = {fit.c:.5f} s/m')
    x, y = fitted.get_xdata(), fitted.get_ydata()
    assert (y[-1] - y[0]) / (x[-1] - x[0]) == pytest.approx(fit.c, rel=1e-9)
    assert ax.get_xlabel() == 'mocap body velocity V_x [m/s]'
    assert ax.get_ylabel() == 'a_x / a_z [-]'


def test_the_tracking_figure_recovers_the_desired_velocity_from_the_status(drawn, flight_bag):
    flight, _, _ = drawn
    t_d, v_d = plot.desired_velocity_ned(flight)
    # during the figure-eight the controller's V_d follows the setpoint's feed-forward closely
    setpoints = decoded(flight_bag, '/uav/setpoint')
    t_sp = np.array([stamp_s(m) for m in setpoints]) - flight.t0
    v_sp = np.array([(m.velocity.x, m.velocity.y) for m in setpoints])
    late = t_d > 12.0
    ref = np.column_stack([np.interp(t_d[late], t_sp, v_sp[:, k]) for k in range(2)])
    assert np.sqrt(np.mean((v_d[late, :2] - ref) ** 2)) < 0.15


def test_a_bag_with_only_the_imu_plots_it_and_names_what_is_missing(tmp_path, flight_bag,
                                                                   capsys):
    imu_only = tmp_path / 'imu_only'
    with BagWriter(imu_only) as bag:
        bag.add_topic('/uav/imu', 'sensor_msgs/msg/Imu')
        for m in iter_messages(flight_bag, topics=['/uav/imu']):
            bag.write('/uav/imu', m.data, m.log_time_ns)
    out = tmp_path / 'plots'
    assert cli.main(['plot', str(imu_only), '-o', str(out)]) == 0
    printed = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ['imu.png']
    assert 'fig7_attitude skipped: no /uav/estimator/state' in printed
    assert 'fig6_drag skipped: no /uav/mocap/pose' in printed
    assert 'saturation skipped: no /uav/control/status' in printed
    assert (out / 'imu.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_vaa_plot_refuses_a_missing_bag_and_an_unknown_figure_in_one_line(tmp_path, flight_bag,
                                                                         capsys):
    assert cli.main(['plot', str(tmp_path / 'nothing')]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith('vaa plot: error:') and 'no metadata.yaml' in err and '\n' not in err
    assert cli.main(['plot', str(flight_bag), '--only', 'fig7_attitude,fig99']) == 2
    assert 'unknown figure fig99' in capsys.readouterr().err


def test_euler_angles_agree_with_transforms3d():
    rng = np.random.default_rng(4)
    for _ in range(50):
        yaw, pitch, roll = rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5), \
            rng.uniform(-math.pi, math.pi)
        q = te.euler2quat(yaw, pitch, roll, 'rzyx')
        np.testing.assert_allclose(quat_to_euler_zyx(np.array(q)), (yaw, pitch, roll),
                                   atol=1e-9)
