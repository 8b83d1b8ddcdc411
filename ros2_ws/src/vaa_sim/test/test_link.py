"""The radio link core: rate cap, loss, outages, latency, order, determinism, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vaa_sim.link import (
    MOCAP_CHANNEL,
    STATUS_CHANNEL,
    TELEMETRY_CHANNEL,
    LinkError,
    LinkParams,
    PeriodicSchedule,
    RadioLink,
    windows_from_flat,
)


def make_link(seed: int = 0, **kwargs) -> RadioLink:
    return RadioLink(LinkParams(**kwargs), np.random.default_rng(seed))


def run(link: RadioLink, offers, poll_dt: float = 1e-4, tail_s: float = 0.1):
    """Offer ``(t, channel, payload, cap)`` tuples in time order, polling ``due`` every poll_dt.

    Returns ``(poll time, channel, payload)`` for every delivery, in delivery order.
    """
    out = []
    k = 0

    def poll_until(t_end: float, inclusive: bool) -> None:
        nonlocal k
        while k * poll_dt < t_end or (inclusive and k * poll_dt <= t_end):
            t = k * poll_dt
            out.extend((t, ch, p) for ch, p in link.due(t))
            k += 1

    last_t = 0.0
    for t, channel, payload, cap in offers:
        poll_until(t, inclusive=False)
        out.extend((t, ch, p) for ch, p in link.due(t))
        link.offer(channel, t, payload, cap)
        last_t = t
    poll_until(last_t + tail_s, inclusive=True)
    return out


def stream(rate_hz: float, duration_s: float, channel: str = MOCAP_CHANNEL,
           cap: float | None = None, start_s: float = 0.0):
    """Offers of one channel at a fixed rate; each payload is its offer time (s)."""
    n = round(rate_hz * duration_s)
    return [(start_s + i / rate_hz, channel, start_s + i / rate_hz, cap) for i in range(n)]


# ---- rate cap ------------------------------------------------------------------------------

def test_a_100_hz_mocap_stream_for_10_s_is_delivered_at_40_hz_within_5_percent():
    link = make_link()
    delivered = run(link, stream(100.0, 10.0, cap=40.0), poll_dt=1e-3)
    rate = len(delivered) / 10.0
    assert rate == pytest.approx(40.0, rel=0.05)
    assert rate == pytest.approx(40.0, abs=0.11)  # the schedule is exact: 400 or 401 messages
    counters = link.counters(MOCAP_CHANNEL)
    assert counters.forwarded == len(delivered)
    assert counters.dropped_rate_cap == 1000 - len(delivered)
    assert counters.dropped_loss == counters.dropped_link_down == 0


def test_the_rate_cap_gives_40_hz_when_the_100_hz_input_arrives_with_jitter():
    rng = np.random.default_rng(5)
    times = np.sort(np.arange(1000) * 0.01 + rng.uniform(-0.003, 0.003, 1000)) + 0.01
    link = make_link(seed=1)
    delivered = run(link, [(t, MOCAP_CHANNEL, t, 40.0) for t in times], poll_dt=1e-3)
    assert len(delivered) / 10.0 == pytest.approx(40.0, rel=0.05)


@pytest.mark.parametrize('input_hz', [45.0, 50.0, 60.0, 100.0, 200.0])
def test_the_rate_cap_gives_the_cap_for_any_faster_input(input_hz):
    delivered = run(make_link(), stream(input_hz, 10.0, cap=40.0), poll_dt=1e-3)
    assert len(delivered) / 10.0 == pytest.approx(40.0, rel=0.02)


def test_the_status_and_telemetry_channels_each_keep_their_own_10_hz_cap():
    caps = LinkParams().rate_caps()
    offers = sorted(stream(200.0, 10.0, TELEMETRY_CHANNEL, caps[TELEMETRY_CHANNEL])
                    + stream(20.0, 10.0, STATUS_CHANNEL, caps[STATUS_CHANNEL]))
    link = make_link()
    delivered = run(link, offers, poll_dt=1e-3)
    status = [p for _, ch, p in delivered if ch == STATUS_CHANNEL]
    telemetry = [p for _, ch, p in delivered if ch == TELEMETRY_CHANNEL]
    assert len(status) / 10.0 == pytest.approx(10.0, abs=0.11)     # 100 or 101 of 200
    assert len(telemetry) / 10.0 == pytest.approx(10.0, abs=0.11)  # 100 or 101 of 2000
    assert max(np.diff(status)) <= 0.1 + 1e-9       # the latest status is never 0.1 s stale
    assert link.counters(STATUS_CHANNEL).dropped_rate_cap == 200 - len(status)


def test_the_rate_caps_name_the_capped_channels():
    caps = LinkParams(mocap_rate_cap_hz=30.0, telemetry_rate_cap_hz=5.0,
                      status_rate_cap_hz=4.0).rate_caps()
    assert caps == {MOCAP_CHANNEL: 30.0, TELEMETRY_CHANNEL: 5.0, STATUS_CHANNEL: 4.0}


def test_a_stream_slower_than_the_cap_passes_whole():
    delivered = run(make_link(), stream(25.0, 4.0, cap=40.0), poll_dt=1e-3)
    assert len(delivered) == 100


def test_after_a_pause_the_cap_allows_no_burst():
    offers = stream(100.0, 2.0, cap=40.0) + stream(100.0, 2.0, cap=40.0, start_s=5.0)
    delivered = run(make_link(jitter_s=0.0), offers)
    sent = np.array([p for _, _, p in delivered])
    assert np.diff(sent).min() >= 0.5 / 40.0 - 1e-9   # never closer than half a period
    for start in np.arange(0.0, 7.0, 0.05):             # never more than the cap + 1 a second
        assert np.count_nonzero((sent >= start) & (sent < start + 1.0)) <= 41


def test_the_delivered_mocap_rate_over_the_last_second_reads_40_hz():
    link = make_link()
    run(link, stream(100.0, 5.0, cap=40.0), tail_s=0.0)
    assert link.mocap_rate(4.99) == pytest.approx(40.0, abs=1.0)
    assert link.delivered_rate('setpoint', 4.99) == 0.0
    assert link.mocap_rate(7.0) == 0.0   # nothing in the last second


# ---- loss ----------------------------------------------------------------------------------

def test_a_loss_probability_of_0_3_drops_about_30_percent():
    link = make_link(seed=42, loss_probability=0.3)
    delivered = run(link, stream(100.0, 50.0), poll_dt=1e-3)
    counters = link.counters()
    assert counters.offered == 5000
    assert counters.dropped_loss / 5000 == pytest.approx(0.3, abs=0.05)
    assert counters.forwarded == len(delivered) == 5000 - counters.dropped_loss


def test_loss_applies_after_the_rate_cap():
    link = make_link(seed=3, loss_probability=0.3)
    delivered = run(link, stream(100.0, 20.0, cap=40.0), poll_dt=1e-3)
    assert len(delivered) / 20.0 == pytest.approx(40.0 * 0.7, rel=0.1)
    assert link.counters().dropped_rate_cap == pytest.approx(1200, abs=2)


def test_a_loss_probability_of_1_delivers_nothing():
    link = make_link(loss_probability=1.0)
    assert run(link, stream(100.0, 1.0)) == []
    assert link.counters().dropped_loss == 100


# ---- outages -------------------------------------------------------------------------------

def test_a_link_down_window_drops_everything_inside_it_and_counts_it():
    link = make_link(latency_s=0.004, jitter_s=0.0, link_down_windows=((2.0, 3.0),))
    delivered = run(link, stream(100.0, 5.0))
    sent = np.array([p for _, _, p in delivered])
    assert not np.any((sent >= 2.0) & (sent < 3.0))
    assert len(delivered) == 400
    assert link.counters(MOCAP_CHANNEL).dropped_link_down == 100
    assert link.link_up(1.999) and not link.link_up(2.0)
    assert not link.link_up(2.999) and link.link_up(3.0)


def test_a_message_whose_delivery_falls_inside_a_window_is_dropped():
    link = make_link(latency_s=0.015, jitter_s=0.0, link_down_windows=((2.0, 3.0),))
    run(link, stream(100.0, 5.0))
    assert link.counters().dropped_link_down == 101   # 1.99 s would arrive at 2.005 s


def test_link_down_windows_drop_every_channel():
    offers = sorted(stream(100.0, 2.0) + stream(50.0, 2.0, channel='setpoint'))
    link = make_link(link_down_windows=[(0.5, 1.0), (1.5, 1.6)])
    run(link, offers)
    assert link.counters(MOCAP_CHANNEL).dropped_link_down == pytest.approx(60, abs=2)
    assert link.counters('setpoint').dropped_link_down == pytest.approx(30, abs=2)


# ---- latency, jitter, order ----------------------------------------------------------------

def test_delays_stay_within_latency_plus_minus_jitter_and_each_channel_stays_in_order():
    offers = sorted(stream(500.0, 2.0) + stream(333.0, 2.0, channel='setpoint'))
    link = make_link(seed=7, latency_s=0.010, jitter_s=0.004)
    delivered = run(link, offers, poll_dt=1e-4)
    assert len(delivered) == len(offers)
    delays = np.array([t - p for t, _, p in delivered])
    assert delays.min() >= 0.010 - 0.004 - 1e-9
    assert delays.max() <= 0.010 + 0.004 + 1e-4 + 1e-9   # + one poll step
    assert delays.max() - delays.min() > 0.004           # the jitter is there
    for channel in (MOCAP_CHANNEL, 'setpoint'):
        sent = [p for _, ch, p in delivered if ch == channel]
        assert sent == sorted(sent), f'{channel} delivered out of order'
    poll_times = [t for t, _, _ in delivered]
    assert poll_times == sorted(poll_times)


def test_the_mean_latency_over_the_last_second_is_the_configured_latency():
    link = make_link(seed=2, latency_s=0.010, jitter_s=0.002)
    run(link, stream(100.0, 3.0), tail_s=0.0)
    assert link.mean_latency(2.995) == pytest.approx(0.010, abs=0.0005)
    assert math.isnan(link.mean_latency(10.0))


def test_jitter_larger_than_the_latency_floors_the_delay_at_zero():
    link = make_link(seed=4, latency_s=0.001, jitter_s=0.005)
    delivered = run(link, stream(100.0, 2.0))
    assert len(delivered) == 200
    assert min(t - p for t, _, p in delivered) >= 0.0


def test_zero_latency_delivers_at_the_offer_time():
    link = make_link(latency_s=0.0, jitter_s=0.0)
    assert link.offer('command', 1.0, 'arm')
    assert link.next_delivery() == 1.0
    assert link.due(1.0) == [('command', 'arm')]
    assert link.in_flight == 0 and link.next_delivery() is None


def test_payloads_are_delivered_as_the_same_objects():
    link = make_link()
    payload = b'\x00\x01cdr'
    link.offer('setpoint', 0.0, payload)
    ((channel, got),) = link.due(1.0)
    assert channel == 'setpoint' and got is payload


# ---- determinism ---------------------------------------------------------------------------

def test_the_same_seed_gives_an_identical_outcome():
    offers = sorted(stream(100.0, 5.0, cap=40.0) + stream(50.0, 5.0, channel='setpoint'))
    kwargs = {'loss_probability': 0.2, 'jitter_s': 0.004}
    first, second = make_link(seed=11, **kwargs), make_link(seed=11, **kwargs)
    out1, out2 = run(first, offers), run(second, offers)
    assert out1 == out2
    assert first.counters() == second.counters()
    assert run(make_link(seed=12, **kwargs), offers) != out1


def test_reset_forgets_in_flight_messages_and_counters_and_accepts_earlier_times():
    link = make_link()
    link.offer(MOCAP_CHANNEL, 5.0, 'a', 40.0)
    link.reset()
    assert link.in_flight == 0 and link.counters().offered == 0
    assert link.offer(MOCAP_CHANNEL, 0.0, 'b', 40.0)


# ---- validation ----------------------------------------------------------------------------

@pytest.mark.parametrize(('field', 'value'), [
    ('latency_s', -0.001), ('latency_s', math.nan), ('latency_s', math.inf),
    ('latency_s', 'fast'), ('jitter_s', -1.0), ('loss_probability', -0.1),
    ('loss_probability', 1.5), ('loss_probability', math.nan), ('mocap_rate_cap_hz', 0.0),
    ('mocap_rate_cap_hz', -40.0), ('telemetry_rate_cap_hz', 0.0), ('mocap_rate_cap_hz', True),
    ('status_rate_cap_hz', 0.0), ('status_rate_cap_hz', math.nan),
])
def test_bad_parameters_raise_a_link_error_naming_the_field(field, value):
    with pytest.raises(LinkError, match=field):
        LinkParams(**{field: value})


@pytest.mark.parametrize('windows', [
    ((3.0, 2.0),), ((2.0, 2.0),), ((1.0, math.nan),), ((1.0,),), (5.0,), ((1.0, 2.0, 3.0),),
])
def test_bad_link_down_windows_raise_a_link_error(windows):
    with pytest.raises(LinkError, match=r'link_down_windows\[0\]'):
        LinkParams(link_down_windows=windows)


def test_link_errors_are_value_errors():
    assert issubclass(LinkError, ValueError)


def test_windows_from_a_flat_list_are_paired_and_an_odd_list_is_refused():
    assert windows_from_flat([1.0, 2.0, 5.0, 6.5]) == ((1.0, 2.0), (5.0, 6.5))
    assert windows_from_flat([]) == ()
    with pytest.raises(LinkError, match='pairs'):
        windows_from_flat([1.0, 2.0, 3.0])


def test_parameters_are_frozen_and_windows_normalised_to_float_pairs():
    params = LinkParams(link_down_windows=[[1, 2]])
    assert params.link_down_windows == ((1.0, 2.0),)
    assert isinstance(params.link_down_windows[0][0], float)
    with pytest.raises(AttributeError):
        params.latency_s = 1.0  # type: ignore[misc]


def test_the_defaults_are_those_of_the_paper_radio():
    params = LinkParams()
    assert params.mocap_rate_cap_hz == 40.0
    assert params.telemetry_rate_cap_hz == params.status_rate_cap_hz == 10.0
    assert (params.latency_s, params.jitter_s, params.loss_probability) == (0.010, 0.002, 0.0)
    assert params.link_down_windows == ()


def test_time_going_backwards_raises_a_link_error():
    link = make_link()
    link.due(2.0)
    with pytest.raises(LinkError, match='backwards'):
        link.offer(MOCAP_CHANNEL, 1.0, None)
    with pytest.raises(LinkError, match='backwards'):
        link.mocap_rate(1.0)
    with pytest.raises(LinkError, match='finite'):
        link.due(math.nan)


@pytest.mark.parametrize('cap', [0.0, -1.0, math.inf, math.nan])
def test_a_bad_rate_cap_raises_a_link_error(cap):
    with pytest.raises(LinkError, match='rate_cap_hz'):
        make_link().offer(MOCAP_CHANNEL, 0.0, None, cap)


def test_a_bad_statistics_window_raises_a_link_error():
    with pytest.raises(LinkError, match='stats_window_s'):
        RadioLink(LinkParams(), np.random.default_rng(0), stats_window_s=0.0)


# ---- the status schedule ---------------------------------------------------------------------

def due_times(schedule: PeriodicSchedule, polls) -> list[float]:
    return [round(t, 6) for t in polls if schedule.due(t)]


def test_a_schedule_polled_every_tick_reports_once_a_period_from_the_first_poll():
    polls = [0.03 + 0.1 * k for k in range(41)]
    assert due_times(PeriodicSchedule(1.0, 0.1), polls) == [0.03, 1.03, 2.03, 3.03, 4.03]


def test_a_poll_a_little_early_still_takes_its_report():
    schedule = PeriodicSchedule(1.0, 0.1)
    assert due_times(schedule, [0.0, 0.5, 0.999, 1.5, 2.0]) == [0.0, 0.999, 2.0]


def test_a_skipped_tick_delays_the_report_by_one_tick_and_keeps_the_spacing():
    polls = [0.1 * k for k in range(31) if k != 20]      # the tick at 2.0 s never came
    assert due_times(PeriodicSchedule(1.0, 0.1), polls) == [0.0, 1.0, 2.1, 3.0]


def test_two_polls_at_the_same_time_report_once():
    assert due_times(PeriodicSchedule(1.0, 0.1), [0.0, 1.0, 1.0, 1.05]) == [0.0, 1.0]


def test_after_a_long_gap_the_schedule_restarts_from_the_poll():
    assert due_times(PeriodicSchedule(1.0, 0.1), [0.0, 3.55, 4.0, 4.55]) == [0.0, 3.55, 4.55]


def test_when_time_goes_back_the_schedule_starts_over():
    assert due_times(PeriodicSchedule(1.0, 0.1), [0.0, 1.0, 2.0, 0.0, 0.5, 1.0]) == [
        0.0, 1.0, 2.0, 0.0, 1.0]


def test_a_tick_longer_than_the_period_is_refused():
    with pytest.raises(LinkError, match='tick'):
        PeriodicSchedule(1.0, 2.0)
