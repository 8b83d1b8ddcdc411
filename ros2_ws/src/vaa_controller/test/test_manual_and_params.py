"""Manual flight from RC sticks, its supervisor rules, integrator resets and the parameters."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vaa_common.rotations import rotation_matrix as rotation
from vaa_controller.flight_controller import MODE_VELOCITY, FlightController, Setpoint
from vaa_controller.manual import (
    ManualCommand,
    ManualParams,
    command_from_sticks,
    quaternion_from_euler,
)
from vaa_controller.params import RANGES, ControllerParams, config_yaml
from vaa_controller.supervisor import (
    ARM,
    FAILSAFE_NONE,
    FAILSAFE_RC_LOST,
    MODE_AUTO_VELOCITY,
    MODE_LAND,
    MODE_MANUAL,
    MODE_MANUAL_VELOCITY,
    Supervisor,
)

HERE = (0.0, 0.0, -1.0)
LEVEL = (1.0, 0.0, 0.0, 0.0)
AUTO = [0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0]


def sticks(roll=0.0, pitch=0.0, throttle=0.0, yaw=0.0, manual=True, velocity=False):
    return [roll, pitch, throttle, yaw, -1.0 if manual else 1.0, 1.0 if velocity else -1.0,
            0.0, 0.0]


def test_full_right_roll_and_forward_pitch_tilt_right_and_nose_down():
    cmd = command_from_sticks(sticks(roll=1.0, pitch=1.0), ManualParams())
    assert not cmd.velocity_sticks
    assert cmd.roll == pytest.approx(math.radians(30.0))
    assert cmd.pitch == pytest.approx(-math.radians(30.0))      # FRD: nose down is negative


def test_mid_throttle_is_hover_thrust_and_idle_is_zero():
    p = ManualParams()
    assert command_from_sticks(sticks(throttle=0.0), p).thrust == pytest.approx(p.thrust_full / 2)
    assert command_from_sticks(sticks(throttle=-1.0), p).thrust == 0.0
    assert p.thrust_full / 2 == pytest.approx(1.5 * 9.80665, rel=0.01)


def test_velocity_sticks_map_pitch_to_forward_and_roll_to_right_in_the_heading_frame():
    cmd = command_from_sticks(sticks(roll=0.5, pitch=1.0, velocity=True), ManualParams())
    assert cmd.velocity_sticks
    assert cmd.velocity_c[0] == pytest.approx(2.0)
    assert 0.0 < cmd.velocity_c[1] < 1.0


def test_the_centre_deadband_reads_as_zero():
    cmd = command_from_sticks(sticks(roll=0.04, pitch=-0.04, yaw=0.03), ManualParams())
    assert cmd.roll == 0.0 and cmd.pitch == 0.0 and cmd.yaw_rate == 0.0


def test_euler_quaternion_has_the_zyx_meaning_and_a_non_negative_scalar():
    q = quaternion_from_euler(0.0, 0.0, math.radians(90.0))
    np.testing.assert_allclose(rotation(q) @ (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), atol=1e-12)
    q = quaternion_from_euler(math.radians(20.0), 0.0, 0.0)
    assert rotation(q)[2, 1] == pytest.approx(math.sin(math.radians(20.0)))  # right wing down
    assert quaternion_from_euler(0.0, 0.0, math.radians(350.0))[0] >= 0.0


def test_manual_attitude_sticks_command_the_stick_thrust_and_attitude():
    fc = FlightController()
    cmd = ManualCommand(False, roll=math.radians(10.0), thrust=15.0)
    out = fc.update_manual(0.005, cmd, LEVEL, (0, 0, 0), (0, 0, 0), (0, 0, 0))
    assert out.thrust == 15.0
    assert rotation(out.q_d)[2, 1] == pytest.approx(math.sin(math.radians(10.0)))
    assert sum(out.motor_thrust) == pytest.approx(15.0)


def test_velocity_sticks_tilt_towards_the_commanded_heading_frame_velocity():
    fc = FlightController()
    yaw90 = quaternion_from_euler(0.0, 0.0, math.radians(90.0))   # facing east
    cmd = ManualCommand(True, velocity_c=(1.0, 0.0), thrust=14.7)
    for _ in range(100):
        out = fc.update_manual(0.005, cmd, yaw90, (0, 0, 0), (0, 0, 0), (0, 0, 0))
    assert out.v_d_ned[1] > 0.5 and abs(out.v_d_ned[0]) < 1e-9  # forward = east
    # thrust leans east: the desired body z axis gets a negative east component
    assert (rotation(out.q_d) @ (0.0, 0.0, 1.0))[1] < 0.0
    assert out.thrust == 14.7


def armed(t=0.0):
    s = Supervisor()
    s.rc(t, AUTO, True)
    assert s.command(t, ARM, True, True, s.rc_throttle(t))
    return s


def test_channel_5_low_selects_manual_and_channel_6_the_stick_mode():
    s = armed()
    s.rc(0.1, sticks(manual=True), True)
    assert s.decide(0.1, True, False, HERE).mode == MODE_MANUAL
    s.rc(0.2, sticks(manual=True, velocity=True), True)
    d = s.decide(0.2, True, False, HERE)
    assert d.mode == MODE_MANUAL_VELOCITY and d.manual.velocity_sticks and d.motors_on


def test_channel_5_high_flies_the_setpoints():
    s = armed()
    s.setpoint(0.1, Setpoint(MODE_VELOCITY))
    s.rc(0.1, sticks(manual=False), True)
    d = s.decide(0.1, True, False, HERE)
    assert d.mode == MODE_AUTO_VELOCITY and d.manual is None


def test_rc_lost_in_manual_lands_and_says_so():
    s = armed()
    s.rc(0.1, sticks(manual=True), True)
    assert s.decide(0.1, True, False, HERE).failsafe == FAILSAFE_NONE
    s.rc(0.2, sticks(manual=True), False)                  # receiver reports loss
    d = s.decide(0.7, True, False, HERE)
    assert d.mode == MODE_LAND and d.failsafe == FAILSAFE_RC_LOST and d.setpoint.velocity[2] > 0
    assert 'RC lost' in s.message


def test_a_broken_rc_sample_is_ignored_not_flown():
    s = armed()
    s.rc(0.1, sticks(manual=True), True)
    s.rc(0.15, [math.nan] * 8, True)
    assert s.decide(0.2, True, False, HERE).manual.thrust == pytest.approx(
        ManualParams().thrust_full / 2)


def test_arming_in_manual_needs_the_throttle_low():
    s = Supervisor()
    s.rc(0.0, sticks(manual=True, throttle=0.0), True)
    assert not s.command(0.0, ARM, True, True, s.rc_throttle(0.0))
    s.rc(0.1, sticks(manual=True, throttle=-1.0), True)
    assert s.command(0.1, ARM, True, True, s.rc_throttle(0.1))


def test_integrators_reset_when_the_loops_change_but_not_between_automatic_modes():
    s = armed()
    s.setpoint(0.0, Setpoint(MODE_VELOCITY))
    assert s.decide(0.0, True, False, HERE).reset_integrators        # first flying step
    assert not s.decide(0.01, True, False, HERE).reset_integrators
    assert not s.decide(0.7, True, False, HERE).reset_integrators    # auto -> hold
    s.rc(0.8, sticks(manual=True), True)
    assert s.decide(0.8, True, False, HERE).reset_integrators        # auto -> manual
    s.rc(0.9, sticks(manual=True, velocity=True), True)
    assert s.decide(0.9, True, False, HERE).reset_integrators        # manual -> velocity sticks


def test_an_estimator_reset_resets_the_integrators():
    s = armed()
    s.setpoint(0.0, Setpoint(MODE_VELOCITY))
    s.estimator(True, 0)
    s.decide(0.0, True, False, HERE)
    s.estimator(True, 0)
    assert not s.decide(0.01, True, False, HERE).reset_integrators
    s.estimator(True, 1)                                            # aiding lost and regained
    assert s.decide(0.02, True, False, HERE).reset_integrators


def test_each_bad_setpoint_component_is_named_and_counted():
    s = armed()
    bad = Setpoint(MODE_VELOCITY, velocity=(math.nan, 50.0, 0.0))
    assert not s.setpoint(0.0, bad)
    assert 'velocity.x is not finite' in s.message and 'velocity.y = 50' in s.message
    assert s.rejected_setpoints == 2


def test_an_unknown_frame_is_refused():
    s = armed()
    assert not s.setpoint(0.0, Setpoint(MODE_VELOCITY, frame=5))
    assert 'frame 5' in s.message


def test_the_config_file_lists_every_parameter_with_its_default():
    config = Path(__file__).resolve().parents[1] / 'config' / 'mc_att_vel_controller.yaml'
    assert config.read_text(encoding='utf-8') == config_yaml()


def test_every_numeric_parameter_has_a_range_and_the_defaults_build():
    names = {f.name for f in dataclasses.fields(ControllerParams)}
    assert names - set(RANGES) == {'velocity_law'}
    flight, supervisor, timeout = ControllerParams().build()
    assert flight.velocity.kp == (4.0, 4.0, 5.0) and supervisor.hold_timeout == 0.5
    assert timeout == 0.5


@pytest.mark.parametrize('change, word', [
    ({'mass': -1.0}, 'mass'), ({'tilt_max_deg': 90.0}, 'tilt_max_deg'),
    ({'velocity_law': 'lqr'}, 'velocity_law'), ({'k_delta': math.nan}, 'k_delta'),
])
def test_out_of_range_parameters_are_errors_naming_the_parameter(change, word):
    with pytest.raises(ValueError, match=word):
        dataclasses.replace(ControllerParams(), **change).build()


def test_hold_timeout_beyond_the_land_timeout_is_refused():
    with pytest.raises(ValueError, match='supervisor'):
        ControllerParams(setpoint_hold_timeout=6.0, setpoint_land_timeout=5.0).build()
