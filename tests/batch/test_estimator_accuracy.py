"""av_estimator meets its accuracy targets on seeded simulations (issue targets).

Pipeline, as a user runs it: ``vaa sim`` (batch simulator) -> ``vaa replay``
(mc_quat_pos_control + av_estimator cores) -> ``vaa_tools.evaluate``, whose
math is independent of the estimator's and the simulator's.
"""

from __future__ import annotations

import math

import pytest
import transforms3d.euler as te
import transforms3d.quaternions as tq
import yaml

from vaa_common import so3
from vaa_estimator.ros_replay import replay
from vaa_sim import ros_batch, scenario
from vaa_tools import evaluate

TOPICS = {'imu': '/uav/imu', 'mag': '/uav/mag', 'mocap': '/uav/mocap/pose', 'esc': '/uav/esc'}


def simulate(tmp, name, duration=60.0, seed=1):
    """``vaa sim``: the batch simulation of a scenario -> its bag directory."""
    sim = tmp / f'{name}_sim'
    ros_batch.run_batch(scenario.load(name), duration, seed, sim)
    return sim


def replay_and_load(sim, tmp, label, params=None, perturb=None):
    """``vaa replay`` of a simulated bag (with estimator parameters) -> (truth, estimates)."""
    params_file = None
    if params:
        params_file = tmp / f'{label}_params.yaml'
        params_file.write_text(yaml.safe_dump({'av_estimator': {'ros__parameters': params}}))
    est = tmp / f'{label}_est'
    replay(sim, est, TOPICS, params_file, perturb=perturb)
    return evaluate.load_truth(sim), evaluate.load_estimates(est)


# Each scenario is simulated once per module (a 60 s simulation takes about 7 s, a replay
# about 5 s on the build machine); the tests replay it with their own estimator settings.
@pytest.fixture(scope='module')
def figure8_sim(tmp_path_factory):
    return simulate(tmp_path_factory.mktemp('f8'), 'figure8')


@pytest.fixture(scope='module')
def figure8(figure8_sim):
    return replay_and_load(figure8_sim, figure8_sim.parent, 'figure8')


@pytest.fixture(scope='module')
def mocap_dropout(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('dropout')
    return replay_and_load(simulate(tmp, 'mocap_dropout'), tmp, 'mocap_dropout')


@pytest.fixture(scope='module')
def drag_runs(tmp_path_factory):
    """shuttle_x (true c = 0.05) replayed from c = 0.025, adapted and fixed."""
    tmp = tmp_path_factory.mktemp('drag')
    sim = simulate(tmp, 'shuttle_x')
    return {adapt: replay_and_load(sim, tmp, f'adapt_{adapt}',
                                   params={'drag_coefficient': 0.025, 'drag_adapt': adapt})
            for adapt in (True, False)}


def test_figure8_in_3_m_s_gusts_meets_the_tilt_yaw_velocity_and_wind_targets(figure8):
    m = evaluate.metrics(*figure8, start=10.0)
    assert m['tilt_rms_deg'] < 0.5
    assert m['yaw_rms_deg'] < 1.0
    assert m['velocity_world_rms'] < 0.05
    assert m['wind_horizontal_rms'] < 0.3


def test_figure8_attitude_is_better_than_the_attitude_only_mahony_baseline(figure8, figure8_sim):
    from vaa_tools.baseline import run_mahony
    truth, est = figure8
    mahony, _ = run_mahony(figure8_sim)
    ours = evaluate.metrics(truth, est, start=10.0)
    theirs = evaluate.metrics(truth, mahony, start=10.0)
    assert ours['tilt_rms_deg'] < theirs['tilt_rms_deg']
    assert ours['yaw_rms_deg'] < theirs['yaw_rms_deg']


def test_during_a_10_s_vicon_dropout_tilt_and_body_velocity_stay_within_targets(mocap_dropout):
    truth, est = mocap_dropout
    m = evaluate.metrics(truth, est, start=25.0, end=35.0)
    assert m['tilt_rms_deg'] < 1.5
    assert m['velocity_body_rms'] < 0.2
    after = evaluate.metrics(truth, est, start=40.0, end=50.0)    # aiding back: re-converged
    assert after['tilt_rms_deg'] < 0.5 and after['velocity_world_rms'] < 0.05


def test_from_a_180_deg_yaw_and_60_deg_tilt_error_in_flight_it_is_below_2_deg_within_10_s(
        figure8_sim, tmp_path):
    state = {'done': False}

    def perturb(t, core):
        if not state['done'] and core.initialized and t - state.setdefault('t0', t) > 12.0:
            q = so3.to_quaternion(core.r1)
            bad = tq.qmult(q, tq.qmult(te.euler2quat(0, 0, math.pi),
                                       te.euler2quat(math.radians(60), 0, 0)))
            core.reset_attitude(tuple(bad))
            state['done'], state['t'] = True, t

    truth, est = replay_and_load(figure8_sim, tmp_path, 'perturbed', perturb=perturb)
    t_reset = state['t'] - truth.t[0]
    right_after = evaluate.metrics(truth, est, start=t_reset, end=t_reset + 0.5)
    assert right_after['max_tilt_deg'] > 50.0                       # the error really was made
    later = evaluate.metrics(truth, est, start=t_reset + 10.0, end=t_reset + 25.0)
    assert later['attitude_rms_deg'] < 2.0 and later['max_tilt_deg'] < 2.0


def test_online_drag_coefficient_converges_from_a_50_percent_wrong_start(drag_runs):
    truth, est = drag_runs[True]
    assert est.drag_coefficient[-1] == pytest.approx(0.05, rel=0.05)


def test_adapting_a_wrong_drag_coefficient_degrades_velocity_and_attitude_less(drag_runs):
    adapted = evaluate.metrics(*drag_runs[True], start=20.0)
    fixed = evaluate.metrics(*drag_runs[False], start=20.0)
    assert adapted['velocity_body_rms'] < 0.5 * fixed['velocity_body_rms']
    assert adapted['tilt_rms_deg'] <= fixed['tilt_rms_deg'] + 0.01


def test_when_the_vicon_returns_the_published_attitude_does_not_jump(mocap_dropout):
    truth, est = mocap_dropout
    t = est.t - truth.t[0]
    window = (t > 34.5) & (t < 37.0)                 # the Vicon comes back at 35 s
    q = est.q_ned_frd[window]
    steps = [2.0 * math.degrees(math.acos(min(1.0, abs(float(a @ b)))))
             for a, b in zip(q[:-1], q[1:], strict=True)]
    err = evaluate.metrics(truth, est, start=34.5, end=35.0)['max_tilt_deg']
    assert max(steps) < 0.2                          # per 5 ms sample: no jump ...
    assert max(steps) < max(err, 0.2)                # ... larger than the error it removes
