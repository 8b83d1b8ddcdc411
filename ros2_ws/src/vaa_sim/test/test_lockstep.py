"""The live simulator's control-period bookkeeping (vaa_sim.lockstep.ControlPeriods), no ROS."""

from __future__ import annotations

import math

import pytest

from vaa_sim.lockstep import (
    RATE_WINDOW,
    RECENT_WINDOW,
    STAMP_TOLERANCE_NS,
    ControlPeriods,
    percentile,
)

PERIOD = 0.005                      # [s] 200 Hz
PERIOD_NS = 5_000_000
T0_NS = 1_797_502_146_000_000_000   # a stamp at today's epoch


def stamp(k: int) -> int:
    return T0_NS + k * PERIOD_NS


def fly(periods: ControlPeriods, first: int, count: int, latency: float = 0.001,
        wall_per_period: float = PERIOD) -> None:
    """Samples first .. first+count-1, each answered ``latency`` s of wall time later."""
    for k in range(first, first + count):
        wall, sim_t = k * wall_per_period, k * PERIOD
        periods.published(stamp(k), wall, sim_t)
        periods.command(stamp(k), wall + latency, sim_t)


# -- percentile -------------------------------------------------------------------------

def test_percentile_interpolates_linearly_and_is_nan_without_values():
    assert math.isnan(percentile([], 50))
    assert percentile([3.0], 99) == 3.0
    assert percentile([4.0, 1.0, 3.0, 2.0], 50) == pytest.approx(2.5)
    assert percentile(range(101), 99) == pytest.approx(99.0)
    assert percentile([1.0, 2.0], 0) == 1.0 and percentile([1.0, 2.0], 100) == 2.0


def test_a_bad_timeout_or_disengage_count_is_refused():
    with pytest.raises(ValueError):
        ControlPeriods(True, timeout=0.0)
    with pytest.raises(ValueError):
        ControlPeriods(True, disengage_after=0)


# -- lockstep ---------------------------------------------------------------------------

def test_lockstep_is_not_engaged_before_the_first_command_and_engages_at_it():
    periods = ControlPeriods(lockstep=True)
    for k in range(10):                      # on the ground, nobody flying: free-running
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
        assert not periods.engaged
    assert periods.stats.missed == 0         # nothing is missed before anybody answers
    assert periods.command(stamp(9), 0.05, 0.045) is True
    assert periods.engaged
    assert periods.command(stamp(10), 0.055, 0.05) is False     # engaged already


def test_lockstep_disengages_after_n_timeouts_in_a_row_and_reengages_at_the_next_command():
    periods = ControlPeriods(lockstep=True, timeout=0.5, disengage_after=3)
    fly(periods, 0, 5)
    assert periods.engaged
    assert periods.timed_out(0.025) is False
    assert periods.timed_out(0.030) is False
    assert periods.engaged
    assert periods.timed_out(0.035) is True              # the third in a row
    assert not periods.engaged
    assert periods.timed_out(0.040) is False             # already disengaged: said once
    assert periods.stats.lockstep_timeouts == 4 and periods.stats.missed == 4
    assert periods.command(stamp(9), 3.0, 0.045) is True  # the controller is back
    assert periods.engaged


def test_a_command_between_timeouts_resets_the_count_in_a_row():
    periods = ControlPeriods(lockstep=True, disengage_after=3)
    fly(periods, 0, 2)
    periods.timed_out(0.01)
    periods.timed_out(0.015)
    periods.command(stamp(2), 1.0, 0.01)
    periods.timed_out(0.02)
    periods.timed_out(0.025)
    assert periods.engaged                               # 2 in a row, not 4
    assert periods.timed_out(0.03) is True


def test_a_command_stamped_within_a_tenth_of_a_millisecond_of_a_sample_answers_it():
    periods = ControlPeriods(lockstep=True)
    periods.published(stamp(0), 0.0, 0.0)
    assert not periods.answered(stamp(0))
    # the estimator passes the stamp through float seconds: a few hundred ns off
    periods.command(stamp(0) - 300, 0.002, 0.0)
    assert periods.answered(stamp(0))
    assert periods.stats.latencies == [pytest.approx(0.002)]
    periods.published(stamp(1), 0.005, PERIOD)
    periods.command(stamp(1) + STAMP_TOLERANCE_NS, 0.006, PERIOD)     # at the tolerance
    assert periods.answered(stamp(1))
    assert len(periods.stats.latencies) == 2


