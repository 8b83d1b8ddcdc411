"""Outdoors without Vicon: `scripts/start.sh --headless --scenario outdoor --record DIR`.

The simulated GPS (5 Hz, 0.1 s late, a wandering fix) is the only aid: the
estimator takes its velocity and position through mc_quat_pos_control (no
mocap pose, no mocap attitude), the ground station its position on
/gs/mocap/pose (docs/LAUNCH.md, "Outdoor: GPS instead of Vicon"). One flight,
take-off, figure-eight, landing, read back with `rosbags` and scored against
the simulator's truth. Stamps are simulated time (lockstep, up to 3x real time).
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from flight_safety import TEST_REAL_TIME_FACTOR, assert_bag_upright, params_file
from rosbags.highlevel import AnyReader

REPO = Path(__file__).resolve().parents[1]
SOURCE_GPS = 2        # vaa_msgs/VelocityMeasurement


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_the_outdoor_flight_flies_on_gps_alone_and_lands_upright(tmp_path, ros_env):
    bag = tmp_path / 'outdoor'
    params = params_file(tmp_path, tmp_path / 'sim_stats.json',
                         {'sim': {'real_time_factor': TEST_REAL_TIME_FACTOR}})
    result = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'start.sh'), '--headless', '--no-status', '--no-phone',
         '--scenario', 'outdoor', '--duration', '240', '--record', str(bag), '--params',
         str(params)], env=ros_env, capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'landed: quitting' in result.stdout
    assert_bag_upright(bag)

    want = ('/gs/fsm/state', '/uav/gps/fix', '/gs/mocap/pose', '/uav/velocity/measured',
            '/uav/setpoint', '/sim/truth')
    got: dict[str, list] = {topic: [] for topic in want}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic in want]
        for conn, _, raw in reader.messages(connections=conns):
            got[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    states = [int(m.state) for m in got['/gs/fsm/state']]
    states = [s for i, s in enumerate(states) if i == 0 or s != states[i - 1]]
    assert states[-6:] == [1, 2, 7, 2, 3, 0]

    fixes = [_stamp(m) for m in got['/uav/gps/fix']]
    assert (len(fixes) - 1) / (fixes[-1] - fixes[0]) == pytest.approx(5.0, rel=0.02)
    # no Vicon: the ground's pose is the GPS position, with no attitude
    poses = [_stamp(m) for m in got['/gs/mocap/pose']]
    assert set(poses) & set(fixes) and abs(len(poses) - len(fixes)) <= 2   # the same solutions
    assert all(m.pose.orientation.w == 0.0 for m in got['/gs/mocap/pose'])
    # the estimator is aided by the GPS only, each velocity with its fix's position once
    # a fix is there (the first fix, on another topic, may arrive after a few velocities)
    measured = got['/uav/velocity/measured']
    assert measured and all(m.source == SOURCE_GPS and not m.attitude_valid for m in measured)
    later = [m for m in measured if _stamp(m) > fixes[0] + 0.5]
    assert later and all(m.position_valid for m in later)

    # horizontal tracking of the position setpoints by the truth (as flight_check scores it):
    # the GPS position's drift is in it, as it is in a real flight
    truth = got['/sim/truth']
    t_truth = np.array([_stamp(m) for m in truth])
    errors = []
    for sp in got['/uav/setpoint']:
        if sp.mode in (1, 3):
            p = truth[min(int(np.searchsorted(t_truth, _stamp(sp))), len(truth) - 1)].position
            errors.append(math.hypot(p.x - sp.position.x, p.y - sp.position.y))
    assert len(errors) > 500
    assert math.sqrt(float(np.mean(np.square(errors)))) < 0.3
