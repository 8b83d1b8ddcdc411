"""The default estimator on vehicles it was not tuned for (issue 13, vaa_tools.foreign).

One case per flight of the foreign-vehicle set, on a seed that was not used for
tuning (1-3 were), through the pipeline a user runs: batch simulation with the
stand-in autopilot, ``vaa replay`` of /uav/imu, /uav/mag and /uav/mocap/pose
only, scoring against the truth after 10 s next to ahrs' Mahony and Madgwick.
``vaa bench foreign --seeds 11,12,13`` prints the whole table (docs/ESTIMATOR.md).
"""

from __future__ import annotations

import math

import pytest

from vaa_tools import foreign

SEED = 11


@pytest.fixture(scope='module')
def cases():
    return {}


def case(cases, flight, vehicle, baselines=False):
    if (flight, vehicle) not in cases:
        cases[(flight, vehicle)] = foreign.run_case(flight, vehicle, SEED, baselines=baselines)
    return cases[(flight, vehicle)]


def test_a_hover_in_gusts_started_in_the_air_has_less_tilt_error_than_the_ahrs_filters(cases):
    r = case(cases, 'hover', 'light', baselines=True)
    assert r.tilt_rms < 0.5
    assert r.tilt_rms < r.mahony_tilt_rms and r.tilt_rms < r.madgwick_tilt_rms
    # only c W is observable in a steady hover: the estimator must say so, not guess
    assert math.isnan(r.wind_rms_observable)


def test_a_figure_eight_in_gusts_keeps_the_tilt_within_half_a_degree(cases):
    r = case(cases, 'figure8', 'heavy')
    assert r.tilt_rms < 0.5 and r.max_tilt < 1.0
    assert r.drag_end == pytest.approx(r.drag_true, rel=0.15)


def test_an_aggressive_flight_at_35_deg_keeps_the_tilt_within_one_degree(cases):
    r = case(cases, 'aggressive', 'light')
    assert r.true_max_tilt > 30.0 and r.true_max_speed > 3.5       # it was aggressive
    assert r.tilt_rms < 1.0
    assert r.drag_end == pytest.approx(r.drag_true, rel=0.10)


def test_after_the_mocap_is_lost_tilt_and_heading_hold_for_45_s(cases):
    r = case(cases, 'mocap_lost', 'heavy')
    assert r.tilt_rms < 1.0
    assert r.yaw_rms_without_mocap < 2.0
