"""Every arming rule and failsafe transition of the supervisor."""

import math

import pytest

from vaa_controller.flight_controller import MODE_POSITION, MODE_VELOCITY, YAW_ANGLE, Setpoint
from vaa_controller.supervisor import (
    ARM,
    DISARM,
    FAILSAFE_ESTIMATOR_INVALID,
    FAILSAFE_KILLED,
    FAILSAFE_NONE,
    FAILSAFE_SETPOINT_LOST,
    FAILSAFE_SETPOINT_TIMEOUT,
    KILL,
    MODE_AUTO_VELOCITY,
    MODE_HOLD,
    MODE_LAND,
    Supervisor,
)

HERE = (1.0, 2.0, -1.5)
VEL = Setpoint(MODE_VELOCITY, velocity=(0.5, 0.0, 0.0))


def armed_supervisor():
    s = Supervisor()
    assert s.command(0.0, ARM, estimator_ok=True, landed=True)
    return s


def test_arming_needs_a_healthy_estimator_and_a_low_throttle():
    s = Supervisor()
    assert not s.command(0.0, ARM, estimator_ok=False, landed=True)
    assert 'estimator' in s.message
    assert not s.command(0.0, ARM, estimator_ok=True, landed=True, throttle=0.0)
    assert s.command(0.0, ARM, estimator_ok=True, landed=True, throttle=-1.0) and s.armed


def test_arming_for_the_automatic_modes_needs_velocity_aiding_but_manual_sticks_do_not():
    s = Supervisor()
    assert not s.command(0.0, ARM, estimator_ok=True, landed=True, aided=False)
    assert 'velocity aiding' in s.message and not s.armed
    auto_rc = [0.0, 0.0, -1.0, 0.0, 1.0, 0.0]                # channel 5 high: automatic
    s.rc(0.0, auto_rc, True)
    assert not s.command(0.0, ARM, estimator_ok=True, landed=True,
                         throttle=s.rc_throttle(0.0), aided=False)
    manual_rc = [0.0, 0.0, -1.0, 0.0, -1.0, 0.0]             # channel 5 low: manual
    s.rc(0.1, manual_rc, True)
    assert s.command(0.1, ARM, estimator_ok=True, landed=True,
                     throttle=s.rc_throttle(0.1), aided=False) and s.armed


def test_disarm_is_refused_in_the_air_and_kill_always_stops_the_motors():
    s = armed_supervisor()
    assert not s.command(1.0, DISARM, True, landed=False) and s.armed
    assert s.command(1.0, KILL, True, landed=False) and not s.armed
    d = s.decide(1.0, True, False, HERE)
    assert not d.armed and d.failsafe == FAILSAFE_KILLED and d.setpoint is None
    assert s.command(2.0, ARM, True, landed=True) and s.decide(2.0, True, True, HERE).armed


def test_a_fresh_setpoint_is_flown():
    s = armed_supervisor()
    assert s.setpoint(1.0, VEL)
    d = s.decide(1.2, True, False, HERE)
    assert d.armed and d.mode == MODE_AUTO_VELOCITY and d.failsafe == FAILSAFE_NONE
    assert d.setpoint == VEL


def test_half_a_second_without_setpoints_holds_where_it_went_quiet_then_lands_after_5_s():
    s = armed_supervisor()
    s.setpoint(1.0, VEL)
    d = s.decide(1.6, True, False, HERE)
    assert d.mode == MODE_HOLD and d.failsafe == FAILSAFE_SETPOINT_TIMEOUT
    assert d.setpoint.mode == MODE_POSITION and d.setpoint.position == HERE
    d = s.decide(3.0, True, False, (9.0, 9.0, -1.0))        # the hold point does not move
    assert d.setpoint.position == HERE
    d = s.decide(6.1, True, False, HERE)
    assert d.mode == MODE_LAND and d.failsafe == FAILSAFE_SETPOINT_LOST
    assert d.setpoint.velocity[2] > 0.0                     # descending (NED down)


def test_an_invalid_estimator_lands_on_attitude_only():
    s = armed_supervisor()
    s.setpoint(1.0, VEL)
    d = s.decide(1.1, estimator_ok=False, landed=False, position_ned=HERE)
    assert d.mode == MODE_LAND and d.failsafe == FAILSAFE_ESTIMATOR_INVALID and d.attitude_only
    assert 'estimator' in s.message


def test_landing_disarms_after_the_touchdown_time():
    s = armed_supervisor()
    assert s.decide(10.0, True, False, HERE).mode == MODE_LAND    # no setpoint ever: lands
    assert s.decide(10.5, True, True, HERE).armed
    d = s.decide(11.6, True, True, HERE)
    assert not d.armed and not s.armed and 'disarmed' in s.message


@pytest.mark.parametrize('bad, reason', [
    (Setpoint(0), 'not set'),
    (Setpoint(7), 'unknown'),
    (Setpoint(MODE_VELOCITY, velocity=(math.nan, 0.0, 0.0)), 'velocity'),
    (Setpoint(MODE_POSITION, position=(0.0, math.inf, 0.0)), 'position'),
    (Setpoint(MODE_VELOCITY, yaw_mode=YAW_ANGLE, yaw=math.nan), 'yaw'),
])
def test_bad_setpoints_are_refused_counted_and_do_not_replace_the_last_good_one(bad, reason):
    s = armed_supervisor()
    s.setpoint(1.0, VEL)
    assert not s.setpoint(1.1, bad)
    assert reason in s.message and s.rejected_setpoints == 1
    assert s.decide(1.2, True, False, HERE).setpoint == VEL


def test_a_nan_in_a_field_the_mode_does_not_use_is_accepted():
    s = armed_supervisor()
    assert s.setpoint(1.0, Setpoint(MODE_VELOCITY, position=(math.nan, 0.0, 0.0)))


def test_a_recovered_estimator_only_lands_the_vehicle_until_it_is_disarmed():
    s = armed_supervisor()
    s.setpoint(1.0, VEL)
    assert s.decide(1.1, estimator_ok=False, landed=False, position_ned=HERE).attitude_only
    s.setpoint(1.2, VEL)
    d = s.decide(1.2, estimator_ok=True, landed=False, position_ned=HERE)
    assert d.mode == MODE_LAND and d.failsafe == FAILSAFE_ESTIMATOR_INVALID
    assert not d.attitude_only and d.setpoint.velocity[2] > 0.0
    assert s.command(5.0, DISARM, True, landed=True) and s.command(6.0, ARM, True, True)
    s.setpoint(6.0, VEL)
    assert s.decide(6.0, True, False, HERE).failsafe == FAILSAFE_NONE


def test_arming_before_any_setpoint_holds_on_the_spot_instead_of_declaring_them_lost():
    s = Supervisor()
    assert s.command(3.0, ARM, estimator_ok=True, landed=True)
    d = s.decide(3.01, True, True, HERE)
    assert d.mode == MODE_HOLD and d.setpoint.position == HERE
    assert s.decide(8.5, True, False, HERE).failsafe == FAILSAFE_SETPOINT_LOST
