"""Starting and stopping real node processes in the wiring tests."""

from __future__ import annotations

import signal
import subprocess
import sys


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGINT (what Ctrl-C sends), then SIGKILL if it is still running after ``timeout`` s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def start_node(module: str, env: dict[str, str], *params: str) -> subprocess.Popen:
    """``python -m module --ros-args -p name:=value ...``; stderr kept for failure messages."""
    args = [sys.executable, '-m', module, '--ros-args']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
