"""The phone bridge's rules: pairing, one pilot, rate limits, the deadman (pure, time injected).

The node (``phone_bridge_node``) owns the sockets and ROS; this core decides.
Every call takes ``now`` [s, monotonic wall time: the phone link is a network
link, its timeouts are wall time] and returns a list of actions for the node
to carry out, so the rules are tested without sockets or ROS:

* :class:`Send` a message to one client, :class:`Close` a client;
* :class:`Publish` a command (a ``vaa_msgs/PhoneCommand`` in MODE_VELOCITY);
* :class:`Request` a ground-station state (a ``vaa_msgs/FsmCommand``).

Rules (docs/PHONE.md, "Safety"):

* Nothing but ``hello`` is accepted before a hello with the pairing token
  (compared in constant time); a wrong token closes the connection; no hello
  within ``auth_timeout`` closes it too.
* Exactly one pilot: the first client to pair when nobody holds the controls;
  the others watch until they send ``takeover``. Only the pilot's controls
  and buttons are used.
* Each client has a token bucket of ``max_message_rate`` messages per second
  (burst ``burst``): what exceeds it is dropped and counted, before parsing.
  Error replies are limited to ``max_error_rate`` per second per client.
* Commands go out at most ``max_command_rate`` per second: a control that
  comes sooner waits for the next :meth:`BridgeCore.tick` (the newest wins).
* Deadman: no valid control from the pilot for ``deadman_timeout`` -> a zero
  velocity command every ``deadman_period`` (said once). The pilot gone (closed
  or taken over) while the FSM is in 17 (phone) -> hover (2). The FSM's own
  ``phone_timeout`` and ``phone_disconnect_timeout`` stay the last line of defence.
"""

from __future__ import annotations

import hmac
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from ground_station_fsm import phone_protocol as proto

PHONE_STATE = 17
HOVER_STATE = 2


@dataclass(frozen=True)
class BridgeParams:
    """Limits and timeouts of the bridge [s, Hz, counts]; ranges in :data:`RANGES`."""

    deadman_timeout: float = 0.5
    deadman_period: float = 0.1
    auth_timeout: float = 10.0
    max_message_rate: float = 60.0
    burst: float = 30.0
    max_error_rate: float = 5.0
    max_command_rate: float = 50.0
    max_clients: int = 8

    RANGES = {'deadman_timeout': (0.1, 2.0), 'deadman_period': (0.02, 1.0),
              'auth_timeout': (1.0, 120.0), 'max_message_rate': (5.0, 500.0),
              'burst': (1.0, 500.0), 'max_error_rate': (0.1, 100.0),
              'max_command_rate': (1.0, 100.0), 'max_clients': (1, 64)}

    DOC = {
        'deadman_timeout': '[s] no valid control from the pilot for this long: zero velocity',
        'deadman_period': '[s] period of the deadman zero-velocity commands',
        'auth_timeout': '[s] a connection that has not paired by then is closed',
        'max_message_rate': '[1/s] messages per client per second; more are dropped, counted',
        'burst': '[-] messages a client may send at once above max_message_rate',
        'max_error_rate': '[1/s] error replies per client per second',
        'max_command_rate': '[Hz] highest rate of /gs/phone/command',
        'max_clients': '[-] connections at once (pilot and viewers)',
    }

    def check(self) -> None:
        """Raise ValueError naming the parameter when a value is outside its range."""
        proto.check_ranges(self, self.RANGES)


def _rows(defaults: object, ranges: dict, doc: dict) -> tuple[tuple, ...]:
    return tuple((name, default, doc[name], *ranges[name])
                 for name, default in asdict(defaults).items())  # type: ignore[call-overload]


#: the bridge's rule parameters, the mapping's then the limits': (name, default, text, low, high)
PARAMETERS: tuple[tuple, ...] = (
    _rows(proto.PhoneMapping(), proto.PhoneMapping.RANGES, proto.PhoneMapping.DOC)
    + _rows(BridgeParams(), BridgeParams.RANGES, BridgeParams.DOC))


def bridge_of_values(token: str, values: Mapping[str, Any]) -> BridgeCore:
    """The core of the pairing ``token`` and the :data:`PARAMETERS` values by name.

    Raises:
        ValueError: a value outside its range or inconsistent (names the parameter).
    """
    def pick(kind: type) -> Any:
        return kind(**{f.name: values[f.name] for f in fields(kind) if f.name in values})

    return BridgeCore(token, pick(proto.PhoneMapping), pick(BridgeParams))


class TokenBucket:
    """``rate`` tokens per second, at most ``burst`` saved; one token per message."""

    def __init__(self, rate: float, burst: float, now: float) -> None:
        """Full at ``now``."""
        self.rate, self.burst = rate, burst
        self.tokens, self.t = burst, now

    def take(self, now: float) -> bool:
        """Spend a token if there is one."""
        self.tokens = min(self.burst, self.tokens + max(0.0, now - self.t) * self.rate)
        self.t = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


@dataclass(frozen=True)
class Send:
    """Send ``message`` (a dict, see phone_protocol.encode) to client ``client``."""

    client: int
    message: dict


