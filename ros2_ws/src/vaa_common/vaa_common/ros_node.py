"""One ``main()`` for every node: init, build, spin, clean shutdown, exit codes."""

from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

SHUTDOWN_GRACE = 0.5  # [s]
TEARDOWN_TIMEOUT = 4.0  # [s] for destroying the node and shutting rclpy down
#: environment variable choosing the executor: ``events`` (default) or ``classic``
EXECUTOR_ENV = 'VAA_EXECUTOR'
EXECUTORS = ('events', 'classic')
#: [s] longest wait of one ``spin_once`` of the events executor (see :func:`spin`)
SPIN_SLICE = 0.5


def executor_kind() -> str:
    """The executor ``VAA_EXECUTOR`` asks for (``events`` when unset).

    Raises:
        ValueError: any other value (a typo must not silently fall back).
    """
    kind = os.environ.get(EXECUTOR_ENV, '').strip().lower() or 'events'
    if kind not in EXECUTORS:
        raise ValueError(f'{EXECUTOR_ENV}={kind!r}: expected one of {", ".join(EXECUTORS)}')
    return kind


def make_executor() -> Executor:
    """The executor of every node process: rclpy's EventsExecutor (``VAA_EXECUTOR=classic``: not).

    The EventsExecutor (rclpy.experimental, backported to Jazzy in rclpy 7.1.4)
    takes each ready entity from rcl's event callbacks instead of rebuilding a
    wait set per callback: measured on the 2-core build machine, a /clock
    subscription at 200 Hz costs 7.6 % of a core with it and 22 % with the
    ``SingleThreadedExecutor`` (``classic``); docs/LAUNCH.md, "Executors".
    """
    if executor_kind() == 'classic':
        return SingleThreadedExecutor()
    from rclpy.experimental.events_executor import EventsExecutor

    return EventsExecutor()


def spin(executor: Executor) -> None:
    """Spin until the context shuts down (SIGINT raises KeyboardInterrupt, as ``rclpy.spin``).

    The EventsExecutor of rclpy 7.1.6 holds the GIL inside its ``spin()``
    while it waits for events, so every other Python thread of the process
    (the simulator's physics thread, the FSM's terminal thread) and the
    SIGINT handler stop running: this is why a plain swap broke the graph.
    Its ``spin_once(timeout)`` releases the GIL while it waits, so the events
    executor is spun in slices of at most ``SPIN_SLICE`` s instead.

    Everything built before spinning (modules, nodes, parameters: tens of
    thousands of objects) is frozen out of the garbage collector first
    (``gc.freeze``): a full collection walked it all during the flight,
    stalling the process for 25-38 ms, 5-7 control periods (free-running
    figure-eight on the build machine: IMU -> actuator max 25-38 ms without,
    4.5-7.5 ms with; docs/LAUNCH.md, "Garbage collection").
    """
    gc.freeze()
    if isinstance(executor, SingleThreadedExecutor):
        executor.spin()
        return
    context = executor.context
    while context.ok():
        executor.spin_once(timeout_sec=SPIN_SLICE)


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
    # The SIGINT that stopped the node reaches Python's handler a moment after rclpy's
    # own handler has shut the context down: a KeyboardInterrupt raised in the middle of
    # the teardown would leave it half done (and the exit code lost). Ignore SIGINT
    # meanwhile; a stuck teardown still ends by the watchdog, SIGTERM or SIGKILL.
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
        if main:
            signal.signal(signal.SIGINT, previous)


def own_arguments(name: str, argv: list[str], strict: bool = False) -> tuple[bool, str | None]:
    """(print the usage, error) of the arguments before ``--ros-args`` of node ``name``.

    ``-h``/``--help`` there asks for the usage. Anything else there is an error
    when ``strict`` (parameters go after ``--ros-args``), ignored otherwise.
    """
    ros_index = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    own = argv[:ros_index]
    if any(a in ('-h', '--help') for a in own):
        return True, None
    if own and strict:
        return False, (f'{name}: unknown argument {own[0]!r} (see --help; parameters go '
                       'after --ros-args)')
    return False, None


def default_usage(factory: Callable[[], Node], name: str) -> str:
    """The ``--help`` of a node without its own: its module's docstring and how to see more."""
    module = sys.modules.get(getattr(factory, '__module__', ''))
    text = ((module.__doc__ if module is not None else None) or '').strip()
    return (f'{text}\n\nUsage: {name} [--ros-args -p NAME:=VALUE ... --params-file FILE]\n'
            f'While it runs, `ros2 param list /{name}` lists its parameters and '
            f'`ros2 param describe /{name} NAME` gives the meaning and range of one.')


def run_node(factory: Callable[[], Node], name: str, args=None,
             config_errors: tuple[type[BaseException], ...] = (), *,
             usage: Callable[[], str] | None = None, strict_args: bool = False) -> None:
    """Build the node with ``factory`` and spin it until SIGINT or an external shutdown.

    ``-h``/``--help`` before ``--ros-args`` prints ``usage()`` (by default
    :func:`default_usage`) and returns without starting ROS; with
    ``strict_args`` any other argument there exits with code 2.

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

    The node is spun by :func:`make_executor`'s executor (:func:`spin`).
    Destroying the node and shutting down run under :func:`teardown_watchdog`.
    A node that sets an integer ``exit_code`` attribute (the simulator, when
    its referee judged the flight unsafe) makes the process exit with it
    after a clean stop.
    """
    show_usage, error = own_arguments(name, list(sys.argv[1:] if args is None else args),
                                      strict_args)
    if show_usage:
        print(usage() if usage is not None else default_usage(factory, name))
        return
    if error:
        print(error, file=sys.stderr)
        raise SystemExit(2)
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
    executor = None
    try:
        executor = make_executor()
        executor.add_node(node)
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if _still_running():
            raise
    finally:
        with teardown_watchdog():
            try:
                if executor is not None:
                    executor.shutdown(timeout_sec=1.0)
                node.destroy_node()
            except Exception:
                if rclpy.ok():
                    raise
            finally:
                rclpy.try_shutdown()
    code = int(getattr(node, 'exit_code', 0) or 0)
    if code:
        raise SystemExit(code)
