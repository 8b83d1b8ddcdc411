"""The figures of ``vaa bench controller`` on synthetic traces with known answers."""

import math

import numpy as np
import pytest

from vaa_tools.controller_bench import Trace, position_rms, step_figures, yaw_error_deg


def _trace(t, v_x, yaw=None, pos_err=0.0):
    n = t.size
    vel = np.zeros((n, 3))
    vel[:, 0] = v_x
    pos = np.zeros((n, 3))
    pos[:, 0] = pos_err
    return Trace(t, pos, vel, np.zeros(n) if yaw is None else yaw, np.zeros((n, 3)),
                 np.zeros((n, 3)))


def test_first_order_step_settles_after_2_3_time_constants_without_overshoot():
    t = np.arange(0.0, 3.0, 0.005)
    tau = 0.4
    fig = step_figures(_trace(t, 1.0 - np.exp(-t / tau)), 0.0, 3.0, 0, 0.0, 1.0)
    assert fig.settling_time == pytest.approx(tau * math.log(10.0), abs=0.006)
    assert fig.overshoot == 0.0
    assert fig.steady_state_error == pytest.approx(0.0, abs=0.002)   # e^-6.9 left


def test_overshoot_is_measured_past_the_new_setpoint_for_a_downward_step():
    t = np.arange(0.0, 3.0, 0.005)
    v = np.where(t < 1.0, 1.0 - 1.3 * t, -0.3 + 0.3 * np.minimum(t - 1.0, 1.0))
    fig = step_figures(_trace(t, v), 0.0, 3.0, 0, 1.0, 0.0)
    assert fig.overshoot == pytest.approx(30.0, abs=0.5)


def test_a_response_that_ends_outside_the_band_never_settles():
    t = np.arange(0.0, 3.0, 0.005)
    fig = step_figures(_trace(t, 0.8 * np.ones_like(t)), 0.0, 3.0, 0, 0.0, 1.0)
    assert fig.settling_time == math.inf
    assert fig.steady_state_error == pytest.approx(0.2)


def test_yaw_error_wraps_around_and_position_rms_is_the_3d_norm():
    t = np.arange(0.0, 5.0, 0.005)
    yaw = np.full_like(t, math.radians(-179.0))
    tr = _trace(t, np.zeros_like(t), yaw=yaw, pos_err=0.1)
    assert yaw_error_deg(tr, 1.0, math.radians(179.0)) == pytest.approx(2.0)
    assert position_rms(tr, 0.0, 5.0) == pytest.approx(0.1)
