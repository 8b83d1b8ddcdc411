"""The controller node's loop rules, without ROS: freshness, steps, bridging, touchdown."""

import math

import pytest

from vaa_common import codes
from vaa_controller.control_loop import (
    BRIDGE_GAP,
    MOTORS_OFF,
    ControlLoop,
    EstimatorSample,
    estimate_dt,
    estimate_usable,
    imu_dt,
    quaternion_tilt,
)
from vaa_controller.params import ControllerParams

OK, DEGRADED = codes.EstimatorState.STATUS_OK, codes.EstimatorState.STATUS_DEGRADED
LEVEL = (1.0, 0.0, 0.0, 0.0)
ZERO = (0.0, 0.0, 0.0)
DT = 0.005


def sample(t, status=OK, initialized=True, velocity=ZERO):
    """A level, still estimate stamped ``t`` [s]."""
    return EstimatorSample(int(round(t * 1e9)), t, status, initialized, LEVEL, velocity,
                           (0.0, 0.0, -1.0), ZERO, ZERO, ZERO, ZERO, 0)


def still_imu(loop, t):
    """One IMU sample of a level vehicle at rest (FRD specific force: -g on z)."""
    return loop.on_imu(int(round(t * 1e9)), t, ZERO, (0.0, 0.0, -9.81), t)


def test_the_imu_step_is_zero_at_first_and_clamped_to_0_05_s():
    assert imu_dt(None, 3.0) == 0.0
    assert imu_dt(1.0, 1.005) == pytest.approx(0.005)
    assert imu_dt(1.0, 0.9) == 0.0 and imu_dt(1.0, 2.0) == 0.05


def test_the_control_step_starts_at_5_ms_and_stays_between_0_1_ms_and_50_ms():
    assert estimate_dt(None, 3.0) == 0.005
    assert estimate_dt(1.0, 1.0) == 1e-4 and estimate_dt(1.0, 1.5) == 0.05
    assert estimate_dt(1.0, 1.01) == pytest.approx(0.01)


def test_only_initialised_ok_or_degraded_estimates_are_usable():
    for status in (0, 1, 4):
        assert not estimate_usable(sample(1.0, status), 0.0, 0.0, 0.5)
    assert estimate_usable(sample(1.0, OK), 0.0, 0.0, 0.5)
    assert estimate_usable(sample(1.0, DEGRADED), 0.0, 0.0, 0.5)
    assert not estimate_usable(sample(1.0, initialized=False), 0.0, 0.0, 0.5)
    assert not estimate_usable(None, 0.0, 0.0, 0.5)


def test_an_estimate_goes_stale_by_its_arrival_age_or_by_the_imu_running_ahead_of_it():
    s = sample(1.0)
    assert estimate_usable(s, 0.5, None, 0.5)            # no IMU yet: arrival age only
    assert not estimate_usable(s, 0.51, 0.0, 0.5)
    assert not estimate_usable(s, 0.0, 0.51, 0.5)        # a late, queued estimate


def test_tilt_of_a_quaternion_is_the_angle_from_level():
    half = math.radians(30.0) / 2
    assert quaternion_tilt(LEVEL) == 0.0
    assert quaternion_tilt((math.cos(half), math.sin(half), 0.0, 0.0)) == pytest.approx(
        math.radians(30.0))


def test_disarmed_each_estimate_sends_motors_off_and_repeated_ones_are_ignored():
    loop = ControlLoop(ControllerParams())
    command = loop.on_estimate(sample(1.0), 1.0)
    assert command.motor_thrust_n == MOTORS_OFF and not command.armed
    assert command.stamp_ns == 1_000_000_000
    assert loop.on_estimate(sample(1.0), 1.0) is None
    assert loop.on_estimate(sample(0.99), 1.0) is None
    assert loop.landed()


def test_an_unusable_estimate_leaves_the_step_to_the_imu_path():
    loop = ControlLoop(ControllerParams())
    assert loop.on_estimate(sample(1.0, status=4), 1.0) is None
    command = still_imu(loop, 1.005)
    assert command is not None and command.motor_thrust_n == MOTORS_OFF


def flying_loop():
    """An armed loop that has run one full control step at t = 1 s."""
    loop = ControlLoop(ControllerParams())
    loop.on_estimate(sample(1.0 - DT), 1.0 - DT)
    assert loop.on_command(1.0 - DT, codes.VehicleCommand.ARM), loop.supervisor.message
    command = loop.on_estimate(sample(1.0), 1.0)
    assert command.armed and command.control is not None
    return loop


def test_armed_the_estimate_step_flies_and_imu_samples_inside_the_bridge_gap_send_nothing():
    loop = flying_loop()
    assert still_imu(loop, 1.0 + BRIDGE_GAP - 0.001) is None
    assert not loop.landed()        # hover thrust: not on the ground


def test_after_the_bridge_gap_without_an_estimate_the_imu_holds_the_last_attitude():
    loop = flying_loop()
    for k in range(1, 4):                                 # up to 15 ms: within the gap
        assert still_imu(loop, 1.0 + k * DT) is None
    bridged = still_imu(loop, 1.0 + BRIDGE_GAP + DT)
    assert bridged is not None and bridged.armed and bridged.control is None
    assert sum(bridged.motor_thrust_n) == pytest.approx(loop.hover_thrust_n, rel=0.2)


def test_a_stale_estimate_switches_to_the_attitude_only_landing_and_says_so_once():
    loop = flying_loop()
    t = 1.0
    while t < 1.0 + loop.estimator_timeout + 0.05:
        t += DT
        command = still_imu(loop, t)
    assert command.armed and loop.status().mode == codes.ControllerStatus.MODE_LAND
    warnings = [text for warning, text in loop.notices if warning]
    assert len(warnings) == 1 and warnings[0].startswith('estimate unusable: ')


def test_arming_resets_the_last_step_so_the_status_shows_no_flight_yet():
    loop = ControlLoop(ControllerParams())
    loop.on_estimate(sample(1.0), 1.0)
    assert loop.on_command(1.0, codes.VehicleCommand.ARM)
    report = loop.status()
    assert report.armed and report.landed and report.last_control is None
    assert report.tilt_rad == 0.0
