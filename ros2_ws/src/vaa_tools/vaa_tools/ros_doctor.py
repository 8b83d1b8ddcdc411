"""``vaa doctor``: environment checks, each a small function returning a Check."""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from typing import NamedTuple, TextIO


class Check(NamedTuple):
    """Outcome of one environment check."""

    name: str
    ok: bool
    detail: str


def check_python() -> Check:
    """The ROS 2 Jazzy wheels are built for CPython 3.11 (a system ROS may use 3.12)."""
    version = '.'.join(str(v) for v in sys.version_info[:3])
    return Check('python', sys.version_info[:2] >= (3, 11), f'{version} at {sys.executable}')


def check_import(module: str) -> Check:
    """A module can be imported; detail names where it came from."""
    try:
        mod = importlib.import_module(module)
    except Exception as exc:  # noqa: BLE001 - any import failure is the finding
        return Check(module, False, f'{type(exc).__name__}: {exc}')
    return Check(module, True, str(getattr(mod, '__file__', '') or 'built-in'))


def check_ros_context() -> Check:
    """Create and destroy a ROS context and node (loads the RMW implementation)."""
    try:
        import rclpy
        from rclpy.utilities import get_rmw_implementation_identifier

        context = rclpy.Context()
        rclpy.init(context=context, args=[])
        try:
            node = rclpy.create_node('vaa_doctor', context=context)
            node.destroy_node()
            rmw = get_rmw_implementation_identifier()
        finally:
            rclpy.shutdown(context=context)
    except Exception as exc:  # noqa: BLE001 - any failure is the finding
        return Check('ros context', False, f'{type(exc).__name__}: {exc}')
    domain = os.environ.get('ROS_DOMAIN_ID', '0 (default)')
    return Check('ros context', True, f'rmw {rmw}, ROS_DOMAIN_ID {domain}')


CHECKS: tuple[Callable[[], Check], ...] = (
    check_python,
    lambda: check_import('numpy'),
    lambda: check_import('rclpy'),
    lambda: check_import('vaa_msgs.msg'),
    check_ros_context,
)


def run(out: TextIO) -> int:
    """Run every check, print one line each, return 0 if all passed else 1."""
    failed = 0
    for check in CHECKS:
        result = check()
        failed += not result.ok
        out.write(f"{'ok  ' if result.ok else 'FAIL'} {result.name}: {result.detail}\n")
    out.write('all checks passed\n' if not failed else f'{failed} check(s) failed\n')
    return 0 if not failed else 1
