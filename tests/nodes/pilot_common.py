"""What the test pilots (controller_pilot.py, rc_pilot.py) read from the live graph."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from vaa_msgs.msg import ControllerStatus


def tilt_deg(q) -> float:
    """Angle [deg] between the body z axis and the vertical, from a geometry_msgs Quaternion."""
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (q.x * q.x + q.y * q.y)))))


def status_tracker(seen: dict) -> Callable[[ControllerStatus], None]:
    """Callback keeping ``seen['status']`` (each new [mode, failsafe]) and ``seen['armed']``."""
    seen.setdefault('status', [])

    def on_status(msg: ControllerStatus) -> None:
        key = [int(msg.mode), int(msg.failsafe)]
        if not seen['status'] or seen['status'][-1] != key:
            seen['status'].append(key)
        seen['armed'] = bool(msg.armed)
    return on_status


def wait_until(done: Callable[[], bool], wall_limit: float, what: str,
               every: Callable[[], None] | None = None, period: float = 0.02) -> None:
    """Call ``every`` each ``period`` s until ``done()``; exit 1 naming ``what`` if too late.

    The wall limit only bounds a hang: on a busy machine the lockstep graph is
    slow, so it is generous, and a pilot that gives up says why instead of
    flying on without what it waited for.
    """
    deadline = time.monotonic() + wall_limit
    while not done():
        if time.monotonic() > deadline:
            raise SystemExit(f'pilot: no {what} within {wall_limit:g} s of wall time')
        if every is not None:
            every()
        time.sleep(period)


class SimTime:
    """Simulated time, from the header stamps of /sim/truth (the live sim is the clock).

    The live graph runs in lockstep: on a busy machine simulated time runs
    slower than the wall clock, so the pilots count their phases in simulated
    seconds; the wall clock only bounds a hang.
    """

    def __init__(self) -> None:
        """No truth yet."""
        self.now: float | None = None

    def update(self, msg) -> None:
        """Keep the stamp [s] of a /sim/truth message."""
        self.now = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def during(self, seconds: float, period: float = 0.05, wall_limit: float | None = None):
        """Yield the elapsed simulated time every ``period`` s of wall time for ``seconds``.

        Raises TimeoutError when ``seconds`` of simulated time have not passed within
        ``wall_limit`` s of wall time (default: 10 x ``seconds`` + 30 s; the sim is stuck).
        """
        limit = 10.0 * seconds + 30.0 if wall_limit is None else wall_limit
        deadline = time.monotonic() + limit
        while self.now is None:
            if time.monotonic() > deadline:
                raise TimeoutError('no /sim/truth: no simulated time')
            time.sleep(0.01)
        start = self.now
        while self.now - start < seconds:
            if time.monotonic() > deadline:
                raise TimeoutError(f'{seconds:g} s of simulated time did not pass in {limit:g} s '
                                   f'of wall time (only {self.now - start:.2f} s)')
            yield self.now - start
            time.sleep(period)
