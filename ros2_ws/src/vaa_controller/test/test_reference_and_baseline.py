"""The velocity reference model and the PID baseline velocity loop."""

import math

import numpy as np
import pytest

from vaa_controller.flight_controller import (
    MODE_POSITION,
    MODE_VELOCITY,
    FlightController,
    FlightControlParams,
    Setpoint,
)
from vaa_controller.pid_velocity_controller import PidVelocityController, PidVelocityParams
from vaa_controller.reference_model import VelocityReference
from vaa_controller.velocity_controller import GRAVITY

LEVEL = (1.0, 0.0, 0.0, 0.0)


def test_reference_reaches_90_percent_of_a_step_after_about_3_9_over_wn_seconds():
    ref = VelocityReference(5.0)
    ref.reset((0.0, 0.0, 0.0))
    t, dt = 0.0, 0.005
    while ref.v[0] < 0.9:
        ref.update(dt, (1.0, 0.0, 0.0))
        t += dt
    assert t == pytest.approx(3.89 / 5.0, abs=0.01)


def test_reference_never_overshoots_and_its_acceleration_is_its_derivative():
    ref = VelocityReference(5.0)
    ref.reset((0.0, 0.0, 0.0))
    v_prev, a_prev, dt, peak = 0.0, 0.0, 0.001, 0.0
    for _ in range(3000):
        v, a = ref.update(dt, (1.0, 0.0, 0.0))
        assert v[0] <= 1.0 + 1e-12
        assert (v[0] - v_prev) / dt == pytest.approx(0.5 * (a[0] + a_prev), abs=1e-3)
        v_prev, a_prev, peak = v[0], a[0], max(peak, a[0])
    assert peak == pytest.approx(5.0 / math.e, rel=0.01)


def test_reference_result_does_not_depend_on_the_step_size():
    coarse, fine = VelocityReference(4.0), VelocityReference(4.0)
    coarse.reset((0.2, 0.0, 0.0), (1.0, 0.0, 0.0))
    fine.reset((0.2, 0.0, 0.0), (1.0, 0.0, 0.0))
    coarse.update(0.1, (1.0, -1.0, 0.5))
    for _ in range(100):
        fine.update(0.001, (1.0, -1.0, 0.5))
    np.testing.assert_allclose(coarse.v, fine.v, atol=1e-12)
    np.testing.assert_allclose(coarse.a, fine.a, atol=1e-12)


def test_reference_rejects_a_non_positive_frequency():
    with pytest.raises(ValueError, match='natural_frequency'):
        VelocityReference(0.0)


def test_a_velocity_step_starts_the_reference_from_the_current_velocity_without_a_jump():
    fc = FlightController()
    sp = Setpoint(mode=MODE_VELOCITY, velocity=(1.0, 0.0, 0.0))
    out = fc.update(0.005, sp, LEVEL, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                    (0.0, 0.0, -1.0))
    assert 0.0 < out.v_d_ned[0] < 0.01          # shaped, not the 1 m/s step


def test_position_setpoints_bypass_the_reference_model():
    fc = FlightController()
    sp = Setpoint(mode=MODE_POSITION, position=(1.0, 0.0, -1.0))
    out = fc.update(0.005, sp, LEVEL, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                    (0.0, 0.0, -1.0))
    assert out.v_d_ned[0] == pytest.approx(fc.p.kp_position[0] * 1.0)


def test_unknown_velocity_law_is_refused():
    with pytest.raises(ValueError, match='velocity_law'):
        FlightControlParams(velocity_law='lqr')


def test_pid_baseline_hovers_with_the_believed_weight_and_no_tilt_at_zero_error():
    pid = PidVelocityController(PidVelocityParams(mass=1.5))
    cmd = pid.update(0.005, LEVEL, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), 0.0)
    assert cmd.thrust == pytest.approx(1.5 * GRAVITY)
    np.testing.assert_allclose(cmd.gamma_ned, (0.0, 0.0, 1.0), atol=1e-12)


def test_pid_baseline_tilts_towards_a_desired_velocity_north():
    pid = PidVelocityController()
    cmd = pid.update(0.005, LEVEL, (0, 0, 0), (0, 0, 0), (0, 0, 0), (1.0, 0, 0), (0, 0, 0), 0.0)
    # to accelerate north the thrust (along -z body) must lean north: gamma_x < 0
    assert cmd.gamma_ned[0] < 0.0
    assert cmd.error_frd[0] == pytest.approx(-1.0)


def test_pid_baseline_integrator_stays_bounded_under_a_long_tilt_saturation():
    pid = PidVelocityController()
    for _ in range(20000):                                   # 100 s asking for 10 m/s
        cmd = pid.update(0.005, LEVEL, (0, 0, 0), (0, 0, 0), (0, 0, 0), (10.0, 0, 0),
                         (0, 0, 0), 0.0)
    assert cmd.saturation != 0
    # tracking anti-windup: the integrator settles where the limited acceleration is
    assert abs(pid.integral[0]) < GRAVITY * math.tan(pid.p.tilt_max)
