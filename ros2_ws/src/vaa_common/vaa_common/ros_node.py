"""One ``main()`` for every node: init, build, spin, clean shutdown, exit codes."""

from __future__ import annotations

import faulthandler
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

SHUTDOWN_GRACE = 0.5  # [s]
TEARDOWN_TIMEOUT = 4.0  # [s] for destroying the node and shutting rclpy down


def _still_running() -> bool:
    """Whether the context is still ok after the grace time (False: we are shutting down)."""
    if not rclpy.ok():
        return False
    time.sleep(SHUTDOWN_GRACE)
    return rclpy.ok()


@contextmanager
def teardown_watchdog(timeout: float | None = None) -> Iterator[None]:
    """Exit with code 1, printing every thread's stack, if the block takes over ``timeout`` s.

    For destroying nodes and shutting rclpy down: Fast DDS 2.14 can deadlock
    there while holding the GIL (docs/LAUNCH.md, "Why one at a time"), so no
    Python code runs, signal handlers included; ``faulthandler``'s watchdog
    is a C thread and still does. ``timeout`` defaults to
    ``TEARDOWN_TIMEOUT``, read when the block starts.
    """
    faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT if timeout is None else timeout,
                                      exit=True)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


def run_node(factory: Callable[[], Node], name: str, args=None,
             config_errors: tuple[type[BaseException], ...] = ()) -> None:
    """Build the node with ``factory`` and spin it until SIGINT or an external shutdown.

    A parameter error (rclpy's ParameterException or one of ``config_errors``)
    while building is logged once as fatal and exits with code 2; the node
    is always destroyed and the context shut down. SIGINT can shut the
    context down while the node is being built or inside a callback, and
    rclpy then raises whatever the interrupted call raises ("context is
    invalid", a conversion error...): once the context is no longer ok, such
    an exception is a clean stop (exit 0), not a crash. rclpy shuts the
    context down from its own signal thread, a moment after the signal, so
    an exception while the context still looks ok is re-checked after
    ``SHUTDOWN_GRACE`` s before it counts as a crash.

    Destroying the node and shutting down run under :func:`teardown_watchdog`.
    """
    rclpy.init(args=args)
    try:
        node = factory()
    except (ParameterException, *config_errors) as error:
        rclpy.logging.get_logger(name).fatal(f'bad parameter: {error}')
        rclpy.try_shutdown()
        raise SystemExit(2) from None
    except BaseException as error:
        interrupted = isinstance(error, KeyboardInterrupt) or not _still_running()
        rclpy.try_shutdown()
        if interrupted:
            return
        raise
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if _still_running():
            raise
    finally:
        with teardown_watchdog():
            try:
                node.destroy_node()
            except Exception:
                if rclpy.ok():
                    raise
            finally:
                rclpy.try_shutdown()
