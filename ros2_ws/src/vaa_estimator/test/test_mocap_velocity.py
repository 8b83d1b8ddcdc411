"""The mocap velocity core: differencing, low-pass, noise, outlier and timing rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vaa_estimator.mocap_velocity import (
    MocapVelocity,
    MocapVelocityError,
    MocapVelocityParams,
    SampleStatus,
    plausible_velocity,
)

Q_LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
DT = 1.0 / 40.0


def make(**kwargs) -> MocapVelocity:
    return MocapVelocity(MocapVelocityParams(**kwargs))


def feed(mv: MocapVelocity, times, positions):
    return [mv.update(t, p, Q_LEVEL) for t, p in zip(times, positions, strict=True)]


def jittered_stamps(n: int, rng: np.random.Generator, jitter: float = 0.004) -> np.ndarray:
    return 10.0 + np.arange(n) * DT + rng.uniform(-jitter, jitter, n)


# ---- differencing and the low-pass --------------------------------------------------------

def test_a_constant_velocity_track_at_40_hz_with_jittered_stamps_gives_that_velocity():
    rng = np.random.default_rng(1)
    t = jittered_stamps(200, rng)
    v_true = np.array([1.2, -0.7, 0.3])
    outs = feed(make(position_noise_std=0.0), t, [np.array([5.0, 2.0, -1.0]) + v_true * ti
                                                  for ti in t])
    assert outs[0].status is SampleStatus.START and not outs[0].valid
    settled = np.array([o.velocity_ned for o in outs[20:]])
    assert all(o.valid for o in outs[1:])
    assert np.max(np.abs(settled - v_true)) < 1e-3
    # The nominal period would be wrong by far more than that with 4 ms of jitter.
    nominal = np.diff([v_true[0] * ti for ti in t]) / DT
    assert np.max(np.abs(nominal - v_true[0])) > 0.1


def test_the_low_pass_step_response_is_v1_plus_v0_minus_v1_times_beta_to_the_k():
    for alpha in (0.5, 0.3):
        v0, v1 = 0.0, 2.0
        t = np.arange(40) * DT
        positions = [np.array([v0 * ti if i <= 10 else v0 * t[10] + v1 * (ti - t[10]), 0, 0])
                     for i, ti in enumerate(t)]
        outs = feed(make(lowpass_alpha=alpha, max_jump=10.0), t, positions)
        beta = 1.0 - alpha
        for k in range(1, 29):
            expected = v1 + (v0 - v1) * beta ** k
            assert outs[10 + k].velocity_ned[0] == pytest.approx(expected, abs=1e-9)


def test_alpha_one_is_plain_differencing():
    t = np.array([0.0, 0.02, 0.05, 0.07])
    x = np.array([0.0, 0.01, 0.04, 0.05])
    outs = feed(make(lowpass_alpha=1.0), t, [np.array([xi, 0, 0]) for xi in x])
    assert [o.velocity_ned[0] for o in outs[1:]] == pytest.approx(np.diff(x) / np.diff(t))


def test_the_documented_minus_3_db_frequency_at_40_hz_for_alpha_half_is_4_6_hz():
    alpha, beta = 0.5, 0.5
    w_c = math.acos((1 + beta ** 2 - 2 * alpha ** 2) / (2 * beta))
    f_c = w_c * 40.0 / (2 * math.pi)
    assert f_c == pytest.approx(4.60, abs=0.005)
    # Raw velocities that are a sampled sine at f_c come out 1/sqrt(2) as large.
    n = 400
    v_raw = np.sin(2 * math.pi * f_c * np.arange(1, n) * DT)
    x = np.concatenate([[0.0], np.cumsum(v_raw * DT)])
    outs = feed(make(lowpass_alpha=alpha, max_jump=10.0), np.arange(n) * DT,
                [np.array([xi, 0, 0]) for xi in x])
    amplitude = np.max(np.abs([o.velocity_ned[0] for o in outs[200:]]))
    assert amplitude == pytest.approx(1 / math.sqrt(2), rel=0.01)


def test_a_velocity_ramp_is_followed_beta_over_alpha_plus_half_a_sample_late():
    accel = 1.5  # m/s^2, up to 4.5 m/s
    t = np.arange(120) * DT
    outs = feed(make(lowpass_alpha=0.5, max_jump=10.0), t,
                [np.array([0.5 * accel * ti ** 2, 0, 0]) for ti in t])
    delays = [t[i] - outs[i].velocity_ned[0] / accel for i in range(60, 120)]
    assert delays == pytest.approx([1.5 * DT] * 60, abs=1e-9)   # 37.5 ms at 40 Hz


# ---- velocity_std -------------------------------------------------------------------------

def test_velocity_std_matches_the_scatter_of_noisy_still_positions_with_jittered_stamps():
    rng = np.random.default_rng(4)
    sigma = 0.0005
    t = jittered_stamps(20000, rng, jitter=0.005)
    outs = feed(make(position_noise_std=sigma), t, sigma * rng.standard_normal((t.size, 3)))
    v = np.array([o.velocity_ned for o in outs[10:]])
    reported = np.array([o.velocity_std for o in outs[10:]])
    rms_reported = math.sqrt(np.mean(reported ** 2))
    print(f'scatter {v.std(axis=0) * 1e3} mm/s, reported rms {rms_reported * 1e3:.2f} mm/s')
    assert v.std(axis=0) == pytest.approx([rms_reported] * 3, rel=0.03)


def test_velocity_std_settles_at_the_documented_formula_at_a_constant_40_hz():
    sigma, alpha = 0.0005, 0.5
    outs = feed(make(position_noise_std=sigma, lowpass_alpha=alpha), np.arange(50) * DT,
                [np.zeros(3)] * 50)
    assert outs[1].velocity_std == pytest.approx(math.sqrt(2) * sigma / DT)
    expected = math.sqrt(2) * sigma / DT * math.sqrt(alpha ** 2 / (2 - alpha))
    assert outs[-1].velocity_std == pytest.approx(expected, rel=1e-6)
    assert expected == pytest.approx(0.01155, abs=1e-5)


def test_velocity_std_is_zero_when_the_noise_is_unknown_or_the_velocity_invalid():
    outs = feed(make(position_noise_std=0.0), np.arange(5) * DT, [np.zeros(3)] * 5)
    assert [o.velocity_std for o in outs] == [0.0] * 5
    assert make().update(0.0, np.zeros(3), Q_LEVEL).velocity_std == 0.0


# ---- outliers -----------------------------------------------------------------------------

def test_a_1_m_jump_is_rejected_counted_and_the_next_sample_differenced_to_the_last_accepted():
    v = 0.8
    t = np.arange(30) * DT
    positions = [np.array([v * ti, 0.0, 0.0]) for ti in t]
    positions[15] = positions[15] + np.array([1.0, 0.0, 0.0])
    mv = make()
    outs = feed(mv, t, positions)
    assert outs[15].status is SampleStatus.REJECTED_SPEED and not outs[15].valid
    assert outs[15].rejected == mv.rejected == 1
    assert outs[15].position_ned == pytest.approx(positions[14])   # the last accepted
    assert outs[16].valid and outs[16].status is SampleStatus.OK
    assert outs[16].velocity_ned == pytest.approx([v, 0.0, 0.0], abs=1e-9)
    assert all(o.valid for o in outs[16:]) and outs[-1].rejected == 1


def test_a_speed_above_max_speed_is_rejected_and_one_below_is_accepted():
    mv = make(max_speed=5.0)
    mv.update(0.0, np.zeros(3), Q_LEVEL)
    fast = mv.update(DT, np.array([0.0, 5.2 * DT, 0.0]), Q_LEVEL)
    assert fast.status is SampleStatus.REJECTED_SPEED and mv.rejected == 1
    ok = mv.update(2 * DT, np.array([0.0, 4.8 * 2 * DT, 0.0]), Q_LEVEL)
    assert ok.valid and ok.velocity_ned[1] == pytest.approx(4.8)


def test_after_a_dropout_a_jump_from_the_predicted_position_is_rejected_but_fast_flight_is_not():
    v = np.array([3.0, 0.0, 0.0])
    t = list(np.arange(20) * DT)
    mv = make(max_jump=0.5, max_gap=0.25)
    feed(mv, t, [v * ti for ti in t])
    t_after = t[-1] + 0.2                      # 0.2 s dropout, speed rule allows 1 m
    jumped = mv.update(t_after, v * t_after + np.array([0.0, 0.6, 0.0]), Q_LEVEL)
    assert jumped.status is SampleStatus.REJECTED_JUMP and mv.rejected == 1
    honest = mv.update(t_after + DT, v * (t_after + DT), Q_LEVEL)   # 0.675 m moved in 0.225 s
    assert honest.valid and honest.velocity_ned == pytest.approx(v)


def test_a_persistent_jump_is_rejected_for_at_most_max_gap_then_becomes_the_new_reference():
    t = np.arange(40) * DT
    positions = [np.zeros(3) if i < 10 else np.array([2.0, 0.0, 0.0]) for i in range(40)]
    outs = feed(make(max_gap=0.25), t, positions)
    statuses = [o.status for o in outs]
    restart = statuses.index(SampleStatus.GAP)
    assert all(s is SampleStatus.REJECTED_SPEED for s in statuses[10:restart])
    assert t[restart] - t[9] == pytest.approx(0.25 + DT)
    assert outs[restart].position_ned == pytest.approx([2.0, 0.0, 0.0])
    assert all(o.valid for o in outs[restart + 1:])
    assert outs[-1].velocity_ned == pytest.approx(np.zeros(3))


# ---- timing -------------------------------------------------------------------------------

def test_a_gap_longer_than_max_gap_restarts_and_the_first_sample_after_it_is_not_valid():
    v = np.array([0.0, 0.0, -0.5])
    t = list(np.arange(10) * DT) + list(0.5 + np.arange(10) * DT)
    mv = make(max_gap=0.25)
    outs = feed(mv, t, [v * ti for ti in t])
    assert outs[10].status is SampleStatus.GAP and not outs[10].valid
    assert outs[10].accepted and outs[10].position_ned == pytest.approx(v * t[10])
    assert outs[11].valid and outs[11].velocity_ned == pytest.approx(v)
    assert mv.rejected == 0 and mv.restarts == 1


def test_a_gap_just_under_max_gap_is_still_differenced():
    mv = make(max_gap=0.25)
    mv.update(0.0, np.zeros(3), Q_LEVEL)
    out = mv.update(0.24, np.array([0.24, 0.0, 0.0]), Q_LEVEL)
    assert out.valid and out.velocity_ned[0] == pytest.approx(1.0)


def test_duplicate_backwards_and_too_close_stamps_are_rejected_and_counted():
    mv = make(min_dt=0.005)
    mv.update(1.0, np.zeros(3), Q_LEVEL)
    mv.update(1.0 + DT, np.array([0.01, 0.0, 0.0]), Q_LEVEL)
    for t in (1.0 + DT, 1.0 + DT - 0.01, 1.0 + DT + 0.004):
        out = mv.update(t, np.array([0.01, 0.0, 0.0]), Q_LEVEL)
        assert out.status is SampleStatus.REJECTED_STAMP and not out.valid
    assert mv.rejected == 3
    out = mv.update(1.0 + 2 * DT, np.array([0.02, 0.0, 0.0]), Q_LEVEL)
    assert out.valid and out.velocity_ned[0] == pytest.approx(0.4)


def test_a_stamp_far_in_the_past_is_a_clock_restart_not_an_outlier():
    mv = make(max_gap=0.25)
    feed(mv, [100.0, 100.0 + DT], [np.zeros(3), np.zeros(3)])
    out = mv.update(3.0, np.array([1.0, 2.0, 3.0]), Q_LEVEL)
    assert out.status is SampleStatus.CLOCK_RESET and out.accepted and not out.valid
    assert mv.rejected == 0
    assert mv.update(3.0 + DT, np.array([1.0, 2.0, 3.0]), Q_LEVEL).valid


# ---- bad inputs ---------------------------------------------------------------------------

@pytest.mark.parametrize('t, position, q', [
    (0.05, [math.nan, 0.0, 0.0], Q_LEVEL),
    (0.05, [0.0, math.inf, 0.0], Q_LEVEL),
    (math.nan, [0.0, 0.0, 0.0], Q_LEVEL),
    (math.inf, [0.0, 0.0, 0.0], Q_LEVEL),
    (0.05, [0.0, 0.0, 0.0], [math.nan, 0.0, 0.0, 1.0]),
    (0.05, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]),
])
def test_a_nan_inf_or_zero_quaternion_sample_is_rejected_counted_and_never_propagated(
        t, position, q):
    mv = make()
    feed(mv, [0.0, DT], [np.zeros(3), np.array([0.01, 0.0, 0.0])])
    out = mv.update(t, position, q)
    assert out.status is SampleStatus.REJECTED_NOT_FINITE and not out.valid
    assert mv.rejected == out.rejected == 1
    for value in (out.velocity_ned, out.position_ned, out.q_ned_frd, [out.velocity_std]):
        assert np.all(np.isfinite(value))
    after = mv.update(3 * DT, np.array([0.03, 0.0, 0.0]), Q_LEVEL)
    assert after.valid and np.all(np.isfinite(after.velocity_ned))


def test_a_nan_first_sample_leaves_the_estimator_waiting_for_a_reference():
    mv = make()
    assert mv.update(0.0, [math.nan] * 3, Q_LEVEL).status is SampleStatus.REJECTED_NOT_FINITE
    assert mv.update(DT, np.zeros(3), Q_LEVEL).status is SampleStatus.START


def test_the_output_attitude_is_the_normalised_quaternion_with_w_positive():
    out = make().update(0.0, np.zeros(3), [-2.0, 0.0, 0.0, -2.0])
    assert out.q_ned_frd == pytest.approx([math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)])


@pytest.mark.parametrize('position, q', [([0.0, 0.0], Q_LEVEL), (np.zeros(3), [1.0, 0.0, 0.0]),
                                         ('abc', Q_LEVEL)])
def test_malformed_inputs_raise_a_mocap_velocity_error(position, q):
    with pytest.raises(MocapVelocityError):
        make().update(0.0, position, q)


def test_reset_forgets_the_reference_but_keeps_the_rejection_count():
    mv = make()
    feed(mv, [0.0, DT, 2 * DT], [np.zeros(3), np.zeros(3), np.array([9.0, 0.0, 0.0])])
    assert mv.rejected == 1
    mv.reset()
    out = mv.update(3 * DT, np.array([9.0, 0.0, 0.0]), Q_LEVEL)
    assert out.status is SampleStatus.START and out.rejected == 1


# ---- parameters and the GPS check ---------------------------------------------------------

@pytest.mark.parametrize('kwargs, match', [
    ({'lowpass_alpha': 0.0}, 'lowpass_alpha'),
    ({'lowpass_alpha': 1.5}, 'lowpass_alpha'),
    ({'max_speed': 0.0}, 'max_speed'),
    ({'max_speed': math.nan}, 'max_speed'),
    ({'max_jump': -1.0}, 'max_jump'),
    ({'max_gap': 0.0}, 'max_gap'),
    ({'min_dt': -0.001}, 'min_dt'),
    ({'min_dt': 0.3, 'max_gap': 0.25}, 'smaller than max_gap'),
    ({'position_noise_std': -1e-3}, 'position_noise_std'),
    ({'max_speed': 'fast'}, 'must be a number'),
    ({'max_speed': True}, 'must be a number'),
])
def test_bad_parameters_raise_a_mocap_velocity_error_naming_the_parameter(kwargs, match):
    with pytest.raises(MocapVelocityError, match=match):
        MocapVelocityParams(**kwargs)


def test_the_defaults_are_the_authors_half_half_filter_and_5_m_s():
    params = MocapVelocityParams()
    assert (params.lowpass_alpha, params.max_speed) == (0.5, 5.0)
    assert isinstance(MocapVelocityError('x'), ValueError)


def test_a_gps_velocity_is_plausible_only_when_finite_and_no_faster_than_max_speed():
    assert plausible_velocity([1.0, 2.0, -0.5], 5.0)
    assert not plausible_velocity([4.0, 4.0, 0.0], 5.0)
    assert not plausible_velocity([math.nan, 0.0, 0.0], 5.0)
    assert not plausible_velocity([0.0, 0.0], 5.0)


def test_the_reported_delay_is_where_a_velocity_ramp_is_matched():
    import numpy as np

    from vaa_estimator.mocap_velocity import MocapVelocity, MocapVelocityParams
    core = MocapVelocity(MocapVelocityParams())
    accel = 1.0                                   # [m/s^2] constant, along north
    out = None
    for k in range(200):                          # 40 Hz for 5 s
        t = k * 0.025
        out = core.update(t, np.array([0.5 * accel * t * t, 0.0, 0.0]), np.array([1, 0, 0, 0.0]))
    # the filtered velocity equals the true velocity at t - delay
    assert out.delay == pytest.approx(0.0375, abs=1e-3)
    assert out.velocity_ned[0] == pytest.approx(accel * (out.t - out.delay), abs=1e-6)
