"""The vehicle's physics gets signs, frames and conservation laws right."""

import math

import numpy as np
import pytest

from vaa_sim.params import GRAVITY, VehicleParams
from vaa_sim.quadrotor import CRASH_SPEED, Quadrotor
from vaa_sim.rotation import rotation_matrix

P = VehicleParams()
HOVER_EACH = P.mass * GRAVITY / 4
CALM = [0.0, 0.0, 0.0]


def airborne(**kw) -> Quadrotor:
    return Quadrotor(P, position_ned=(0.0, 0.0, -100.0), **kw)


def run(q: Quadrotor, seconds: float, cmd, armed=True, wind=CALM, dt=0.001):
    for _ in range(int(round(seconds / dt))):
        q.step(dt, cmd, armed, wind)


def test_free_fall_accelerates_at_g_and_the_accelerometer_reads_zero():
    q = airborne()
    run(q, 1.0, [0.0] * 4, armed=False)
    s = q.snapshot()
    assert s.velocity_ned[2] == pytest.approx(GRAVITY * 1.0, rel=1e-3)
    np.testing.assert_allclose(s.specific_force_frd, 0.0, atol=1e-9)


def test_hover_thrust_equals_weight_and_holds_altitude():
    q = airborne()
    q.thrust = [HOVER_EACH] * 4           # motors already spun up
    run(q, 2.0, [HOVER_EACH] * 4)
    s = q.snapshot()
    assert q.collective_thrust == pytest.approx(P.mass * GRAVITY, rel=1e-9)
    np.testing.assert_allclose(s.velocity_ned, 0.0, atol=1e-9)
    np.testing.assert_allclose(s.specific_force_frd, [0.0, 0.0, -GRAVITY], atol=1e-9)


def test_constant_wind_on_a_level_vehicle_gives_the_rotor_drag_force_of_eq_4():
    q = airborne()
    q.thrust = [HOVER_EACH] * 4
    wind = [3.0, 0.0, 0.0]                # 3 m/s from the south, blowing north
    q.step(0.001, [HOVER_EACH] * 4, True, wind)
    s = q.snapshot()
    v_air = s.velocity_air_frd
    np.testing.assert_allclose(v_air, [-3.0, 0.0, 0.0], atol=1e-6)
    a_z = s.specific_force_frd[2]
    # eq. 4: a_x = c a_z V_x; the drag pushes the vehicle downwind (north).
    assert s.specific_force_frd[0] == pytest.approx(P.drag_coefficient * a_z * v_air[0], rel=1e-6)
    assert s.acceleration_ned[0] == pytest.approx(GRAVITY * P.drag_coefficient * 3.0, rel=1e-3)


def test_more_thrust_on_the_counter_clockwise_rotors_yaws_clockwise_seen_from_above():
    q = airborne()
    cmd = [HOVER_EACH * 1.1, HOVER_EACH * 1.1, HOVER_EACH * 0.9, HOVER_EACH * 0.9]
    run(q, 0.2, cmd)
    assert q.w[2] > 0.05                  # +z FRD = clockwise seen from above
    assert abs(q.w[0]) < 1e-6 and abs(q.w[1]) < 1e-6


def test_more_thrust_on_the_right_rolls_left_and_more_in_front_pitches_up():
    right = airborne()
    run(right, 0.1, [HOVER_EACH * 1.1, HOVER_EACH * 0.9, HOVER_EACH * 0.9, HOVER_EACH * 1.1])
    assert right.w[0] < -0.05             # roll rate negative: right side rises
    front = airborne()
    run(front, 0.1, [HOVER_EACH * 1.1, HOVER_EACH * 0.9, HOVER_EACH * 1.1, HOVER_EACH * 0.9])
    assert front.w[1] > 0.05              # pitch rate positive: nose up


def test_torque_free_rotation_conserves_energy_and_world_angular_momentum():
    q = Quadrotor(P, position_ned=(0.0, 0.0, -1000.0))   # 10 s of free fall stays airborne
    q.w = [2.0, -1.0, 0.5]
    j = np.array(P.inertia)

    def energy_and_momentum():
        w = np.array(q.w)
        return 0.5 * w @ (j * w), rotation_matrix(np.array(q.q)) @ (j * w)

    e0, l0 = energy_and_momentum()
    run(q, 10.0, [0.0] * 4, armed=False)
    e1, l1 = energy_and_momentum()
    assert abs(e1 - e0) / e0 < 1e-6
    assert np.linalg.norm(l1 - l0) / np.linalg.norm(l0) < 1e-6
    assert np.linalg.norm(q.q) == pytest.approx(1.0, abs=1e-12)


def test_a_landed_disarmed_vehicle_does_not_move_and_reads_minus_g_on_z():
    q = Quadrotor(P, yaw=0.7)
    run(q, 2.0, [5.0] * 4, armed=False)
    s = q.snapshot()
    assert s.landed
    np.testing.assert_allclose(s.position_ned, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.specific_force_frd, [0.0, 0.0, -GRAVITY])