@dataclass(frozen=True)
class Close:
    """Close the connection of ``client`` with websocket close ``code`` and ``reason``."""

    client: int
    code: int
    reason: str


@dataclass(frozen=True)
class Publish:
    """Publish ``command`` for ``client_id`` with sequence number ``seq``."""

    command: proto.Command
    client_id: str
    seq: int


@dataclass(frozen=True)
class Request:
    """Ask the FSM for ``state`` on behalf of ``source``."""

    state: int
    source: str


Action = Send | Close | Publish | Request

CLOSE_POLICY = 1008        # websocket close code: policy violation
CLOSE_TRY_AGAIN = 1013     # websocket close code: try again later


@dataclass
class Client:
    """One websocket connection."""

    number: int
    connected: float
    bucket: TokenBucket
    errors: TokenBucket
    name: str = ''
    paired: bool = False
    last_seq: int | None = None
    last_control: float | None = None
    received: int = 0
    dropped: int = 0          # over the rate limit
    refused: int = 0          # invalid messages

    @property
    def client_id(self) -> str:
        """The ``client_id`` of its commands: name and connection number."""
        return f'{self.name}#{self.number}'


@dataclass
class _Pilot:
    number: int
    pending: proto.Command | None = None
    last_publish: float = -math.inf
    deadman: bool = False
    seq: int = 0
    published: int = field(default=0)


