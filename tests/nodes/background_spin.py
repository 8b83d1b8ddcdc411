"""Spin a test node in a background thread (a spin_once loop cannot keep up with 200 Hz)."""

from __future__ import annotations

import threading
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from vaa_common.ros_node import teardown_watchdog


def spin_in_background(node: Node) -> Callable[[], None]:
    """Start spinning ``node``; return a function that shuts rclpy down and joins the thread."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin() -> None:
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()

    def stop() -> None:
        rclpy.try_shutdown()          # makes executor.spin() return
        thread.join(timeout=5.0)
        with teardown_watchdog():
            node.destroy_node()

    return stop
