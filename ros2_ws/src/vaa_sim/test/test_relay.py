"""The radio_link node's rules without ROS: time base, link changes, wake-ups, parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vaa_sim.link import MOCAP_CHANNEL, LinkError, LinkParams, RadioLink
from vaa_sim.relay import LINK_PARAMETERS, LinkRelay, describe, link_params

S = 1_000_000_000  # ns per s


def make_relay(**kwargs) -> LinkRelay:
    params = LinkParams(**kwargs)
    return LinkRelay(RadioLink(params, np.random.default_rng(0)), params.rate_caps())


def test_time_starts_at_the_first_clock_reading_and_is_none_before_sim_time():
    relay = make_relay()
    assert relay.elapsed(0) is None
    assert relay.elapsed(5 * S) == 0.0
    assert relay.elapsed(7 * S) == pytest.approx(2.0)
    assert not relay.jumped_back


def test_a_clock_that_jumps_back_starts_the_link_over_from_that_reading():
    relay = make_relay(jitter_s=0.0)
    relay.elapsed(10 * S)
    assert relay.offer('setpoint', 0.0, b'x')
    assert relay.elapsed(3 * S) == 0.0 and relay.jumped_back
    assert relay.link.in_flight == 0                     # the link was reset
    assert relay.elapsed(4 * S) == pytest.approx(1.0) and not relay.jumped_back


def test_a_message_is_due_after_the_latency_and_the_wake_up_is_that_far_in_ns():
    relay = make_relay(latency_s=0.010, jitter_s=0.0)
    assert relay.wake_after_ns(0.0) is None
    assert relay.offer('setpoint', 1.0, b'sp')
    assert relay.wake_after_ns(1.0) == math.ceil((1.010 - 1.0) * 1e9)
    assert relay.due(1.005) == []
    assert relay.due(1.010) == [('setpoint', b'sp')]
    assert relay.wake_after_ns(1.010) is None


def test_a_wake_up_already_due_is_one_nanosecond_not_zero():
    relay = make_relay(latency_s=0.010, jitter_s=0.0)
    relay.offer('setpoint', 0.0, b'sp')
    assert relay.wake_after_ns(0.5) == 1


def test_the_mocap_channel_is_held_to_its_rate_cap_and_the_setpoints_are_not_capped():
    relay = make_relay(mocap_rate_cap_hz=40.0)
    mocap = setpoints = 0
    for k in range(100):                                   # 100 Hz for 1 s on both channels
        mocap += relay.offer(MOCAP_CHANNEL, k * 0.01, k)
        setpoints += relay.offer('setpoint', k * 0.01, k)
    assert 40 <= mocap <= 41 and setpoints == 100         # at most f + 1 in one second
    assert relay.status(1.0).dropped_rate_cap == 100 - mocap


def test_a_link_change_is_reported_once_each_way():
    relay = make_relay(link_down_windows=((1.0, 2.0),))
    assert relay.link_change(0.5) is None
    assert relay.link_change(1.5) is False
    assert relay.link_change(1.6) is None
    assert relay.link_change(2.5) is True
    assert relay.link_change(2.6) is None


def test_the_status_counts_what_was_forwarded_and_dropped():
    relay = make_relay(latency_s=0.0, jitter_s=0.0, link_down_windows=((1.0, 2.0),))
    relay.offer('setpoint', 0.0, b'a')
    relay.due(0.0)
    relay.offer('setpoint', 1.5, b'b')                      # inside the outage
    figures = relay.status(1.5)
    assert (figures.link_up, figures.forwarded, figures.dropped_link_down) == (False, 1, 1)
    assert figures.dropped_loss == 0 and figures.mocap_rate == 0.0


def test_the_parameter_table_builds_the_default_link_params():
    values = {name: default for name, default, _, _, _ in LINK_PARAMETERS}
    assert link_params(values, []) == LinkParams()
    for name, default, _, low, high in LINK_PARAMETERS:
        assert low <= default <= high, name


def test_outages_come_as_flat_pairs_and_malformed_ones_are_refused():
    values = {name: default for name, default, _, _, _ in LINK_PARAMETERS}
    assert link_params(values, [1.0, 2.0]).link_down_windows == ((1.0, 2.0),)
    with pytest.raises(LinkError):
        link_params(values, [1.0])


def test_the_start_up_line_names_the_delays_in_ms_and_the_seed():
    line = describe(LinkParams(), 7)
    assert line.startswith('radio link: latency 10.0 +- 2.0 ms, loss 0.00, mocap cap 40 Hz')
    assert line.endswith('0 link-down window(s), seed 7')
