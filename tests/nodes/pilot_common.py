"""What the test pilots (controller_pilot.py, rc_pilot.py) read from the live graph."""

from __future__ import annotations

import math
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
