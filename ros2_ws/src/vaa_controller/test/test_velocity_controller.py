"""The velocity controller: equilibrium, signs, Lyapunov decrease, anti-windup, limits."""

import math

import numpy as np
import pytest

from vaa_common.rotations import rotation_matrix as rotation
from vaa_controller.mixer import SATURATION_THRUST, SATURATION_TILT
from vaa_controller.velocity_controller import (
    GRAVITY,
    VelocityController,
    VelocityControlParams,
)

LEVEL = (1.0, 0.0, 0.0, 0.0)
ZERO = (0.0, 0.0, 0.0)


def test_hovering_at_the_desired_velocity_asks_for_weight_and_level_attitude():
    ctl = VelocityController()
    cmd = ctl.update(0.005, LEVEL, ZERO, ZERO, ZERO, ZERO, ZERO, 0.3)
    assert cmd.thrust == pytest.approx(1.5 * GRAVITY)
    np.testing.assert_allclose(cmd.gamma_ned, (0.0, 0.0, 1.0), atol=1e-12)
    assert cmd.q_d[0] >= 0.0
    assert math.atan2(2 * cmd.q_d[0] * cmd.q_d[3], 1 - 2 * cmd.q_d[3] ** 2) == pytest.approx(0.3)


def test_too_fast_forward_pitches_the_nose_up_to_brake():
    cmd = VelocityController().update(0.005, LEVEL, ZERO, (1.0, 0.0, 0.0), ZERO, ZERO, ZERO, 0.0)
    thrust_force_ned = -cmd.thrust * cmd.gamma_ned          # rotor force along -gamma
    assert thrust_force_ned[0] < 0.0                         # pushes backwards
    assert rotation(cmd.q_d)[2, 0] < 0.0                     # body x has -z (up) in NED: nose up


def test_climbing_too_slowly_asks_for_more_thrust():
    cmd = VelocityController().update(0.005, LEVEL, ZERO, (0.0, 0.0, 0.5), ZERO, ZERO, ZERO,
                                      0.0)                    # sinking at 0.5 m/s (NED +z)
    assert cmd.thrust > 1.5 * GRAVITY


def simulate(params, mass_true, seconds=6.0, v0=(1.0, -0.5, 0.3), dt=0.005):
    """Point mass with perfect attitude tracking; returns L along the trajectory."""
    ctl = VelocityController(params)
    v = np.array(v0)
    lyap = []
    for _ in range(int(seconds / dt)):
        cmd = ctl.update(dt, LEVEL, ZERO, v, v, ZERO, ZERO, 0.0)
        accel = GRAVITY * np.array([0, 0, 1.0]) - (cmd.thrust / mass_true) * (
            cmd.gamma_ned + params.drag_coefficient * np.array([v[0], v[1], 0.0]))
        v = v + dt * accel
        lyap.append(0.5 * float(v @ v))
    return np.array(lyap), ctl


def test_the_lyapunov_function_decreases_along_simulated_error_trajectories():
    lyap, _ = simulate(VelocityControlParams(ki=(0.0, 0.0, 0.0)), mass_true=1.5)
    assert np.all(np.diff(lyap) <= 1e-12)
    assert lyap[-1] < 1e-4 * lyap[0]


def test_the_integrator_removes_a_20_percent_mass_error():
    lyap, ctl = simulate(VelocityControlParams(), mass_true=1.8, seconds=20.0)
    assert math.sqrt(2 * lyap[-1]) < 0.05                  # steady-state |~V| < 5 cm/s
    assert ctl.delta_hat[2] > 1.0                          # it learned the missing lift


def test_the_integrator_stays_bounded_under_a_long_saturation():
    params = VelocityControlParams()
    ctl = VelocityController(params)
    for _ in range(20000):                                 # 100 s of an unreachable command
        cmd = ctl.update(0.005, LEVEL, ZERO, ZERO, ZERO, (30.0, 0.0, 0.0), ZERO, 0.0)
    assert np.all(np.abs(cmd.delta_hat) <= params.delta_max + 1e-12)
    assert cmd.saturation & SATURATION_TILT
    tilt = math.degrees(math.acos(cmd.gamma_ned[2]))
    assert tilt == pytest.approx(math.degrees(params.tilt_max), abs=1e-6)


def test_thrust_is_clamped_to_its_limits():
    cmd = VelocityController().update(0.005, LEVEL, ZERO, (0.0, 0.0, 20.0), ZERO, ZERO, ZERO,
                                      0.0)
    assert cmd.thrust == pytest.approx(41.0) and cmd.saturation & SATURATION_THRUST


def test_non_positive_gains_are_refused():
    with pytest.raises(ValueError):
        VelocityControlParams(kp=(0.0, 1.0, 1.0))
