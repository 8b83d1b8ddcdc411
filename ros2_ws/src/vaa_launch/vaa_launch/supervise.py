"""Running a plan: start, multiplex the output, supervise, restart and stop the processes.

The processes' output is multiplexed with a per-node prefix; a node that dies is
reported with its exit code and last lines and restarted if its policy says so,
otherwise the whole graph is stopped. Stopping sends SIGINT (what Ctrl-C sends),
then SIGTERM, then SIGKILL after timeouts, one node at a time, and leaves no process
behind: each child runs in its own process group and gets ``PR_SET_PDEATHSIG`` so it
dies even if the launcher is killed with SIGKILL. Tested by the tests that start real
processes (tests/test_launcher.py).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from vaa_launch.errors import EXIT_FAILURE, EXIT_OK
from vaa_launch.plan import Process

#: Lines of a node's output kept to report it when it dies.
TAIL_LINES = 10
_SI_KERNEL = 0x80          # siginfo si_code of a signal sent by the kernel (the terminal)
_PR_SET_PDEATHSIG = 1
_STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM, signal.SIGHUP})
_WAIT_SIGNALS = _STOP_SIGNALS | {signal.SIGCHLD}
_COLOURS = (36, 32, 33, 35, 34, 96, 92, 93, 95, 94, 91)



class Output:
    """Writes the children's lines with an aligned ``[name]`` prefix (coloured on request).

    Thread-safe: the reader threads of every child write through it.
    """

    def __init__(self, names: Sequence[str], colour: bool, out: IO[bytes] | None = None,
                 err: IO[bytes] | None = None) -> None:
        """Prepare the prefixes of ``names`` (and of ``launch``)."""
        self.out = out if out is not None else sys.stdout.buffer
        self.err = err if err is not None else sys.stderr.buffer
        width = max(len(n) for n in [*names, 'launch']) + 2
        self.prefixes: dict[str, str] = {}
        for i, name in enumerate(['launch', *names]):
            tag = f'[{name}]'
            padding = ' ' * (width - len(tag) + 1)
            if colour:
                code = '1' if name == 'launch' else str(_COLOURS[(i - 1) % len(_COLOURS)])
                tag = f'\x1b[{code}m{tag}\x1b[0m'
            self.prefixes[name] = tag + padding
        self.lock = threading.Lock()
        self.broken: set[int] = set()

    def _write(self, stream: IO[bytes], text: str) -> None:
        with self.lock:
            if id(stream) in self.broken:
                return
            try:
                stream.write(text.encode('utf-8', 'replace'))
                stream.flush()
            except (OSError, ValueError):       # closed pipe or terminal: stop writing there
                self.broken.add(id(stream))

    def node_line(self, name: str, text: str, stderr: bool = False) -> None:
        """One line of a child's stdout (or stderr), prefixed."""
        self._write(self.err if stderr else self.out, f'{self.prefixes[name]}{text}\n')

    def launch(self, text: str) -> None:
        """One message of the launcher itself (to stderr)."""
        self._write(self.err, f"{self.prefixes['launch']}{text}\n")


def describe_exit(returncode: int) -> str:
    """``exit code 3`` or ``killed by signal 9 (SIGKILL)``."""
    if returncode >= 0:
        return f'exit code {returncode}'
    try:
        name = signal.Signals(-returncode).name
    except ValueError:
        name = 'unknown'
    return f'killed by signal {-returncode} ({name})'


def _load_prctl() -> Callable[..., int] | None:
    if not sys.platform.startswith('linux'):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def _child_setup(parent: int, own_group: bool, prctl: Callable[..., int] | None,
                 nice: int = 0) -> Callable[[], None]:
    """Code run in the child between fork and exec."""
    def setup() -> None:
        if own_group:
            os.setpgid(0, 0)
        if nice:
            os.nice(nice)                   # lower priority needs no privilege
        signal.pthread_sigmask(signal.SIG_SETMASK, ())      # the launcher blocks some
        # A launcher started in the background by a non-interactive shell inherits
        # SIGINT ignored, and so would every node (Python then installs no
        # KeyboardInterrupt): the stop sequence relies on SIGINT, so restore it.
        for sig in _STOP_SIGNALS:
            signal.signal(sig, signal.SIG_DFL)
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
            if os.getppid() != parent:       # the launcher died before prctl took effect
                os._exit(1)
    return setup


class Child:
    """Run-time state of one process of the plan."""

    def __init__(self, proc: Process) -> None:
        """Nothing started yet."""
        self.proc = proc
        self.popen: subprocess.Popen | None = None
        self.state = 'pending'          # pending, running, backoff, done
        self.restarts = 0
        self.restart_at = 0.0
        self.started_at = 0.0
        self.returncode: int | None = None
        self.own_group = True
        self.sent: int | None = None     # the strongest signal sent while stopping
        self.deadline = 0.0
        self.failed = ''                # why this child makes the launcher exit 1
        self.tail: deque[str] = deque(maxlen=TAIL_LINES)
        self.readers: list[threading.Thread] = []
        self.ready = threading.Event()   # its output showed proc.ready_line


