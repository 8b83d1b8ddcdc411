"""The ground station's terminal I/O: stdin in a thread, lines and the prompt on stdout.

No ROS: the node passes its clock and what the executor thread last stepped
(:class:`Snapshot`). The terminal thread parses each line
(:mod:`ground_station_fsm.terminal`), runs ``sleep`` and ``wait`` itself (on
node time, :class:`ground_station_fsm.session.Countdown`) and hands everything
else to the executor thread through :attr:`Console.items`
(:mod:`ground_station_fsm.session` items), which the node drains at each step.
"""

from __future__ import annotations

import dataclasses
import queue
import sys
import threading
import time
from collections.abc import Callable

from ground_station_fsm import states as st
from ground_station_fsm import terminal as term
from ground_station_fsm.session import (
    Closed,
    Countdown,
    Mark,
    Say,
    TerminalItem,
    item_of_command,
    wait_reached,
    wait_target_text,
)

POLL_S = 0.01          # [s] how often a sleep or wait looks at the time and the FSM
WAIT_POLL_S = 0.05     # [s] ... once the wait's first step has been seen


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """What the executor thread last stepped: state, its name, airborne, take-off ready."""

    state: int = st.IDLE
    name: str = st.name_of(st.IDLE)
    airborne: bool = False
    ready: bool = False
    steps: int = 0                  # completed steps (``wait``: after the lines before it)


class Console:
    """stdin (a thread) and stdout for the node; ``now()`` is node time [s]."""

    def __init__(self, now: Callable[[], float], tty: bool) -> None:
        """``tty``: stdin is a terminal (show the prompt, ask before quitting airborne)."""
        self._now = now
        self.tty = tty
        self.items: queue.SimpleQueue[TerminalItem] = queue.SimpleQueue()
        self.snapshot = Snapshot()
        self.wait_failed = False        # a scripted `wait` timed out
        self._print_lock = threading.Lock()
        self._waiting_prompt: str | None = None   # what the terminal thread shows now

    def start(self) -> None:
        """Start reading stdin in a daemon thread."""
        threading.Thread(target=self._read, name='terminal', daemon=True).start()

    def drain(self) -> list[TerminalItem]:
        """The items queued since the last call, in order (executor thread)."""
        items = []
        while True:
            try:
                items.append(self.items.get_nowait())
            except queue.Empty:
                return items

    def _prompt(self) -> str:
        return term.prompt(self.snapshot.state, self.snapshot.name)

    def say(self, text: str) -> None:
        """One line on stdout (on a TTY, over the prompt, which is redrawn with the state now)."""
        with self._print_lock:
            if self.tty and self._waiting_prompt is not None:
                self._waiting_prompt = self._prompt()
                sys.stdout.write('\r\033[K' + text + '\n' + self._waiting_prompt)
            else:
                sys.stdout.write(text + '\n')
            sys.stdout.flush()

    def redraw_prompt(self) -> None:
        """On a TTY, show the prompt again if the state in it is no longer the state."""
        with self._print_lock:
            if not self.tty or self._waiting_prompt is None:
                return
            current = self._prompt()
            if current != self._waiting_prompt:
                self._waiting_prompt = current
                sys.stdout.write('\r\033[K' + current)
                sys.stdout.flush()

    def _input(self, text: str) -> str:
        """``input`` with ``text`` remembered for :meth:`say` (TTY only)."""
        self._waiting_prompt = text
        try:
            return input(text)
        finally:
            self._waiting_prompt = None

    def _confirm_quit(self) -> bool:
        try:
            return term.confirmed(self._input(term.QUIT_QUESTION))
        except EOFError:
            return False

    def _read(self) -> None:
        """Read stdin (thread): parse, sleep here, hand the rest to the executor thread."""
        stream = sys.stdin
        try:
            stream.reconfigure(errors='replace')     # type: ignore[union-attr]
        except (AttributeError, ValueError):
            pass
        eof = False
        while True:
            try:
                if self.tty:
                    line = self._input(self._prompt())
                    eof = False
                else:
                    line = stream.readline() if stream is not None else ''
                    if line == '':
                        self.items.put(Closed())
                        return
            except EOFError:                # Ctrl-D on a terminal: quit
                if eof:                     # twice in a row: the terminal is gone
                    self.items.put(Closed())
                    return
                eof, line = True, 'q'
            except (OSError, ValueError, UnicodeDecodeError) as error:
                self.items.put(Say(f'stdin unreadable ({error}): terminal stopped, the '
                                   'node keeps running'))
                return
            command = term.parse_line(line)
            if isinstance(command, term.Sleep):
                self._sleep(command.seconds)
            elif isinstance(command, term.Wait):
                self._wait(command)
            else:
                item = item_of_command(command, self.snapshot.airborne, self.tty,
                                       self._confirm_quit)
                if item is not None:
                    self.items.put(item)

    def _countdown(self, seconds: float) -> Callable[[], float]:
        countdown = Countdown(seconds, self._now(), time.monotonic())
        return lambda: countdown.left(self._now(), time.monotonic())

    def _sleep(self, seconds: float) -> None:
        """A script's ``sleep``: ``seconds`` of node time."""
        left = self._countdown(seconds)
        while (remaining := left()) > 0.0:
            time.sleep(min(POLL_S, remaining))

    def _wait(self, command: term.Wait) -> None:
        """Block the terminal thread until the state (or take-off readiness) is reached."""
        left = self._countdown(command.timeout)
        marker = threading.Event()          # the lines before this one are handled first,
        self.items.put(Mark(marker))        # and a step has run after them (the snapshot)
        marker.wait(timeout=min(5.0, command.timeout))
        steps = self.snapshot.steps
        while self.snapshot.steps == steps and left() > 0.0:
            time.sleep(POLL_S)
        while left() > 0.0:
            snap = self.snapshot
            if wait_reached(command, snap.state, snap.ready):
                return
            time.sleep(WAIT_POLL_S)
        self.wait_failed = self.wait_failed or not self.tty
        self.items.put(Say(f'wait for {wait_target_text(command)} timed out after '
                           f'{command.timeout:g} s'))
