"""Closed loop in the batch simulator on the project's own estimator and controller cores.

No ground truth is read by the flight code (vaa_tools.paper_stack); truth is
only used here to score the flight.
"""

from __future__ import annotations

import math

import numpy as np

from vaa_sim import ros_batch, scenario
from vaa_tools import evaluate
from vaa_tools.paper_stack import EstimatorControllerStack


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
