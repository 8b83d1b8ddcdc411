"""The ground-station terminal's line syntax (pure: parses text, never raises on input).

One command per line, case-insensitive, surrounding blanks ignored:

==================  ===========================================================
``7``               request state 7 (an integer 0-99; ``+``/``-`` signs refused)
``help``, ``?``     print the state table
``q``, ``quit``     quit; when the vehicle is airborne the node first asks
                    ``airborne: land (3) and quit after touchdown? [y/N]`` on a
                    terminal, and lands then quits without asking in a script
``sleep 5``         wait 5 s (``0.5`` too, at most 3600) before reading the
                    next line: only useful in scripts piped into the node
``wait ready``      wait until take-off (1) would be accepted: vehicle pose,
                    healthy estimator, on the ground (at most 60 s; ``wait
                    ready 120`` sets the limit); a script's first line
``wait 2``          wait until the FSM is in state 2 (at most 60 s, or
                    ``wait 2 30``). A wait that times out is reported and,
                    in a script, makes the node exit with code 1 at the end
``# text``          a comment; also after a command (``7  # figure-eight``)
(blank)             ignored
==================  ===========================================================

Anything else gives an :class:`Error` whose message says what was expected.
"""

from __future__ import annotations

import dataclasses
import math

MAX_SLEEP = 3600.0   # [s]


@dataclasses.dataclass(frozen=True)
class Request:
    """Enter state ``code``."""

    code: int


@dataclasses.dataclass(frozen=True)
class Help:
    """Print the state table."""


@dataclasses.dataclass(frozen=True)
class Quit:
    """Quit the node (after landing, see the module docstring)."""


@dataclasses.dataclass(frozen=True)
class Sleep:
    """Wait ``seconds`` before the next line."""

    seconds: float


@dataclasses.dataclass(frozen=True)
class Wait:
    """Wait until the FSM is in ``state`` (None: until take-off would be accepted)."""

    state: int | None
    timeout: float = 60.0


@dataclasses.dataclass(frozen=True)
class Nothing:
    """A blank line or a comment."""


@dataclasses.dataclass(frozen=True)
class Error:
    """A line that is not a command; ``message`` is one line for the user."""

    message: str


Command = Request | Help | Quit | Sleep | Wait | Nothing | Error

_HELP = ('help', 'h', '?')
_QUIT = ('q', 'quit', 'exit')
USAGE = 'type a state 0-99, help, q, sleep SECONDS, or wait ready|STATE [SECONDS]'


def parse_line(line: object) -> Command:
    """The command of one input line (never raises)."""
    if not isinstance(line, str):
        return Error(f'not text: {line!r}')
    text = line.split('#', 1)[0].strip()
    if not text:
        return Nothing()
    words = text.lower().split()
    head = words[0]
    if len(words) == 1 and head.isdigit() and head.isascii():
        code = int(head)
        if code > 99:
            return Error(f'{text!r}: state codes are 0-99 ({USAGE})')
        return Request(code)
    if len(words) == 1 and head in _HELP:
        return Help()
    if len(words) == 1 and head in _QUIT:
        return Quit()
    if head == 'sleep':
        if len(words) != 2:
            return Error(f'{text!r}: sleep takes one number of seconds, e.g. sleep 0.5')
        try:
            seconds = float(words[1])
        except ValueError:
            return Error(f'{text!r}: {words[1]!r} is not a number of seconds')
        if not (math.isfinite(seconds) and 0.0 <= seconds <= MAX_SLEEP):
            return Error(f'{text!r}: sleep needs 0 to {MAX_SLEEP:g} seconds')
        return Sleep(seconds)
    if head == 'wait':
        return _parse_wait(text, words)
    if head.lstrip('+-').isdigit():
        return Error(f'{text!r}: a state is a plain integer 0-99 ({USAGE})')
    return Error(f'{text!r}: not a command ({USAGE})')


def _parse_wait(text: str, words: list[str]) -> Command:
    if len(words) not in (2, 3):
        return Error(f'{text!r}: wait takes ready or a state, and optionally seconds '
                     '(wait 2 30)')
    state: int | None = None
    if words[1] != 'ready':
        if not (words[1].isdigit() and words[1].isascii() and int(words[1]) <= 99):
            return Error(f'{text!r}: wait for ready or a state 0-99, not {words[1]!r}')
        state = int(words[1])
    timeout = 60.0
    if len(words) == 3:
        try:
            timeout = float(words[2])
        except ValueError:
            return Error(f'{text!r}: {words[2]!r} is not a number of seconds')
        if not (math.isfinite(timeout) and 0.0 < timeout <= MAX_SLEEP):
            return Error(f'{text!r}: wait needs 0 to {MAX_SLEEP:g} seconds')
    return Wait(state, timeout)


def prompt(code: int, name: str) -> str:
    """The interactive prompt, e.g. ``[2 hover]> ``."""
    return f'[{code} {name}]> '


QUIT_QUESTION = 'airborne: land (3) and quit after touchdown? [y/N] '


def confirmed(answer: object) -> bool:
    """Whether an answer to a [y/N] question is yes (``y``/``yes``; anything else no)."""
    return isinstance(answer, str) and answer.strip().lower() in ('y', 'yes')
