"""Closed loop in the batch simulator on the project's own estimator and controller cores.

No ground truth is read by the flight code (vaa_sim.paper_stack); truth is
only used here to score the flight.
"""

from __future__ import annotations

import math

import numpy as np

from vaa_sim import ros_batch, scenario
from vaa_sim.paper_stack import EstimatorControllerStack
from vaa_tools import evaluate


def test_figure8_in_gusts_is_flown_on_the_estimator_within_15_cm_and_lands(tmp_path):
    bag = tmp_path / 'f8'
    result = ros_batch.run_batch(scenario.load('figure8'), 60.0, 1, bag,
                                 flight_stack=EstimatorControllerStack())
    assert result.landed and not result.crashed
    truth = evaluate.load_truth(bag)
    t = truth.t - truth.t[0]
    flying = (t > 10.0) & (t < 48.0)
    w = 2.0 * math.pi / 20.0                                  # the scenario's figure-eight
    tau = t[flying] - 8.0
    err = truth.position_ned[flying] - np.column_stack(
        [np.cos(w * tau), np.sin(2 * w * tau), -np.ones(tau.size)])
    assert math.sqrt(float(np.mean(np.sum(err ** 2, axis=1)))) < 0.15
    assert truth.position_ned[-1, 2] == 0.0                   # on the ground at the end


def test_velocity_steps_in_wind_with_a_20_percent_mass_error_meet_the_issue_figures():
    from vaa_tools import controller_bench as bench

    trace = bench.fly('velocity_steps', 'paper', 1.2, 1, 32.0)
    steps = [bench.step_figures(trace, *s) for s in bench.VELOCITY_STEPS]
    assert max(s.settling_time for s in steps) < 1.5
    assert max(s.overshoot for s in steps) < 20.0
    assert max(s.steady_state_error for s in steps) < 0.05
    assert bench.yaw_error_deg(trace, *bench.YAW_STEP) < 2.0


def test_the_paper_controller_tracks_the_figure8_better_than_the_pid_baseline_with_mass_error():
    from vaa_tools import controller_bench as bench

    ours = bench.position_rms(bench.fly('figure8', 'paper', 1.2, 1, 48.0), 10.0, 48.0)
    pid = bench.position_rms(bench.fly('figure8', 'pid', 1.2, 1, 48.0), 10.0, 48.0)
    assert ours < 0.15 and ours < pid


def test_when_the_estimator_dies_the_imu_fallback_lands_upright_and_disarms():
    stack = EstimatorControllerStack(estimator_failure_time=8.0)
    result = ros_batch.run_batch(scenario.load('hover'), 20.0, 1, None, flight_stack=stack)
    assert result.landed and not result.crashed
    assert stack.fallback.touched_down and not stack._armed