def test_a_command_stamped_further_off_than_the_tolerance_does_not_answer_the_sample():
    periods = ControlPeriods(lockstep=True)
    periods.published(stamp(0), 0.0, 0.0)
    periods.command(stamp(0) - STAMP_TOLERANCE_NS - 1, 0.002, 0.0)
    assert not periods.answered(stamp(0))
    assert periods.stats.latencies == []


def test_a_newer_command_answers_the_older_samples_too_but_gives_only_its_own_latency():
    periods = ControlPeriods(lockstep=True)
    for k in range(3):
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    periods.command(stamp(2), 0.011, 2 * PERIOD)
    assert all(periods.answered(stamp(k)) for k in range(3))
    assert periods.stats.latencies == [pytest.approx(0.001)]
    periods.command(stamp(0), 0.012, 2 * PERIOD)          # an old command arriving late
    assert periods.latest_command_ns == stamp(2)          # does not move the answer back


def test_latencies_and_gaps_are_measured_in_wall_time():
    periods = ControlPeriods(lockstep=True)
    fly(periods, 0, 100, latency=0.0015, wall_per_period=0.008)   # slower than real time
    assert len(periods.stats.latencies) == 100
    assert all(v == pytest.approx(0.0015) for v in periods.stats.latencies)
    assert len(periods.stats.gaps) == 99
    assert all(g == pytest.approx(0.008) for g in periods.stats.gaps)
    assert periods.stats.periods == 100 and periods.stats.missed == 0


# -- realtime ---------------------------------------------------------------------------

def test_realtime_counts_a_sample_without_a_command_before_the_next_sample_as_missed():
    periods = ControlPeriods(lockstep=False)
    fly(periods, 0, 3)
    assert periods.stats.missed == 0
    periods.published(stamp(3), 3 * PERIOD, 3 * PERIOD)      # no command for 3 ...
    periods.published(stamp(4), 4 * PERIOD, 4 * PERIOD)      # ... before 4: missed
    assert periods.stats.unanswered_at_end == 1               # until a command confirms it
    assert periods.recent_misses() == 1                       # the live view: at once
    periods.command(stamp(4), 4 * PERIOD + 0.001, 4 * PERIOD)
    assert (periods.stats.missed, periods.stats.unanswered_at_end) == (1, 0)
    periods.published(stamp(5), 5 * PERIOD, 5 * PERIOD)
    assert periods.stats.missed == 1                          # 3 is not counted twice
    assert not periods.engaged                                # realtime never engages


def test_realtime_still_measures_the_latency_of_a_late_command():
    periods = ControlPeriods(lockstep=False)
    fly(periods, 0, 2)
    periods.published(stamp(2), 0.010, 0.010)
    periods.published(stamp(3), 0.015, 0.015)                 # 2 judged missed
    periods.command(stamp(2), 0.017, 0.015)                   # its command, 7 ms late
    assert periods.stats.missed == 1
    assert periods.stats.latencies[-1] == pytest.approx(0.007)
    periods.published(stamp(4), 0.020, 0.020)                 # 3 had no command either
    assert (periods.stats.missed, periods.stats.unanswered_at_end) == (1, 1)
    periods.command(stamp(4), 0.021, 0.020)
    assert (periods.stats.missed, periods.stats.unanswered_at_end) == (2, 0)


def test_realtime_counts_no_miss_before_the_first_command():
    periods = ControlPeriods(lockstep=False)
    for k in range(100):
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    assert periods.stats.missed == 0 and periods.stats.periods == 100


def test_realtime_samples_after_the_last_command_are_unanswered_not_missed():
    periods = ControlPeriods(lockstep=False)
    fly(periods, 0, 10)
    for k in range(10, 210):                                  # 1 s without a command
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    # the stack stopped before the simulator (the end of every flight): not a miss
    assert (periods.stats.missed, periods.stats.unanswered_at_end) == (0, 199)


def test_realtime_misses_are_confirmed_once_each_when_commands_come_again():
    periods = ControlPeriods(lockstep=False)
    fly(periods, 0, 10)
    for k in range(10, 210):                                  # 1 s without a command
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    fly(periods, 210, 5)                                      # the controller is back
    assert (periods.stats.missed, periods.stats.unanswered_at_end) == (200, 0)