class BridgeCore:
    """Sessions, pairing, the pilot seat, rate limits and the deadman."""

    def __init__(self, token: str, mapping: proto.PhoneMapping | None = None,
                 params: BridgeParams | None = None) -> None:
        """``token``: the pairing token (non-empty); mapping and limits checked here.

        Raises:
            ValueError: an empty token or a parameter out of range.
        """
        if not token:
            raise ValueError('the pairing token must not be empty')
        self.token = token
        self.mapping = mapping or proto.PhoneMapping()
        self.params = params or BridgeParams()
        self.mapping.check()
        self.params.check()
        self.clients: dict[int, Client] = {}
        self.pilot: _Pilot | None = None
        self._numbers = 0
        self.fsm_state: int | None = None
        self.notices: list[str] = []     # one line each for the node's log, drained by it

    # ------------------------------------------------------------ connections

    def connect(self, now: float) -> tuple[int | None, list[Action]]:
        """A new connection: its number, or None (and nothing to do) when full."""
        if len(self.clients) >= self.params.max_clients:
            self.notices.append(f'refused a connection: {self.params.max_clients} clients '
                                'already connected')
            return None, []
        self._numbers += 1
        p = self.params
        client = Client(self._numbers, now, TokenBucket(p.max_message_rate, p.burst, now),
                        TokenBucket(p.max_error_rate, p.max_error_rate, now))
        self.clients[client.number] = client
        return client.number, []

    def disconnect(self, number: int, now: float) -> list[Action]:
        """The connection ``number`` closed; the pilot leaving makes the FSM hover in 17."""
        client = self.clients.pop(number, None)
        if client is None:
            return []
        if self.pilot is not None and self.pilot.number == number:
            self.pilot = None
            self.notices.append(f'pilot {client.client_id} disconnected: nobody holds the '
                                'controls')
            return self._pilot_gone('pilot disconnected') + self._roles()
        return []

    def _pilot_gone(self, why: str) -> list[Action]:
        if self.fsm_state == PHONE_STATE:
            self.notices.append(f'{why} in state 17: asking the FSM to hover (2)')
            return [Request(HOVER_STATE, f'phone_bridge ({why})')]
        return []

    # ------------------------------------------------------------ messages

    def receive(self, number: int, frame: str | bytes, now: float) -> list[Action]:
        """One frame from client ``number``."""
        client = self.clients.get(number)
        if client is None:
            return []
        client.received += 1
        if not client.bucket.take(now):
            client.dropped += 1
            return []
        try:
            message = proto.parse(frame)
        except proto.ProtocolError as error:
            return self._refuse(client, now, error.reason, error.field)
        if isinstance(message, proto.Hello):
            return self._hello(client, message, now)
        if not client.paired:
            return self._refuse(client, now, 'pair first: send hello with the token', 'type')
        if isinstance(message, proto.TakeOver):
            return self._takeover(client, now)
        if self.pilot is None or self.pilot.number != client.number:
            return self._refuse(client, now, 'view only: send takeover to fly', 'type')
        if isinstance(message, proto.Button):
            code = proto.BUTTONS[message.name]
            return [Request(code, f'phone {client.client_id}'),
                    Send(client.number, {'type': 'ack', 'of': 'button', 'name': message.name,
                                         'state': code})]
        return self._control(client, message, now)

    def _refuse(self, client: Client, now: float, reason: str, field: str) -> list[Action]:
        client.refused += 1
        if client.errors.take(now):
            return [Send(client.number, proto.error(reason, field))]
        return []

    def _hello(self, client: Client, hello: proto.Hello, now: float) -> list[Action]:
        if client.paired:
            return self._refuse(client, now, 'already paired', 'type')
        if not hmac.compare_digest(hello.token.encode(), self.token.encode()):
            self.notices.append(f'refused client {client.number} ({hello.client!r}): wrong '
                                'pairing token')
            return [Send(client.number, proto.error('wrong pairing token', 'token')),
                    Close(client.number, CLOSE_POLICY, 'wrong pairing token')]
        client.paired, client.name = True, hello.client
        actions: list[Action] = []
        if self.pilot is None:
            self.pilot = _Pilot(client.number)
            self.notices.append(f'{client.client_id} paired: pilot')
        else:
            self.notices.append(f'{client.client_id} paired: view only')
        actions.append(Send(client.number, {
            'type': 'ack', 'of': 'hello', 'protocol': proto.PROTOCOL_VERSION,
            'client_id': client.client_id, 'role': self.role_of(client.number),
            'limits': {'max_speed': self.mapping.max_speed, 'max_climb': self.mapping.max_climb,
                       'max_yaw_rate': self.mapping.max_yaw_rate,
                       'deadzone': self.mapping.deadzone, 'full_tilt': self.mapping.full_tilt,
                       'deadman_timeout': self.params.deadman_timeout}}))
        return actions + self._roles(skip=client.number)

    def _takeover(self, client: Client, now: float) -> list[Action]:
        if self.pilot is not None and self.pilot.number == client.number:
            return [Send(client.number, {'type': 'ack', 'of': 'takeover', 'role': 'pilot'})]
        previous = self.clients.get(self.pilot.number) if self.pilot else None
        self.pilot = _Pilot(client.number)
        self.notices.append(f'{client.client_id} took the controls'
                            + (f' from {previous.client_id}' if previous else ''))
        actions: list[Action] = [Send(client.number, {'type': 'ack', 'of': 'takeover',
                                                      'role': 'pilot'})]
        return actions + self._roles(skip=client.number)

    def _control(self, client: Client, control: proto.Control, now: float) -> list[Action]:
        if client.last_seq is not None and control.seq <= client.last_seq:
            return self._refuse(client, now, f'seq must increase (last {client.last_seq})',
                                'seq')
        client.last_seq = control.seq
        client.last_control = now
        pilot = self.pilot
        assert pilot is not None
        if pilot.deadman:
            pilot.deadman = False
            self.notices.append(f'controls from {client.client_id} again')
        pilot.pending = proto.command_from_control(control, self.mapping)
        return self._flush(client, pilot, now)

    def _flush(self, client: Client, pilot: _Pilot, now: float) -> list[Action]:
        if pilot.pending is None or now - pilot.last_publish < 1.0 / self.params.max_command_rate:
            return []
        command, pilot.pending = pilot.pending, None
        return [self._publish(client, pilot, command, now)]

    def _publish(self, client: Client, pilot: _Pilot, command: proto.Command,
                 now: float) -> Publish:
        pilot.last_publish = now
        pilot.seq = (pilot.seq + 1) % proto.SEQ_LIMIT
        pilot.published += 1
        return Publish(command, client.client_id, pilot.seq)

    # ------------------------------------------------------------ time

    def tick(self, now: float) -> list[Action]:
        """Every ``1 / max_command_rate`` s or so: pending commands, deadman, pairing timeout."""
        actions: list[Action] = []
        for client in list(self.clients.values()):
            if not client.paired and now - client.connected > self.params.auth_timeout:
                actions.append(Close(client.number, CLOSE_POLICY, 'no hello in time'))
        pilot = self.pilot
        if pilot is None:
            return actions
        client = self.clients[pilot.number]
        actions += self._flush(client, pilot, now)
        seen = client.last_control if client.last_control is not None else client.connected
        if now - seen > self.params.deadman_timeout:
            if not pilot.deadman:
                pilot.deadman = True
                self.notices.append(f'deadman: no control from {client.client_id} for '
                                    f'{self.params.deadman_timeout:g} s: zero velocity')
            if now - pilot.last_publish >= self.params.deadman_period:
                pilot.pending = None
                actions.append(self._publish(client, pilot, proto.ZERO_COMMAND, now))
        return actions

    # ------------------------------------------------------------ reporting

    def role_of(self, number: int) -> str:
        """``pilot`` or ``viewer``."""
        return 'pilot' if self.pilot is not None and self.pilot.number == number else 'viewer'

    def pilot_name(self) -> str | None:
        """The pilot's client id, or None."""
        if self.pilot is None:
            return None
        return self.clients[self.pilot.number].client_id

    def _roles(self, skip: int | None = None) -> list[Action]:
        pilot = self.pilot_name()
        return [Send(c.number, {'type': 'role', 'role': self.role_of(c.number), 'pilot': pilot})
                for c in self.clients.values() if c.paired and c.number != skip]

    def paired_clients(self) -> list[Client]:
        """The clients that may receive the vehicle state."""
        return [c for c in self.clients.values() if c.paired]

    def deadman_active(self) -> bool:
        """Whether the pilot's controls went quiet (zero velocity is being sent)."""
        return self.pilot is not None and self.pilot.deadman
