"""The main job end to end: `scripts/start.sh --headless --scenario figure8 --record DIR`.

Seven real nodes in four processes (graphs/sim.yaml runs the four vehicle
nodes in one process group) plus the bag recorder, started by scripts/launch.py;
the ground-station FSM reads flights/figure8.txt (take off, hover, one
figure-eight, land, quit). The recorded bag is then read back with the
independent `rosbags` library (every message decoded) and scored against the
simulator's truth: the FSM states, the controller's modes, the live
figure-eight tracking and the estimator's attitude error. The flight fails past
30 deg of true tilt (tests/flight_safety.py, from /sim/truth in the bag). The
flight runs in lockstep simulated time, slower than the wall clock on a busy
machine: rates are measured from header stamps (simulated time), never from
the recorder's receive times (wall time).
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
FIGURE8 = 7


@pytest.fixture(scope='module')
def flight(tmp_path_factory, module_ros_env) -> tuple[subprocess.CompletedProcess, Path]:
    env = module_ros_env
    bag = tmp_path_factory.mktemp('start') / 'flight'
    # up to 3x real time in lockstep (tests/flight_safety.py): the same flight in simulated
    # time, so everything below compares header stamps, never the bag's wall-clock times
    params = params_file(bag.parent, bag.parent / 'sim_stats.json',
                         {'sim': {'real_time_factor': TEST_REAL_TIME_FACTOR}})
    result = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'start.sh'), '--headless', '--scenario', 'figure8',
         # --duration is wall time: it only bounds a hang (the FSM quits after landing,
         # about 40 s of simulated time)
         '--duration', '240', '--record', str(bag), '--params', str(params)],
        env=env, capture_output=True, text=True, timeout=600, check=False)   # bounds a hang
    return result, bag


def _messages(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """Topic -> (header stamp [ns] in simulated time, or the bag time without a header, msg)."""
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            header = getattr(msg, 'header', None)
            if header is not None:
                t = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
            out.setdefault(conn.topic, []).append((t, msg))
    return out


@pytest.fixture(scope='module')
def recorded(flight) -> dict[str, list[tuple[int, object]]]:
    return _messages(flight[1])


def test_the_headless_figure8_flight_exits_0_after_a_clean_landing(flight):
    result, bag = flight
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'landed: quitting' in result.stdout
    assert (bag / 'metadata.yaml').is_file()


def test_the_flight_never_tilted_past_30_degrees(flight):
    assert_bag_upright(flight[1])


def test_every_message_of_the_bag_decodes_with_rosbags_and_the_graph_topics_are_there(recorded):
    for topic in ('/uav/imu', '/uav/mag', '/gs/mocap/pose', '/uav/mocap/pose',
                  '/uav/estimator/state', '/uav/actuators', '/uav/control/status',
                  '/gs/setpoint', '/uav/setpoint', '/gs/fsm/state', '/sim/truth',
                  '/gs/estimator/state', '/gs/control/status'):   # the radio's telemetry
        assert recorded.get(topic), f'{topic} missing from the bag'
    # header stamps: simulated time (the bag's receive times are wall time)
    imu = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in recorded['/uav/imu']]
    rate = (len(imu) - 1) / (imu[-1] - imu[0])
    assert 190.0 < rate < 210.0


def test_every_recorded_topic_is_in_the_graph_topic_list_that_namespace_remaps(recorded):
    import yaml
    listed = set(yaml.safe_load((REPO / 'graphs' / 'sim.yaml').read_text())['topics'])
    shared = {'/rosout', '/parameter_events', '/clock'}
    assert set(recorded) - shared <= listed, set(recorded) - shared - listed


def test_the_fsm_went_through_takeoff_hover_figure8_hover_land_idle(recorded):
    states = []
    for _, msg in recorded['/gs/fsm/state']:
        if not states or states[-1] != msg.state:
            states.append(int(msg.state))
    # The first 0 is in the bag only if the recorder discovered /gs/fsm/state before
    # the script's `1` (the FSM publishes 0 once at start, latched depth 1): the launcher
    # waits for the recorder, but DDS discovery of the FSM still takes a moment, and
    # with the graph already up the FSM may be ready and taking off within it.
    if states[:1] == [0]:
        states = states[1:]
    assert states == [1, 2, 7, 2, 3, 0]


def test_the_vehicle_ended_landed_and_disarmed(recorded):
    last = recorded['/uav/control/status'][-1][1]
    assert not last.armed
    truth = recorded['/sim/truth']
    assert max(-m.position.z for _, m in truth) > 0.8          # it flew at about 1 m
    assert abs(truth[-1][1].position.z) < 0.02                 # and is back on the ground


def test_the_live_figure8_is_tracked_within_15_cm(recorded):
    fsm = recorded['/gs/fsm/state']
    in_f8 = [t for t, m in fsm if m.state == FIGURE8]
    start, end = min(in_f8), max(in_f8)
    sp = [(t, m) for t, m in recorded['/uav/setpoint'] if start <= t <= end]
    truth = recorded['/sim/truth']
    t_truth = np.array([t for t, _ in truth], dtype=float)
    p_truth = np.array([(m.position.x, m.position.y, m.position.z) for _, m in truth])
    errors = []
    for t, m in sp:
        i = min(int(np.searchsorted(t_truth, t)), len(t_truth) - 1)
        errors.append(np.array((m.position.x, m.position.y, m.position.z)) - p_truth[i])
    errors = np.array(errors)
    assert len(errors) > 200                                    # about 12 s at 20-50 Hz
    span = np.ptp([m.position.x for _, m in sp])
    assert span > 2.0                                           # the 2.4 m figure was flown
    rms = math.sqrt(float(np.mean(np.sum(errors ** 2, axis=1))))
    assert rms < 0.15


STATUS_OK = 2        # vaa_msgs/EstimatorState: aided by the Vicon/GPS velocity


def _first_ok_ns(recorded) -> int:
    return next(t for t, m in recorded['/uav/estimator/state'] if m.status == STATUS_OK)


def test_the_live_attitude_estimate_is_within_a_degree_of_truth_once_it_reports_ok(recorded):
    """Scored from the first STATUS_OK on, where truth brackets the estimate.

    Before that the estimator may run on the magnetometer alone (DEGRADED), if
    it aligned before the first mocap sample reached it; the simulator's
    uncalibrated hard iron then puts its heading about 5 deg off until that
    sample turns it (docs/ESTIMATOR.md). That is the magnetometer's accuracy,
    flagged as such, not the aided estimate's.
    """
    est = recorded['/uav/estimator/state']
    truth = recorded['/sim/truth']
    t_truth = np.array([t for t, _ in truth], dtype=float)
    first_ok = _first_ok_ns(recorded)
    errs = []
    for t, m in est:
        if t < first_ok or not t_truth[0] <= t <= t_truth[-1]:
            continue
        i = min(int(np.searchsorted(t_truth, t)), len(t_truth) - 1)
        q, r = m.attitude, truth[i][1].attitude
        dot = abs(q.w * r.w + q.x * r.x + q.y * r.y + q.z * r.z)
        errs.append(math.degrees(2.0 * math.acos(min(1.0, dot))))
    assert len(errs) > 1000
    assert math.sqrt(float(np.mean(np.square(errs)))) < 1.0


def test_ros2_bag_play_of_the_flight_feeds_a_running_estimator(flight, ros_env):
    import sys

    from processes import start_node, stop

    _, bag = flight
    nodes = [start_node('vaa_estimator.mc_quat_pos_control_node', ros_env),
             start_node('vaa_estimator.av_estimator_node', ros_env)]
    try:
        # the first 12 s of the flight: the estimator aligns on them (the rest adds nothing)
        play = subprocess.Popen(['ros2', 'bag', 'play', str(bag), '--topics', '/uav/imu',
                                 '/uav/mag', '/uav/mocap/pose', '--playback-duration', '12'],
                                env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # the first estimate aided by the bag's motion capture (through mc_quat_pos_control):
        # status 2, STATUS_OK; the estimator runs unaided (3) until that velocity arrives
        echo = subprocess.run(
            [sys.executable, '-m', 'vaa_ros2cli', 'topic', 'echo',
             '/uav/estimator/state', '--field', 'status', '--filter', 'm == 2',
             '--timeout', '30', '--once', '--qos-reliability', 'reliable'],
            env=ros_env, capture_output=True, text=True, timeout=60, check=False)
        out, err = play.communicate(timeout=90)
        assert play.returncode == 0, err
        assert echo.returncode == 0, f'no aided estimate while the bag played: {echo.stderr}'
        assert echo.stdout.split('---')[0].strip() == '2'
    finally:
        for node in nodes:
            stop(node)
        for node in nodes:
            assert node.returncode == 0, node.stderr.read() if node.stderr else ''


def test_a_headless_flight_that_hits_the_ground_exits_non_zero_saying_why(tmp_path, ros_env):
    """The referee: motors stopped (99) at the hover height, a fall of about 1 m.

    The touchdown at about 4.5 m/s is a ground contact outside a landing; the
    simulator says so in one line and start.sh exits 1 although every node
    stopped cleanly and the FSM script ran to its end.
    """
    script = tmp_path / 'drop.txt'
    script.write_text('wait ready\n1\nwait 2 60\n99\nsleep 3\nq\n', encoding='utf-8')
    env = ros_env
    # in lockstep the fall is the same at up to 3x real time (tests/flight_safety.py)
    params = params_file(tmp_path, tmp_path / 'sim_stats.json',
                         {'sim': {'real_time_factor': TEST_REAL_TIME_FACTOR}})
    result = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'start.sh'), '--headless', '--no-status', '--script',
         str(script), '--params', str(params), '--duration', '240'],
        env=env, capture_output=True, text=True, timeout=600, check=False)   # bounds a hang
    text = result.stdout + result.stderr
    # the sim's own line (the launcher may repeat it among a failed node's last lines)
    verdict = [line for line in text.splitlines()
               if 'sim: referee:' in line and not line.startswith('[launch]')]
    assert len(verdict) == 1, text[-3000:]
    assert 'UNSAFE flight' in verdict[0] and 'ground contact(s) outside a landing' in verdict[0]
    assert result.returncode == 1, text[-3000:]


def test_a_free_running_headless_figure8_flies_safely_with_the_simulator_in_the_vehicle_process(
        tmp_path, ros_env):
    """`--realtime`: no lockstep, every node on the wall clock, the same process groups.

    Judged by the simulator's own figures (its stats file: mode, truth's worst
    tilt, tracking), not by the exit code alone.
    """
    import json

    stats = tmp_path / 'stats.json'
    params = tmp_path / 'params.yaml'
    params.write_text(f'sim:\n  ros__parameters:\n    stats_file: {stats}\n', encoding='utf-8')
    env = ros_env
    result = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'start.sh'), '--headless', '--no-status', '--scenario',
         'figure8', '--realtime', '--params', str(params), '--duration', '240'],
        env=env, capture_output=True, text=True, timeout=600, check=False)   # bounds a hang
    text = result.stdout + result.stderr
    assert result.returncode == 0, text[-3000:]
    figures = json.loads(stats.read_text(encoding='utf-8'))
    assert figures['worst_tilt_deg'] < 30.0, figures['verdict']
    assert figures['mode'] == 'realtime' and not figures['unsafe']
    assert figures['tracking_rms_m'] < 0.15
    assert 0.9 < figures['real_time_factor'] < 1.1          # paced by the wall clock
    assert '[launch]             vehicle: started' in text
    assert 'sim: started' not in text                        # not in a process of its own


def test_vaa_plot_and_vaa_report_of_the_live_recording(flight, tmp_path):
    """The live bag has every topic the figures need; the page renders in Chromium."""
    import sys

    from browser import check_report

    bag = flight[1]
    plots = subprocess.run([sys.executable, '-m', 'vaa_tools.cli', 'plot', str(bag), '-o',
                            str(tmp_path / 'plots')], capture_output=True, text=True,
                           timeout=300, check=False)
    assert plots.returncode == 0, plots.stderr
    assert ' skipped: ' not in plots.stdout, plots.stdout
    assert len(list((tmp_path / 'plots').glob('*.png'))) == 10
    report = subprocess.run([sys.executable, '-m', 'vaa_tools.cli', 'report', str(bag), '-o',
                             str(tmp_path / 'rep')], capture_output=True, text=True,
                            timeout=300, check=False)
    assert report.returncode == 0, report.stderr
    seen = check_report(tmp_path / 'rep' / 'index.html', 'report_live_figure8')
    assert seen['requests'] == []
    assert len(seen['images']) == 10
    assert all(complete and width > 0 for complete, width, _ in seen['images'])