# -- speed and health -------------------------------------------------------------------

def test_the_real_time_factor_is_simulated_over_wall_time_in_the_recent_window():
    periods = ControlPeriods(lockstep=True)
    assert math.isnan(periods.real_time_factor())             # too early
    periods.published(stamp(0), 0.0, 0.0)
    assert math.isnan(periods.real_time_factor())
    fly(periods, 1, 999, wall_per_period=PERIOD)              # 5 s at real time ...
    assert periods.real_time_factor() == pytest.approx(1.0)
    for k in range(1000, 1800):                               # ... then 4 s at x0.5
        wall = 999 * PERIOD + (k - 999) * 2 * PERIOD
        periods.published(stamp(k), wall, k * PERIOD)
        periods.command(stamp(k), wall + 0.001, k * PERIOD)
    assert periods.real_time_factor() == pytest.approx(0.5, rel=0.01)   # only the last 2 s


def test_the_real_time_factor_window_spans_about_rate_window_seconds_of_wall_time():
    periods = ControlPeriods(lockstep=True)
    fly(periods, 0, 2000)
    (w0, _), (w1, _) = periods._speed[0], periods._speed[-1]
    assert RATE_WINDOW <= w1 - w0 < RATE_WINDOW + 2 * PERIOD


def test_recent_latency_keeps_the_last_rate_window_seconds_of_wall_time():
    periods = ControlPeriods(lockstep=True)
    fly(periods, 0, 1000, latency=0.003)          # 5 s
    recent = periods.recent_latency()
    assert 0.9 * RATE_WINDOW / PERIOD <= len(recent) <= RATE_WINDOW / PERIOD + 1
    assert all(v == pytest.approx(0.003) for v in recent)


def test_at_speed_needs_two_seconds_of_commands_without_a_miss():
    periods = ControlPeriods(lockstep=True)
    for k in range(400):                                      # 2 s on the ground
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    assert not periods.at_speed(400 * PERIOD)                 # no command yet
    fly(periods, 400, 399)                                    # just under 2 s of commands
    assert not periods.at_speed(798 * PERIOD)
    fly(periods, 799, 2)
    assert periods.at_speed(800 * PERIOD)
    assert RECENT_WINDOW == 2.0


def test_a_miss_takes_at_speed_away_for_two_seconds_of_simulated_time():
    periods = ControlPeriods(lockstep=True)
    fly(periods, 0, 600)
    assert periods.at_speed(599 * PERIOD)
    periods.timed_out(600 * PERIOD)
    assert periods.recent_misses() == 1
    assert not periods.at_speed(600 * PERIOD)
    fly(periods, 600, 400)                                    # 2 s later, still inside
    assert not periods.at_speed(999 * PERIOD)
    fly(periods, 1000, 2)
    assert periods.recent_misses() == 0
    assert periods.at_speed(1001 * PERIOD)


def test_free_running_is_at_speed_with_one_late_period_in_a_hundred_not_more():
    periods = ControlPeriods(lockstep=False)
    fly(periods, 0, 600)
    assert periods.at_speed(599 * PERIOD)
    for k in range(600, 1000):                 # 2 s, every 100th sample unanswered
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
        if k % 100:
            periods.command(stamp(k), k * PERIOD + 0.001, k * PERIOD)
    assert 3 <= periods.recent_misses() <= 4
    assert periods.at_speed(999 * PERIOD)
    for k in range(1000, 1010):                # ten late in a row: more than 1 %
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    assert not periods.at_speed(1009 * PERIOD)


def test_a_disengaged_lockstep_is_not_at_speed():
    periods = ControlPeriods(lockstep=True, disengage_after=1)
    fly(periods, 0, 600)
    periods.timed_out(3.0)
    assert not periods.engaged
    for k in range(601, 1200):                                # runs free, no command
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    assert periods.recent_misses() == 0
    assert not periods.at_speed(1200 * PERIOD)


def test_the_pending_samples_are_bounded():
    periods = ControlPeriods(lockstep=False)
    periods.command(stamp(0), 0.0, 0.0)
    for k in range(1, 10_000):
        periods.published(stamp(k), k * PERIOD, k * PERIOD)
    assert len(periods._pending) <= 64 and len(periods._judged) <= 64
    assert periods.stats.unanswered_at_end == 9_998
