"""The live sim node's rules without ROS: commands, motors, pacing, decimation, reports."""

from __future__ import annotations

import math

from vaa_sim import scenario as scenarios
from vaa_sim.live import LiveSim, report_lines


def make_live(lockstep: bool = True, rtf: float = 1.0) -> LiveSim:
    return LiveSim(scenarios.load('hover'), 0, real_time_factor=rtf, actuator_timeout=0.5,
                   lockstep=lockstep, lockstep_timeout=0.5, clock_rate=50.0, wall=0.0)


def test_a_command_with_nan_thrust_is_refused_and_a_good_one_engages_lockstep():
    live = make_live()
    assert live.command((math.nan, 1.0, 1.0, 1.0), True, 0, 0.0) is None
    assert not live.periods.engaged
    assert live.command((1.0, 1.0, 1.0, 1.0), True, 0, 0.0) is True
    assert live.command((1.0, 1.0, 1.0, 1.0), True, 0, 0.0) is False   # engaged already


def test_the_motors_stop_when_the_command_is_older_than_the_actuator_timeout():
    live = make_live(lockstep=False)
    live.command((2.0, 2.0, 2.0, 2.0), True, 0, 0.0)
    live.step()
    assert live.sim.truth().armed
    while live.sim.t < 0.6:
        live.step()
    assert not live.sim.truth().armed


def test_ahead_of_the_wall_clock_the_physics_sleeps_at_most_two_ms():
    live = make_live(lockstep=False)
    live.start(0, 0.0)
    live.step()                                          # sim time 1 ms, wall still 0
    pause = live.pace(0.0)
    assert 0.0 < pause <= 0.002
    assert live.pace(1.0) == 0.0                         # far behind: step now


def test_free_running_far_behind_slips_once_and_says_so_once():
    live = make_live(lockstep=False)
    live.start(0, 0.0)
    assert live.pace(10.0) == 0.0 and live.slipped_first
    live.slipped_first = False
    assert live.pace(20.0) == 0.0 and not live.slipped_first
    assert live.pace(20.0) == 0.0                        # pacing restarted from here


def test_clock_and_low_rate_truth_are_decimated_from_the_imu_rate():
    live = make_live()
    assert (live.clock_every, live.low_rate_every) == (4, 10)     # 200 Hz IMU, 50 Hz, 20 Hz
    due = []
    for _ in range(20):
        due.append((live.clock_due(), live.low_rate_due()))
        live.period_done()
    assert sum(c for c, _ in due) == 5 and sum(low for _, low in due) == 2


def test_a_status_is_due_every_half_second_of_simulated_time():
    live = make_live(lockstep=False)
    count = 0
    while live.sim.t < 1.2:
        live.step()
        count += live.status_due()
    assert count == 3                                    # at 0, 0.5 and 1.0 s


def test_the_stamp_is_the_epoch_plus_the_simulation_time_in_ns():
    live = make_live()
    live.start(1_000_000_000_000, 0.0)
    for _ in range(5):
        live.step()
    assert live.stamp_ns() == 1_000_000_000_000 + round(live.sim.t * 1e9)
    assert live.epoch == 1_000_000_000_000 * 1e-9           # [s], the float stamps use


def test_a_lockstep_wait_ends_with_the_command_and_three_timeouts_disengage():
    live = make_live()
    live.command((1.0,) * 4, True, 0, 0.0)
    assert not live.answered(10_000_000)
    assert live.command((1.0,) * 4, True, 10_000_000, 0.1) is False
    assert live.answered(10_000_000)
    assert [live.timed_out() for _ in range(3)] == [False, False, True]
    assert live.answered(20_000_000)                     # lockstep left: no more waiting


def test_the_status_and_the_summary_report_a_quiet_flight_as_safe():
    live = make_live()
    live.start(0, 0.0)
    for _ in range(10):
        out = live.step()
        if out.truth is not None:
            live.truth(out.truth)
    status = live.status()
    assert status.lockstep and not status.unsafe and status.message == ''
    assert math.isnan(status.latency_max)
    summary = live.summary(2.0)
    assert summary['mode'] == 'lockstep' and summary['wall_time'] == 2.0
    assert not summary['unsafe']
    timing, verdict = report_lines(summary)
    assert timing.startswith('sim: lockstep: 0.0 s simulated in 2.0 s')
    assert verdict.startswith('sim: referee: ')