def test_thrust_below_weight_does_not_lift_off_and_above_weight_does():
    q = Quadrotor(P)
    run(q, 1.0, [HOVER_EACH * 0.95] * 4)
    assert q.landed and q.p[2] == 0.0
    run(q, 1.0, [HOVER_EACH * 1.3] * 4)
    assert not q.landed and q.p[2] < -0.05


def test_the_vehicle_cannot_fall_through_the_ground_and_a_hard_touchdown_is_a_crash():
    q = Quadrotor(P, position_ned=(0.0, 0.0, -2.0))
    run(q, 2.0, [0.0] * 4, armed=False)
    assert q.landed and q.p[2] == 0.0 and q.v == [0.0, 0.0, 0.0]
    assert q.crashed                      # 2 m free fall: 6.3 m/s > CRASH_SPEED
    assert math.sqrt(2 * GRAVITY * 2.0) > CRASH_SPEED


def test_motor_lag_reaches_63_percent_of_a_step_after_one_time_constant():
    q = airborne()
    run(q, P.motor_time_constant, [8.0] * 4)
    assert q.thrust[0] == pytest.approx(8.0 * (1 - math.exp(-1)), rel=1e-3)


def test_motor_commands_saturate_at_the_thrust_limits():
    q = airborne()
    run(q, 1.0, [100.0, -5.0, 100.0, -5.0])
    assert q.thrust[0] == pytest.approx(P.max_thrust, rel=1e-6)
    assert q.thrust[1] == pytest.approx(P.min_thrust, abs=1e-9)


def test_invalid_vehicle_parameters_are_refused():
    from vaa_sim.params import ParameterError
    with pytest.raises(ParameterError, match='cannot lift'):
        Quadrotor(VehicleParams(max_thrust=1.0))


def test_a_weak_motor_fault_reduces_that_motor_thrust_only_inside_its_window():
    from vaa_sim.faults import Fault, FaultSchedule
    from vaa_sim.params import SimParams
    from vaa_sim.simulation import Simulation
    sim = Simulation(SimParams(initial_position_ned=(0.0, 0.0, -50.0)), np.random.default_rng(0),
                     FaultSchedule([Fault('weak_motor', 0.5, 1.0, motor=2, efficiency=0.5)]))
    for _ in range(400):
        sim.step([HOVER_EACH] * 4, True)
    assert sim.vehicle.thrust[2] == pytest.approx(HOVER_EACH, rel=1e-3)
    for _ in range(400):                  # t = 0.4 .. 0.8 s, the fault starts at 0.5 s
        sim.step([HOVER_EACH] * 4, True)
    assert sim.vehicle.thrust[2] == pytest.approx(0.5 * HOVER_EACH, rel=0.01)
    assert sim.vehicle.thrust[1] == pytest.approx(HOVER_EACH, rel=1e-3)


def test_trim_puts_an_airborne_vehicle_in_steady_flight_in_the_wind():
    q = Quadrotor(P, position_ned=(0.0, 0.0, -2.0), velocity_ned=(1.0, -0.5, 0.0))
    wind = [3.0, 1.0, 0.0]
    q.trim(wind)
    r = rotation_matrix(np.array(q.q))
    np.testing.assert_allclose(r @ np.array(q.f) + [0.0, 0.0, GRAVITY], 0.0, atol=1e-9)
    assert len(set(q.thrust)) == 1                      # equal thrusts: no torque
    tilt = math.degrees(math.acos(r[2, 2]))
    # drag balance: tan(tilt) = c |V_air,xy| (body frame) for the thrust drag model
    assert math.tan(math.radians(tilt)) == pytest.approx(
        P.drag_coefficient * math.hypot(q.v_air[0], q.v_air[1]), rel=1e-9)
    assert math.hypot(q.v_air[0], q.v_air[1]) == pytest.approx(2.5, rel=0.01)   # about |v - W|
    before = list(q.v)
    run(q, 0.5, list(q.thrust), wind=wind)
    np.testing.assert_allclose(q.v, before, atol=1e-6)  # it stays in steady flight
    assert not q.landed


def test_trim_leaves_a_landed_vehicle_alone():
    q = Quadrotor(P)
    q.trim([5.0, 0.0, 0.0])
    assert q.landed and q.thrust == [0.0] * 4 and q.q == [1.0, 0.0, 0.0, 0.0]


def test_rotor_speed_drag_equals_thrust_drag_at_hover_and_grows_as_sqrt_thrust():
    import dataclasses
    rs = dataclasses.replace(P, drag_model='rotor_speed').validate()
    a, b = Quadrotor(P, (0.0, 0.0, -5.0)), Quadrotor(rs, (0.0, 0.0, -5.0))
    for k in (1.0, 1.44):
        th = [k * HOVER_EACH] * 4
        fa, fb = a._body_force(th, 2.0, 0.0, 0.0), b._body_force(th, 2.0, 0.0, 0.0)
        assert fb[2] == fa[2]                              # same thrust
        assert fb[0] == pytest.approx(fa[0] / math.sqrt(k), rel=1e-12)   # sqrt(T) vs T
    with pytest.raises(ValueError, match='drag_model'):
        dataclasses.replace(P, drag_model='quadratic').validate()
