"""vaa calibrate: the drag coefficient (paper Fig. 6) and the magnetometer, from bags."""

import numpy as np
import pytest

from vaa_estimator.ros_replay import load_params
from vaa_sim import ros_batch, scenario
from vaa_sim.params import MagParams
from vaa_tools import calibrate, cli


@pytest.fixture(scope='module')
def shuttle(tmp_path_factory):
    bag = tmp_path_factory.mktemp('shuttle') / 'sx'
    ros_batch.run_batch(scenario.load('shuttle_x'), 60.0, 0, bag)
    return bag


@pytest.fixture(scope='module')
def motor_test(tmp_path_factory):
    bag = tmp_path_factory.mktemp('motors') / 'mt'
    ros_batch.run_batch(scenario.load('motor_test'), 45.0, 2, bag)
    return bag


def test_the_drag_fit_of_exact_readings_is_exact_with_a_zero_interval():
    v = np.column_stack([np.sin(np.linspace(0, 20, 500)), 0.3 * np.cos(np.linspace(0, 7, 500))])
    fit = calibrate.fit_drag(v, 0.07 * v + np.array([0.01, -0.02]), lags=10)
    assert fit.c == pytest.approx(0.07, abs=1e-12) and fit.c_std < 1e-12
    assert fit.intercept == pytest.approx((0.01, -0.02), abs=1e-12) and fit.r2 == 1.0


def test_the_drag_fit_of_noisy_readings_has_an_interval_that_holds_the_truth():
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(40):
        v = np.column_stack([0.3 * np.sign(np.sin(np.linspace(0, 30, 600))),
                             rng.normal(0, 0.02, 600)])
        noise = np.convolve(rng.normal(0, 0.002, 620), np.ones(5) / 5, 'same')[:600]
        fit = calibrate.fit_drag(v, 0.05 * v + noise[:, None], lags=50)
        hits += fit.ci95[0] <= 0.05 <= fit.ci95[1]
    assert hits >= 34                               # about 95 % of 40 (binomial: >= 34)


def test_the_drag_fit_in_wind_recovers_c_and_the_wind_from_legs_in_several_headings():
    t = np.linspace(0.0, 60.0, 600)
    yaw = 0.2 * t                                            # the heading turns 12 rad
    c, w = 0.04, np.array([2.0, -1.0])                       # [s/m], wind north, east [m/s]
    v = np.column_stack([1.5 * np.cos(0.5 * t), 1.0 * np.sin(0.3 * t)])     # ground, NE
    r_t = np.stack([np.column_stack([np.cos(yaw), np.sin(yaw)]),            # R^T rows x, y
                    np.column_stack([-np.sin(yaw), np.cos(yaw)])], axis=1)
    v_body = np.einsum('nij,nj->ni', r_t, v)
    ratio = c * np.einsum('nij,nj->ni', r_t, v - w) + np.array([0.01, -0.02])
    fit, wind = calibrate.fit_drag_in_wind(v_body, r_t, ratio, lags=10)
    assert fit.c == pytest.approx(c, abs=1e-10) and wind == pytest.approx(tuple(w), abs=1e-8)
    assert fit.intercept == pytest.approx((0.01, -0.02), abs=1e-10)


def test_vaa_calibrate_drag_on_the_shuttle_recovers_the_simulated_c(shuttle, tmp_path, capsys):
    out = tmp_path / 'drag.yaml'
    assert cli.main(['calibrate', 'drag', str(shuttle), '-o', str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith('c = ') and '95 % CI' in printed
    fit = calibrate.calibrate_drag(shuttle)
    assert fit.c == pytest.approx(0.05, rel=0.05)
    assert fit.ci95[0] <= 0.05 <= fit.ci95[1]
    params, _ = load_params(out)                    # the estimator loads what it wrote
    assert params.drag_coefficient == pytest.approx(fit.c, rel=1e-5)
    assert params.drag_coefficient_std == pytest.approx(fit.c_std, rel=1e-2)


def test_a_bag_that_never_flew_or_no_bag_is_a_one_line_error(motor_test, tmp_path, capsys):
    assert cli.main(['calibrate', 'drag', str(motor_test)]) == 1     # never flew
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'in flight' in err
    assert cli.main(['calibrate', 'drag', str(tmp_path / 'none')]) == 1
    assert capsys.readouterr().err.count('\n') == 1


def test_the_motor_sweep_recovers_the_current_coefficients(motor_test, tmp_path, capsys):
    out = tmp_path / 'mag.yaml'
    assert cli.main(['calibrate', 'mag-current', str(motor_test), '-o', str(out)]) == 0
    assert 'ground run' in capsys.readouterr().out
    fit = calibrate.calibrate_mag_current(motor_test)
    true = np.array(MagParams().current_coupling)
    assert not fit.with_attitude and fit.hard_iron_frd is None
    np.testing.assert_allclose(fit.coefficients, true, rtol=0.10)
    params, _ = load_params(out)
    np.testing.assert_allclose(np.reshape(params.mag_current_coefficients, (3, 4)),
                               fit.coefficients, rtol=1e-5)


def test_a_flight_with_turns_recovers_the_hard_iron_too():
    rng = np.random.default_rng(0)
    n = 4000
    field = np.array([22.6e-6, 5.0e-6, -52.6e-6])
    hard = np.array([2e-6, -1.5e-6, 3e-6])
    k_true = np.array(MagParams().current_coupling)
    ang = np.column_stack([0.3 * np.sin(np.linspace(0, 40, n)),
                           0.3 * np.cos(np.linspace(0, 31, n)), np.linspace(0, 6.0, n)])
    r = np.array([_rot(a) for a in ang])
    cur = 3.0 + rng.normal(0, 0.7, (n, 4))
    m = np.einsum('nji,j->ni', r, field) + hard + cur @ k_true.T + rng.normal(0, 0.2e-6, (n, 3))
    fit = calibrate.fit_mag(m, cur, r, lags=10)
    np.testing.assert_allclose(fit.hard_iron_frd, hard, atol=0.1e-6)
    np.testing.assert_allclose(fit.field_ned, field, atol=0.1e-6)
    np.testing.assert_allclose(fit.coefficients, k_true, atol=0.02e-6)
    assert np.all(np.abs(fit.coefficients - k_true) <= 3 * fit.coefficients_ci95)


def _rot(a):
    cx, sx, cy, sy, cz, sz = (np.cos(a[0]), np.sin(a[0]), np.cos(a[1]), np.sin(a[1]),
                              np.cos(a[2]), np.sin(a[2]))
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx
