"""The ground-station node's session rules (pure: no ROS, no clock reads, no I/O).

* The terminal queue protocol: the terminal thread hands the executor thread
  :data:`TerminalItem` values, handled in order at the next FSM step.
* :class:`Countdown`: a script's ``sleep``/``wait`` on node time (simulated
  under ``use_sim_time``), bounded in wall time so a stopped simulation cannot
  hang the terminal.
* :class:`QuitPolicy`: ``q``, Ctrl-D and Ctrl-C. On the ground ``q`` quits at
  once; airborne the node lands (state 3) and quits after touchdown (asking
  first on a TTY). The first SIGINT lands first if airborne, the second quits.
* :class:`VehicleWatch`: which vehicle inputs started or stopped (mocap pose
  older than ``pose_timeout``, phones silent for ``phone_disconnect_timeout``,
  the estimator's health, the simulator's speed), as lines for stdout.

Times are node-clock seconds (``now``) or monotonic wall seconds (``wall``),
both passed in.
"""

from __future__ import annotations

import dataclasses
import math
import threading

from ground_station_fsm import states as st
from ground_station_fsm import terminal as term

#: a script's sleep/wait on simulated time gives up after this many times its length in wall
#: time (a real-time factor below 0.1 means the simulation has stopped)
WALL_TIME_LIMIT_FACTOR = 10.0
WALL_TIME_MARGIN_S = 10.0           # [s] added to that limit
ESTIMATOR_PERIOD_S = 0.02           # estimator states (200 Hz) are used at most at 50 Hz
SIM_STATUS_TIMEOUT_S = 2.0          # [s] of node time: an older /sim/status is not at speed
REFUSAL_REPEAT_S = 2.0              # the same refused external setpoint is reported this often


# ------------------------------------------------------------- terminal queue protocol

@dataclasses.dataclass(frozen=True)
class RequestState:
    """Request FSM state ``code`` from the terminal."""

    code: int


@dataclasses.dataclass(frozen=True)
class Say:
    """Print ``text`` (from the executor thread, so it is ordered with the FSM's lines)."""

    text: str


@dataclasses.dataclass(frozen=True)
class Quit:
    """``q`` with the vehicle on the ground when typed: quit (lands first if it took off)."""


@dataclasses.dataclass(frozen=True)
class LandThenQuit:
    """``q`` airborne (confirmed on a TTY): land, then quit after touchdown."""


@dataclasses.dataclass(frozen=True)
class Closed:
    """stdin ended: the node keeps flying the last state."""


@dataclasses.dataclass(frozen=True)
class Mark:
    """Set ``event`` when handled: the lines before it have been handled (``wait``)."""

    event: threading.Event


TerminalItem = RequestState | Say | Quit | LandThenQuit | Closed | Mark


def item_of_command(command: term.Command, airborne: bool, tty: bool,
                    confirm_quit) -> TerminalItem | None:
    """What a parsed line (other than sleep and wait) asks of the executor thread.

    ``confirm_quit()`` asks the TTY user whether to land and quit (called only
    when airborne on a TTY). None: nothing to hand over (a blank line).
    """
    if isinstance(command, term.Error):
        return Say(f'input error: {command.message}')
    if isinstance(command, term.Help):
        return Say(st.table_text())
    if isinstance(command, term.Quit):
        if not airborne:
            return Quit()
        if not tty or confirm_quit():
            return LandThenQuit()
        return Say('not quitting')
    if isinstance(command, term.Request):
        return RequestState(command.code)
    return None


def closed_text(state: int) -> str:
    """The line said when stdin closes in ``state``."""
    return (f'stdin closed: staying in state {state} {st.name_of(state)} (stop the node with '
            'Ctrl-C or SIGINT)')


class Countdown:
    """Seconds of node time left of ``seconds``; 0 when over or past the wall-time limit.

    Node time 0 means simulated time has not begun: the count starts at its
    first non-zero reading.
    """

    def __init__(self, seconds: float, now: float, wall: float) -> None:
        """Start counting ``seconds`` [s] at node time ``now``, wall time ``wall``."""
        self.seconds = seconds
        self._start = now
        self._wall_end = wall + WALL_TIME_LIMIT_FACTOR * seconds + WALL_TIME_MARGIN_S

    def left(self, now: float, wall: float) -> float:
        """Node seconds left at node time ``now`` and wall time ``wall``."""
        if self._start == 0.0:
            self._start = now
        if wall >= self._wall_end:
            return 0.0
        if now == 0.0:
            return self.seconds
        return max(0.0, self.seconds - (now - self._start))


def wait_target_text(command: term.Wait) -> str:
    """What a ``wait`` waits for, in words."""
    return 'take-off readiness' if command.state is None else f'state {command.state}'


def wait_reached(command: term.Wait, state: int, ready: bool) -> bool:
    """Whether a ``wait`` is over: the FSM is in its state (or take-off would be accepted)."""
    return ready if command.state is None else state == command.state


# ------------------------------------------------------------- quitting

@dataclasses.dataclass(frozen=True)
class QuitStep:
    """What the node does after an FSM step: ``say`` lines, a LAND request, or stop."""

    say: tuple[str, ...] = ()
    land_source: str | None = None       # request state 3 from this source
    stop: bool = False


class QuitPolicy:
    """``q`` / Ctrl-C: quit at once on the ground, land first when airborne."""

    def __init__(self) -> None:
        """Nothing asked yet."""
        self.quit_after_landing = False
        self.quitting = False
        self.interrupts = 0

    def on_quit(self, airborne: bool) -> QuitStep:
        """A :class:`Quit` item: quit now on the ground, else land and quit after touchdown."""
        if not airborne:
            self.quitting = True
            return QuitStep(say=('quitting',), stop=True)
        return self.on_land_then_quit()

    def on_land_then_quit(self) -> QuitStep:
        """A :class:`LandThenQuit` item."""
        self.quit_after_landing = True
        return QuitStep(say=('quitting after touchdown',), land_source='terminal')

    def on_sigint(self, stepped: bool, airborne: bool) -> bool:
        """Count a SIGINT; True: stop at once (the second, before the first step, or landed).

        On the ground nothing is left to do, so the node stops without waiting for its
        next step: on ``use_sim_time`` that step never comes once the simulator (and its
        /clock) has stopped first, and the process would wait for its SIGKILL.
        """
        self.interrupts += 1
        return self.interrupts > 1 or not stepped or not airborne

    def after_step(self, state: int, airborne: bool) -> QuitStep:
        """Touchdown after a quit, or a pending Ctrl-C."""
        say: list[str] = []
        land = None
        if self.quit_after_landing and state == st.IDLE and not airborne:
            say.append('landed: quitting')
            self.quitting = True
        if self.interrupts and not self.quit_after_landing:
            if airborne:
                self.quit_after_landing = True
                land = 'Ctrl-C'
                say.append('Ctrl-C: landing first, then quitting (Ctrl-C again: quit now)')
            else:
                self.quitting = True
        return QuitStep(tuple(say), land, self.quitting)


# ------------------------------------------------------------- vehicle inputs

class VehicleWatch:
    """Announces vehicle inputs starting and stopping; times out phones and poses."""

    def __init__(self, pose_timeout_s: float, phone_timeout_s: float) -> None:
        """``pose_timeout_s``: mocap staleness; ``phone_timeout_s``: phone disconnect [s]."""
        self.pose_timeout_s = pose_timeout_s
        self.phone_timeout_s = phone_timeout_s
        self._pose_t: float | None = None
        self._pose_stale = True
        self._phones: dict[str, float] = {}
        self._estimator_ok: bool | None = None
        self._estimator_used = -math.inf
        self._status_seen = False
        self._at_speed_said: bool | None = None
        self._refusal = ('', -math.inf)

    def pose(self, now: float) -> str | None:
        """A mocap pose arrived at ``now``; the line to say when poses (re)start."""
        self._pose_t = now
        if self._pose_stale:
            self._pose_stale = False
            return 'vehicle: mocap pose received'
        return None

    def pose_check(self, now: float) -> str | None:
        """The line to say when the pose has just gone stale at ``now``."""
        if self._pose_t is not None and not self._pose_stale and \
                now - self._pose_t > self.pose_timeout_s:
            self._pose_stale = True
            return f'vehicle: no mocap pose for {self.pose_timeout_s:g} s'
        return None

    def phone(self, client_id: str, now: float) -> None:
        """A PhoneCommand from ``client_id`` at ``now``."""
        self._phones[client_id] = now

    def phones_gone(self, now: float) -> list[str]:
        """Clients silent for longer than the timeout (forgotten from now on)."""
        gone = [c for c, seen in self._phones.items() if now - seen > self.phone_timeout_s]
        for client in gone:
            del self._phones[client]
        return gone

    def estimator(self, now: float, ok: bool) -> tuple[bool, bool]:
        """(use this estimate, its health changed): at most 50 Hz unless the health changes."""
        if ok == self._estimator_ok and now - self._estimator_used < ESTIMATOR_PERIOD_S:
            return False, False
        self._estimator_used = now
        changed = ok != self._estimator_ok
        self._estimator_ok = ok
        return True, changed

    def controller_status(self, armed: bool, landed: bool) -> str | None:
        """The line for the first ControllerStatus."""
        if self._status_seen:
            return None
        self._status_seen = True
        return f'vehicle: controller status received (armed {armed}, landed {landed})'

    def graph_speed(self, now: float, sim_status: tuple[float, bool, float] | None,
                    on_ground_idle: bool) -> tuple[bool, str | None]:
        """(at speed, line to say) from the last (node time, at_speed, real-time factor).

        It matters for take-off only, so it is said only ``on_ground_idle``.
        """
        fresh = sim_status is not None and now - sim_status[0] <= SIM_STATUS_TIMEOUT_S
        at_speed = bool(fresh and sim_status[1])
        if not on_ground_idle or at_speed == self._at_speed_said:
            return at_speed, None
        self._at_speed_said = at_speed
        if at_speed:
            assert sim_status is not None
            return at_speed, (f'graph: at speed (x{sim_status[2]:.2f} real time, every control '
                              'period of the last 2 s complete)')
        return at_speed, ('graph: not at speed yet ' + (
            '(no /sim/status)' if not fresh else
            '(the simulator counts missed control periods in the last 2 s)') + ': take-off waits')

    def refusal(self, message: str, wall: float) -> bool:
        """Whether to say a refused external setpoint: new, or ``REFUSAL_REPEAT_S`` since."""
        last, when = self._refusal
        if message != last or wall - when >= REFUSAL_REPEAT_S:
            self._refusal = (message, wall)
            return True
        return False


def estimator_text(ok: bool, initialized: bool, status: int, status_ok: int) -> str:
    """The line said when the estimator's take-off readiness changes."""
    if ok:
        return 'vehicle: estimator healthy (aided by Vicon/GPS velocity)'
    return (f'vehicle: estimator not ready (initialized {initialized}, status {status}; '
            f'take-off needs {status_ok}, OK = aided by Vicon/GPS velocity): take-off refused')
