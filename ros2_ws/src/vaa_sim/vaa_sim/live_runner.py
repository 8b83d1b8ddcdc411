"""The live simulator's physics thread and its exit report (no ROS: hooks passed in).

:class:`PhysicsThread` steps a :class:`vaa_sim.live.LiveSim` in a thread of its
own, on the simulation's exact schedule (200 Hz IMU = 200 samples per
simulated second), and hands every step to the node's outputs the moment the
simulation reaches it. In lockstep it waits after each IMU period for that
period's actuator command (:meth:`PhysicsThread.answer` wakes it), at most the
lockstep timeout; free-running it follows the wall clock. The node passes in
what needs ROS: the outputs (:class:`Outputs`), whether the context is still
``ok`` and a :class:`Log`. :func:`write_report` prints the verdict and timing
lines at exit and writes the ``stats_file``.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from vaa_sim.live import LiveSim, report_lines
from vaa_sim.simulation import StepOutput

STOP_TIMEOUT_S = 2.0     # [s] the physics thread is given to stop
ANSWER_POLL_S = 0.05     # [s] longest single wait for a command (a stop is noticed by then)


class Outputs(Protocol):
    """What the thread publishes through (``vaa_sim.ros_outputs.SimOutputs``)."""

    def publish(self, out: StepOutput) -> int | None:
        """Publish a step's samples; the IMU stamp [ns] when an IMU period ended."""

    def status(self, stamp_ns: int) -> None:
        """Publish /sim/status stamped ``stamp_ns``."""


class Log(Protocol):
    """rclpy's logger: ``info``/``warning`` with ``throttle_duration_sec``."""

    def info(self, message: str, **kwargs: Any) -> Any:
        """Log at info level."""

    def warning(self, message: str, **kwargs: Any) -> Any:
        """Log at warning level."""


class PhysicsThread:
    """Steps ``core`` in a daemon thread until :meth:`stop` (or ``ok()`` turns false)."""

    def __init__(self, core: LiveSim, outputs: Outputs, ok: Callable[[], bool],
                 log: Log) -> None:
        """Ready to :meth:`start`; ``ok()`` is False once the ROS context has shut down."""
        self.core, self.outputs, self.ok, self.log = core, outputs, ok, log
        self._answer = threading.Event()
        self._running = True
        self._thread = threading.Thread(target=self.run, name='sim-physics', daemon=True)

    def start(self) -> None:
        """Start stepping."""
        self._thread.start()

    @property
    def alive(self) -> bool:
        """Whether the thread is still stepping."""
        return self._thread.is_alive()

    def answer(self) -> None:
        """A command arrived: wake a lockstep wait at once."""
        self._answer.set()

    def stop(self) -> bool:
        """Stop the thread; True when it stopped within ``STOP_TIMEOUT_S``."""
        self._running = False
        self._answer.set()
        if self._thread.is_alive():
            self._thread.join(timeout=STOP_TIMEOUT_S)
        return not self._thread.is_alive()

    def run(self) -> None:
        """The thread: step the simulation, in lockstep or paced by the wall clock.

        SIGINT shuts the context down from rclpy's signal thread while this
        thread may be publishing; the publish then raises ("context is
        invalid"), which ends the thread quietly instead of printing a
        traceback. The same error with the context still ok is a real fault.
        """
        try:
            self._loop()
        except Exception:
            if self._running and self.ok():
                raise

    def _loop(self) -> None:
        core, outputs = self.core, self.outputs
        core.start(time.time_ns(), time.monotonic())
        # ok() takes a lock: asked once per IMU period, not per 1 kHz step (it was
        # 6 % of the vehicle process's samples); stop() clears _running at once.
        while self._running:
            pause = core.pace(time.monotonic())
            if pause > 0.0:
                time.sleep(pause)
                continue
            if core.slipped_first:
                self.log.warning('physics cannot keep up with real time; slipping')
                core.slipped_first = False
            stamp_ns = outputs.publish(core.step())
            if stamp_ns is not None:              # an IMU period ended
                core.period_done()
                if not self.ok():
                    break
                if core.status_due():
                    outputs.status(stamp_ns)
                if core.waits_for_command:
                    self._wait_for_command(stamp_ns)

    def _wait_for_command(self, stamp_ns: int) -> None:
        """Lockstep: block until the command for ``stamp_ns`` arrives or the timeout expires."""
        core = self.core
        timeout = core.periods.timeout
        deadline = time.monotonic() + timeout
        while self._running and self.ok():
            self._answer.clear()
            if core.answered(stamp_ns):
                return
            left = deadline - time.monotonic()
            if left <= 0.0:
                break
            self._answer.wait(min(left, ANSWER_POLL_S))     # wakes at once on a command
        if not self._running or not self.ok():
            return                             # stopping: no period is missed
        disengaged = core.timed_out()
        self.log.warning(
            f'lockstep timeout at {core.sim.t:.3f} s: no actuator command within {timeout:g} s; '
            f'period advanced with the previous command '
            f'({core.periods.stats.lockstep_timeouts} so far)', throttle_duration_sec=1.0)
        if disengaged:
            self.log.warning(
                f'lockstep disengaged: {core.periods.disengage_after} timeouts in a row (is '
                'the controller running?); free-running until a command comes again')


def write_report(summary: dict[str, Any], stats_file: str) -> None:
    """The verdict and the timing on stderr, one line each; the summary as JSON to ``stats_file``.

    Printed, not logged: at exit the context is usually shut down already, and
    rclpy would complain about /rosout for each line. A stats file that cannot
    be written is said, not raised (the flight's exit code still counts).
    """
    for line in report_lines(summary):
        print(line, file=sys.stderr, flush=True)
    if not stats_file:
        return
    try:
        with open(stats_file, 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=2, allow_nan=True)
            f.write('\n')
    except OSError as error:
        print(f'sim: cannot write stats_file {stats_file}: {error}', file=sys.stderr, flush=True)
