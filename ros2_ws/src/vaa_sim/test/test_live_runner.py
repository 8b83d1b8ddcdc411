"""The live simulator's physics thread and exit report, without ROS (outputs and log faked)."""

from __future__ import annotations

import json
import time

import pytest

from vaa_sim import scenario as scenarios
from vaa_sim.live import LiveSim
from vaa_sim.live_runner import PhysicsThread, write_report

HOVER_N = 1.0 * 9.81 / 4     # [N] per motor, about the hover of the default vehicle


def live(lockstep: bool = True, timeout: float = 0.5, rtf: float = 10.0) -> LiveSim:
    return LiveSim(scenarios.load('hover'), 0, real_time_factor=rtf, actuator_timeout=0.5,
                   lockstep=lockstep, lockstep_timeout=timeout, clock_rate=50.0,
                   wall=time.monotonic())


class Controller:
    """The outputs: counts IMU periods and, for the first ``answers``, answers each at once."""

    def __init__(self, core: LiveSim, answers: int = 10**9) -> None:
        self.core, self.answers = core, answers
        self.imu = self.statuses = 0

    def publish(self, out):
        if out.imu is None:
            return None
        stamp = self.core.stamp_ns()
        self.core.imu_published(stamp, time.monotonic())
        self.imu += 1
        if self.imu <= self.answers:
            self.core.command([HOVER_N] * 4, False, stamp, time.monotonic())
        return stamp

    def status(self, stamp_ns):
        self.statuses += 1


class Log:
    def __init__(self):
        self.lines = []

    def info(self, message, **kwargs):
        self.lines.append(message)

    def warning(self, message, **kwargs):
        self.lines.append(message)


def run_until(thread: PhysicsThread, done, limit_s: float = 20.0) -> None:
    thread.start()
    deadline = time.monotonic() + limit_s
    while not done() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert thread.stop()


def test_in_lockstep_every_answered_imu_period_is_stepped_with_no_timeout():
    core = live()
    outputs = Controller(core)
    thread = PhysicsThread(core, outputs, lambda: True, Log())
    run_until(thread, lambda: core.sim.t >= 1.0)
    stats = core.periods.stats
    assert core.waits_for_command and stats.lockstep_timeouts == 0
    assert core.imu_count == outputs.imu >= 200 * 1.0
    assert outputs.statuses >= 2                          # every 0.5 s of simulated time


def test_a_controller_that_stops_answering_times_out_three_periods_then_lockstep_disengages():
    core = live(timeout=0.01)
    log = Log()
    thread = PhysicsThread(core, Controller(core, answers=20), lambda: True, log)
    run_until(thread, lambda: not core.periods.engaged and core.imu_count > 30)
    timeouts = [line for line in log.lines if line.startswith('lockstep timeout at ')]
    assert len(timeouts) == core.periods.stats.lockstep_timeouts == 3
    assert log.lines[-1].startswith('lockstep disengaged: 3 timeouts in a row')


def test_the_thread_stops_when_the_context_is_no_longer_ok():
    core = live(lockstep=False, rtf=5.0)
    ok = [True]
    thread = PhysicsThread(core, Controller(core), lambda: ok[0], Log())
    thread.start()
    while core.imu_count < 10:
        time.sleep(0.01)
    ok[0] = False
    deadline = time.monotonic() + 10.0
    while thread.alive and time.monotonic() < deadline:   # ends by itself, without stop()
        time.sleep(0.01)
    assert not thread.alive
    t_stopped = core.sim.t
    time.sleep(0.05)
    assert core.sim.t == t_stopped and thread.stop()


class Broken(Controller):
    def publish(self, out):
        raise RuntimeError('context is invalid')


def test_a_publish_error_is_quiet_once_the_context_is_down_and_raised_while_it_is_ok():
    core = live(lockstep=False)
    PhysicsThread(core, Broken(core), lambda: False, Log()).run()   # stopping: no traceback
    with pytest.raises(RuntimeError, match='context is invalid'):
        PhysicsThread(core, Broken(core), lambda: True, Log()).run()


def test_the_report_prints_two_lines_and_writes_the_summary_as_json(tmp_path, capsys):
    core = live()
    summary = core.summary(time.monotonic())
    path = tmp_path / 'stats.json'
    write_report(summary, str(path))
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and lines[0].startswith('sim: lockstep: ')
    assert json.loads(path.read_text())['scenario'] == 'hover'
    write_report(summary, str(tmp_path / 'no' / 'such' / 'dir.json'))
    assert 'cannot write stats_file' in capsys.readouterr().err
