"""The one ``main()`` of every node (vaa_common.ros_node.run_node), run in real processes."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

PROBE = Path(__file__).resolve().parent / 'nodes' / 'run_node_probe.py'


def start(env, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(PROBE), *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def wait_spinning(proc: subprocess.Popen) -> str:
    """The node's ``spinning, N objects frozen`` line."""
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert line.startswith('spinning'), proc.stderr.read() if proc.stderr else line
    return line


def interrupt_when_spinning(proc: subprocess.Popen) -> float:
    """SIGINT once the node says it spins; returns when it was sent (monotonic s)."""
    wait_spinning(proc)
    proc.send_signal(signal.SIGINT)
    return time.monotonic()


def test_sigint_stops_a_spinning_node_with_exit_code_0(ros_env):
    proc = start(ros_env)
    interrupt_when_spinning(proc)
    assert proc.wait(timeout=20) == 0
    assert 'Traceback' not in proc.stderr.read()


def test_a_spinning_node_has_its_startup_objects_frozen_out_of_the_garbage_collector(ros_env):
    proc = start(ros_env)
    line = wait_spinning(proc)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 0
    frozen = int(line.split()[1])
    assert frozen > 10_000, line                   # rclpy, numpy and the node, not a few


def test_a_teardown_that_hangs_is_ended_by_the_watchdog_with_code_1_and_the_stack(ros_env):
    proc = start(ros_env, '--hang-in-teardown', '60')
    sent = interrupt_when_spinning(proc)
    assert proc.wait(timeout=20) == 1
    took = time.monotonic() - sent
    err = proc.stderr.read()
    assert 'Timeout' in err and 'in destroy_node' in err, err
    assert 1.0 <= took < 20.0                     # the watchdog, not the 60 s sleep


def test_a_parameter_error_while_building_exits_2_with_one_fatal_line(ros_env):
    proc = start(ros_env, '--bad-parameter')
    assert proc.wait(timeout=20) == 2
    err = proc.stderr.read()
    assert 'bad parameter' in err and 'rate must be positive' in err
    assert 'Traceback' not in err