class Runner:
    """Starts a plan, watches it, and stops it; :meth:`run` returns the exit code."""

    def __init__(self, plan: Sequence[Process], output: Output, script: Path | None = None,
                 base_env: Mapping[str, str] | None = None) -> None:
        """Prepare one :class:`Child` per process; ``script`` feeds the console node's stdin."""
        self.children = [Child(p) for p in plan]
        self.output = output
        self.script = script
        self.base_env = dict(os.environ if base_env is None else base_env)
        self.prctl = _load_prctl()
        self.stop_signal: int | None = None
        self.from_terminal = False
        self.escalated = False          # a second stop signal: no more grace
        self.started = time.monotonic()

    # -- starting --------------------------------------------------------------------------

    def _env(self, proc: Process) -> dict[str, str]:
        env = dict(self.base_env)
        env.setdefault('PYTHONUNBUFFERED', '1')
        for key, value in proc.env.items():
            if value is None:
                env.pop(key, None)
            else:
                env[key] = value
        return env

    def _start(self, child: Child) -> bool:
        proc = child.proc
        stdin: Any = subprocess.DEVNULL
        stdout: Any = subprocess.PIPE
        script = None
        if proc.console:
            stdout = None
            stdin = None
        # A console node reading the terminal must be in the terminal's foreground
        # process group (the launcher's), or reading would stop it (SIGTTIN).
        child.own_group = not (proc.console and self.script is None and os.isatty(0))
        try:
            if proc.console and self.script is not None:
                script = stdin = open(self.script, 'rb')
            child.popen = subprocess.Popen(
                proc.argv, stdin=stdin, stdout=stdout, stderr=subprocess.PIPE,
                env=self._env(proc), close_fds=True,
                preexec_fn=_child_setup(os.getpid(), child.own_group, self.prctl,
                                        child.proc.nice))
        except (OSError, subprocess.SubprocessError) as error:
            child.state = 'done'
            child.failed = f'could not be started: {error}'
            self.output.launch(f'{proc.name}: cannot start {proc.argv[0]}: {error}')
            return False
        finally:
            if script is not None:
                script.close()
        child.state = 'running'
        child.started_at = time.monotonic()
        child.sent = None
        child.returncode = None
        child.tail = deque(maxlen=TAIL_LINES)
        child.readers = []
        child.ready = threading.Event()
        streams = [(child.popen.stderr, True)]
        if child.popen.stdout is not None:
            streams.insert(0, (child.popen.stdout, False))
        for stream, is_err in streams:
            thread = threading.Thread(target=self._pump, args=(child, stream, is_err),
                                      name=f'launch-{proc.name}', daemon=True)
            thread.start()
            child.readers.append(thread)
        run = f' (restart {child.restarts})' if child.restarts else ''
        self.output.launch(f'{proc.name}: started{run}, pid {child.popen.pid}')
        return True

    def _pump(self, child: Child, stream: IO[bytes], is_err: bool) -> None:
        tail, ready_line = child.tail, child.proc.ready_line
        try:
            for raw in iter(stream.readline, b''):
                text = raw.decode('utf-8', 'replace').rstrip('\r\n')
                tail.append(text)
                self.output.node_line(child.proc.name, text, is_err)
                if ready_line and ready_line in text:
                    child.ready.set()
        except (OSError, ValueError):
            pass
        finally:
            stream.close()

    # -- signals and exits -----------------------------------------------------------------

    def _signal(self, child: Child, sig: int) -> None:
        assert child.popen is not None
        child.sent = sig
        try:
            if child.own_group:
                os.killpg(child.popen.pid, sig)
            else:
                os.kill(child.popen.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def _ended(self, child: Child, returncode: int) -> None:
        """Bookkeeping of a process that exited: sweep its group, drain its output."""
        assert child.popen is not None
        child.returncode = returncode
        child.state = 'done'
        if child.own_group:       # whatever it left behind in its process group
            try:
                os.killpg(child.popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        for thread in child.readers:
            thread.join(timeout=2.0)

    def _report(self, child: Child, what: str) -> None:
        assert child.popen is not None
        ran = time.monotonic() - child.started_at
        lines = list(child.tail)
        tail = f'; its last {len(lines)} lines:' if lines else '; it printed nothing'
        self.output.launch(f'{child.proc.name} {what} (pid {child.popen.pid}, after '
                           f'{ran:.1f} s){tail}')
        for line in lines:
            self.output.launch(f'  | {line}')

    def _reap(self) -> str | None:
        """Handle children that exited while the graph runs; return why the graph must stop."""
        reason = None
        for child in self.children:
            if child.state != 'running' or child.popen is None:
                continue
            rc = child.popen.poll()
            if rc is None:
                continue
            self._ended(child, rc)
            name = child.proc.name
            if child.proc.recorder:
                self._report(child, f'(the bag recorder) stopped early: {describe_exit(rc)}')
                child.failed = f'stopped early: {describe_exit(rc)}'
                reason = reason or 'the recorder stopped'
                continue
            policy = child.proc.restart
            if rc != 0:
                self._report(child, f'died: {describe_exit(rc)}')
            if policy.wants_restart(rc, child.restarts):
                delay = policy.delay(child.restarts)
                limit = 'no limit' if policy.max_restarts < 0 else f'of {policy.max_restarts}'
                self.output.launch(f'{name}: restart {child.restarts + 1} ({limit}) in '
                                   f'{delay:.1f} s (restart policy {policy.policy})')
                child.state = 'backoff'
                child.restart_at = time.monotonic() + delay
                continue
            if rc == 0:
                self.output.launch(f'{name} finished: exit code 0; stopping the graph')
                reason = reason or f'{name} finished'
            else:
                used = (f' after {child.restarts} restarts' if child.restarts else '')
                child.failed = f'died: {describe_exit(rc)}{used}'
                self.output.launch(f'{name} is not restarted (restart policy {policy.policy}'
                                   f'{used}); stopping the graph')
                reason = reason or f'{name} died'
        return reason

    def _restart_due(self) -> str | None:
        now = time.monotonic()
        reason = None
        for child in self.children:
            if child.state == 'backoff' and now >= child.restart_at:
                child.restarts += 1
                if not self._start(child):
                    reason = reason or f'{child.proc.name} could not be restarted'
        return reason

    def _await_ready(self, child: Child) -> str | None:
        """Wait until ``child`` printed its ready line; return why the launch must stop."""
        proc = child.proc
        deadline = time.monotonic() + proc.ready_timeout
        while not child.ready.is_set():
            info = self._wait(0.05)
            if info is not None and info.si_signo in _STOP_SIGNALS:
                self.stop_signal = info.si_signo
                self.from_terminal = info.si_code == _SI_KERNEL
                return f'{signal.Signals(info.si_signo).name} received'
            reason = self._reap()
            if reason is not None:
                return reason
            if time.monotonic() >= deadline:
                child.failed = (f'did not print {proc.ready_line!r} within '
                                f'{proc.ready_timeout:g} s')
                self.output.launch(f'{proc.name}: {child.failed}; not starting the rest')
                return f'{proc.name} was not ready'
        self.output.launch(f'{proc.name}: ready after '
                           f'{time.monotonic() - child.started_at:.1f} s')
        return None

    def _wait(self, timeout: float) -> signal.struct_siginfo | None:
        return signal.sigtimedwait(_WAIT_SIGNALS, max(timeout, 0.001))

    # -- stopping --------------------------------------------------------------------------

    def _stop(self, children: list[Child]) -> None:
        """SIGINT ``children`` (their process groups), then SIGTERM, then SIGKILL, until gone."""
        now = time.monotonic()
        for child in children:
            if self.escalated:                   # a second stop signal: no SIGINT grace
                self.output.launch(f'{child.proc.name}: sending SIGTERM at once (escalated)')
                self._signal(child, signal.SIGTERM)
                child.deadline = now + child.proc.kill_timeout
            elif not child.own_group and self.from_terminal and self.stop_signal in (
                    signal.SIGINT, signal.SIGHUP):
                child.sent = self.stop_signal    # the terminal sent it to our group already
                child.deadline = now + child.proc.stop_timeout
            else:
                self._signal(child, signal.SIGINT)
                child.deadline = now + child.proc.stop_timeout
        while True:
            running = [c for c in children if c.state == 'running']
            if not running:
                return
            now = time.monotonic()
            info = self._wait(min(0.5, min(c.deadline for c in running) - now))
            if info is not None and info.si_signo in _STOP_SIGNALS:
                self.output.launch(f'{signal.Signals(info.si_signo).name} again: escalating')
                self.escalated = True
                for child in running:
                    child.deadline = 0.0
            for child in running:
                assert child.popen is not None
                rc = child.popen.poll()
                if rc is not None:
                    self._ended(child, rc)
                    self._judge_stop(child, rc)
                    continue
                if time.monotonic() < child.deadline:
                    continue
                name, waited = child.proc.name, child.proc.stop_timeout
                if child.sent in (signal.SIGINT, signal.SIGHUP):
                    sent = signal.Signals(child.sent).name
                    self.output.launch(f'{name} did not stop within {waited:g} s of {sent}: '
                                       f'sending SIGTERM')
                    self._signal(child, signal.SIGTERM)
                    child.deadline = time.monotonic() + child.proc.kill_timeout
                elif child.sent == signal.SIGTERM:
                    self.output.launch(f'{name} did not stop within {child.proc.kill_timeout:g}'
                                       f' s of SIGTERM: sending SIGKILL')
                    self._signal(child, signal.SIGKILL)
                    child.deadline = time.monotonic() + 5.0
                else:
                    self.output.launch(f'{name} (pid {child.popen.pid}) survives SIGKILL '
                                       f'(uninterruptible?); giving up on it')
                    child.state = 'done'
                    child.failed = 'survived SIGKILL'

    def _judge_stop(self, child: Child, rc: int) -> None:
        name = child.proc.name
        if child.sent in (signal.SIGINT, signal.SIGHUP) and rc in (0, -child.sent,
                                                                   128 + child.sent):
            return
        if child.sent in (signal.SIGTERM, signal.SIGKILL):
            child.failed = f'needed {signal.Signals(child.sent).name} to stop'
            self.output.launch(f'{name} stopped only after {signal.Signals(child.sent).name} '
                               f'({describe_exit(rc)})')
        else:
            child.failed = f'stopped with {describe_exit(rc)}'
            self._report(child, f'stopped with {describe_exit(rc)}')

    def _shutdown(self) -> None:
        """Stop the console node first, then the other nodes, the recorder last.

        The nodes are stopped one at a time, the last started first, each
        after the previous one has exited. Stopped together they tear their
        DDS participants down at the same moment, and Fast DDS 2.14 (the
        Jazzy wheels' RMW) can deadlock in ``DomainParticipant::set_listener``
        while destroying a participant that is processing another one's
        departure: the process then ignores SIGINT and SIGTERM and needs
        SIGKILL. That happened to 5 of 378 stops of the ground-station graph
        (docs/LAUNCH.md has the measurement).
        """
        for child in self.children:
            if child.state == 'backoff':
                child.state = 'done'
                if child.returncode:
                    child.failed = f'died: {describe_exit(child.returncode)}'
        console = [c for c in self.children if c.proc.console and c.state == 'running']
        nodes = [c for c in self.children if not c.proc.console and not c.proc.recorder
                 and c.state == 'running']
        recorder = [c for c in self.children if c.proc.recorder and c.state == 'running']
        if console:
            self._stop(console)
        waiting = list(reversed(nodes))
        while waiting:
            if self.escalated:                  # in a hurry: the rest together
                self._stop(waiting)
                break
            self._stop([waiting.pop(0)])
        if recorder:
            self._stop(recorder)

    # -- the whole run ---------------------------------------------------------------------

    def run(self, duration: float | None = None) -> int:
        """Start everything, wait for the end (``duration`` s, a signal or a death), stop all.

        Returns:
            0 when every process ended cleanly, 1 when one failed, 128 + N
            after signal N (SIGINT: 130) with every process ending cleanly.
        """
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _WAIT_SIGNALS)
        try:
            return self._run(duration)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)

    def _run(self, duration: float | None) -> int:
        self.started = time.monotonic()
        reason = None
        for child in self.children:
            if not self._start(child):
                reason = f'{child.proc.name} could not be started'
                break
            if child.proc.ready_line:
                reason = self._await_ready(child)
                if reason is not None:
                    break
        end_at = time.monotonic() + duration if duration and reason is None else None
        while reason is None:
            now = time.monotonic()
            wake = [c.restart_at for c in self.children if c.state == 'backoff']
            if end_at is not None:
                wake.append(end_at)
            info = self._wait(min([0.5, *(w - now for w in wake)]))
            if info is not None and info.si_signo in _STOP_SIGNALS:
                self.stop_signal = info.si_signo
                self.from_terminal = info.si_code == _SI_KERNEL
                reason = f'{signal.Signals(info.si_signo).name} received'
                break
            reason = self._reap()
            if reason is None:
                reason = self._restart_due()
            if reason is None and end_at is not None and time.monotonic() >= end_at:
                reason = f'--duration {duration:g} s elapsed'
        self.output.launch(f'stopping the graph: {reason}')
        self._shutdown()
        failed = [c for c in self.children if c.failed]
        elapsed = time.monotonic() - self.started
        if failed:
            what = '; '.join(f'{c.proc.name} {c.failed}' for c in failed)
            self.output.launch(f'stopped after {elapsed:.1f} s, exit code 1: {what}')
            return EXIT_FAILURE
        code = 128 + self.stop_signal if self.stop_signal else EXIT_OK
        count = len(self.children)
        self.output.launch(f'stopped after {elapsed:.1f} s: all {count} '
                           f'process{"es" if count != 1 else ""} ended cleanly (exit code {code})')
        return code


