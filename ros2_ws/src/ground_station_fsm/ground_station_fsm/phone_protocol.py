"""The phone protocol, version 1: JSON text frames between the phone page and ``phone_bridge``.

Pure: json and math only, no rclpy, no I/O, no clock. The whole protocol, with
examples, is in docs/PHONE.md; this module is its one implementation (the
bridge node parses with :func:`parse` and the tests use the same constants).

Client -> server (``type``):

* ``hello`` {``token``, ``protocol``, ``client``}: pairing; nothing else is
  accepted before a hello with the right token.
* ``control`` {``seq``, ``t``, ``tilt`` | ``velocity``, ``up``, ``yaw_rate``,
  ``yaw``, ``yaw_lock``}: what the pilot wants now, in the pilot frame {C}
  (paper Sec. 4: the inertial frame rotated about down by the vehicle's yaw;
  ``forward`` along its e1, ``right`` along its e2). ``tilt`` is the phone's
  rotation away from its neutral pose [rad] (``forward``: top edge tipped away
  from the pilot, a rotation about the phone's e2; ``right``: right edge down,
  about its e1; ``twist``: turned clockwise seen from above, about its e3),
  mapped to a velocity by :func:`velocity_from_tilt` (paper Fig. 4).
  ``velocity`` is a velocity in {C} [m/s] directly (the on-screen joystick).
  ``up`` [m/s] is the climb rate (positive up), ``yaw_rate`` [rad/s] turns
  clockwise seen from above, ``yaw`` [rad] (NED, 0 = north) is a heading.
* ``button`` {``name``}: ``takeoff``, ``hover``, ``land``, ``phone`` (the FSM
  states 1, 2, 3, 17 of docs/GROUND_STATION.md).
* ``takeover`` {}: take the controls from the current pilot.

Server -> client: ``ack`` {``of``, ...}, ``error`` {``reason``, ``field``},
``role`` {``role``, ``pilot``} and ``state`` (the vehicle, 10 Hz by default).
Numbers are SI (m, m/s, rad, rad/s, s); frames in the field names.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

PROTOCOL_VERSION = 1
#: [bytes] largest accepted frame (the websocket server closes bigger ones, code 1009)
MAX_MESSAGE_BYTES = 4096
#: button name -> the ground-station FSM state it requests
BUTTONS = {'takeoff': 1, 'hover': 2, 'land': 3, 'phone': 17}
MAX_TOKEN_CHARS = 128
MAX_CLIENT_NAME_CHARS = 48
SEQ_LIMIT = 2 ** 32            # seq is a uint32
#: [rad] largest tilt components accepted (a phone on its edge)
TILT_LIMIT = math.pi / 2
TWIST_LIMIT = math.pi
VELOCITY_LIMIT = 20.0          # [m/s] accepted; then limited to the mapping's max_speed
UP_LIMIT = 10.0                # [m/s]
YAW_RATE_LIMIT = 10.0          # [rad/s]
YAW_LIMIT = 2 * math.pi        # [rad]
CLIENT_TIME_LIMIT = 1e14       # [ms] JavaScript Date.now() is about 1.8e12

_FIELDS = {
    'hello': {'type', 'token', 'protocol', 'client'},
    'control': {'type', 'seq', 't', 'tilt', 'velocity', 'up', 'yaw_rate', 'yaw', 'yaw_lock'},
    'button': {'type', 'name'},
    'takeover': {'type'},
}


class ProtocolError(ValueError):
    """A client message that is refused: ``reason`` in words, ``field`` the offending one."""

    def __init__(self, reason: str, field: str = '') -> None:
        """``reason`` in words; ``field`` the dotted name of the field ('' for the frame)."""
        super().__init__(f'{field}: {reason}' if field else reason)
        self.reason = reason
        self.field = field


@dataclass(frozen=True)
class Hello:
    """Pairing request."""

    token: str
    protocol: int
    client: str


@dataclass(frozen=True)
class Control:
    """The pilot's input; exactly one of ``tilt`` and ``velocity_c`` is set."""

    seq: int
    client_time_ms: float | None
    tilt: tuple[float, float] | None          # [rad] (forward, right)
    twist: float | None                       # [rad] about the phone's e3, clockwise from above
    velocity_c: tuple[float, float] | None    # [m/s] (forward, right) in {C}
    up: float                                 # [m/s] climb rate, positive up
    yaw_rate: float | None                    # [rad/s] about down (clockwise from above)
    yaw: float | None                         # [rad] heading, NED
    yaw_lock: bool


@dataclass(frozen=True)
class Button:
    """A button press: ``name`` is a key of :data:`BUTTONS`."""

    name: str


@dataclass(frozen=True)
class TakeOver:
    """Take the controls."""


Message = Hello | Control | Button | TakeOver


def _reject_constant(name: str) -> float:
    raise ProtocolError(f'{name} is not a number JSON allows', '')


def parse(frame: str | bytes) -> Message:
    """One client frame -> a message.

    Raises:
        ProtocolError: naming the field, for anything that is not a valid
            message of this protocol version (binary frames, over
            :data:`MAX_MESSAGE_BYTES`, not JSON, NaN/Infinity, a wrong type, a
            value out of range, an unknown or missing field).
    """
    if not isinstance(frame, str):
        raise ProtocolError('binary frames are not part of the protocol; send JSON text')
    if len(frame) > MAX_MESSAGE_BYTES or len(frame.encode('utf-8', 'replace')) > MAX_MESSAGE_BYTES:
        raise ProtocolError(f'message longer than {MAX_MESSAGE_BYTES} bytes')
    try:
        data = json.loads(frame, parse_constant=_reject_constant)
    except ProtocolError:
        raise
    except (ValueError, RecursionError) as error:
        raise ProtocolError(f'not JSON ({type(error).__name__})') from None
    if not isinstance(data, dict):
        raise ProtocolError('a message is a JSON object')
    kind = data.get('type')
    if not isinstance(kind, str) or kind not in _FIELDS:
        raise ProtocolError(f'unknown type; expected one of {", ".join(_FIELDS)}', 'type')
    for key in data:
        if key not in _FIELDS[kind]:
            raise ProtocolError(f'unknown field of a {kind} message', str(key)[:40])
    if kind == 'hello':
        return _hello(data)
    if kind == 'control':
        return _control(data)
    if kind == 'button':
        name = data.get('name')
        if not isinstance(name, str) or name not in BUTTONS:
            raise ProtocolError(f'expected one of {", ".join(BUTTONS)}', 'name')
        return Button(name)
    return TakeOver()


def _string(data: dict, key: str, limit: int) -> str:
    value = data.get(key)
    if not isinstance(value, str):
        raise ProtocolError('required string', key)
    if len(value) > limit:
        raise ProtocolError(f'longer than {limit} characters', key)
    return value


def _number(data: dict, key: str, limit: float, where: str = '', required: bool = True,
            low: float | None = None) -> float | None:
    name = f'{where}.{key}' if where else key
    if key not in data:
        if required:
            raise ProtocolError('required number', name)
        return None
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProtocolError('must be a number', name)
    try:
        number = float(value)
    except OverflowError:
        raise ProtocolError('out of range', name) from None
    if not math.isfinite(number):
        raise ProtocolError('must be finite', name)
    low = -limit if low is None else low
    if not low <= number <= limit:
        raise ProtocolError(f'out of range [{low:g}, {limit:g}]', name)
    return number


def _hello(data: dict) -> Hello:
    token = _string(data, 'token', MAX_TOKEN_CHARS)
    protocol = data.get('protocol')
    if isinstance(protocol, bool) or not isinstance(protocol, int):
        raise ProtocolError('required integer', 'protocol')
    if protocol != PROTOCOL_VERSION:
        raise ProtocolError(f'this server speaks protocol {PROTOCOL_VERSION}', 'protocol')
    client = _string(data, 'client', MAX_CLIENT_NAME_CHARS) if 'client' in data else 'phone'
    client = ''.join(c for c in client if c.isprintable()).strip() or 'phone'
    return Hello(token, protocol, client)


def _pair(data: dict, key: str, limit: float, extra: tuple[str, ...] = ()
          ) -> tuple[tuple[float, float], dict[str, float | None]]:
    value = data[key]
    if not isinstance(value, dict):
        raise ProtocolError('must be an object {forward, right}', key)
    for sub in value:
        if sub not in ('forward', 'right', *extra):
            raise ProtocolError('unknown field', f'{key}.{str(sub)[:40]}')
    forward = _number(value, 'forward', limit, key)
    right = _number(value, 'right', limit, key)
    more = {name: _number(value, name, TWIST_LIMIT, key, required=False) for name in extra}
    return (forward, right), more


def _control(data: dict) -> Control:
    seq = data.get('seq')
    if isinstance(seq, bool) or not isinstance(seq, int):
        raise ProtocolError('required integer', 'seq')
    if not 0 <= seq < SEQ_LIMIT:
        raise ProtocolError(f'out of range [0, {SEQ_LIMIT - 1}]', 'seq')
    has_tilt, has_velocity = 'tilt' in data, 'velocity' in data
    if has_tilt == has_velocity:
        raise ProtocolError('exactly one of tilt and velocity is required',
                            'velocity' if has_tilt else 'tilt')
    tilt = twist = velocity = None
    if has_tilt:
        tilt, more = _pair(data, 'tilt', TILT_LIMIT, ('twist',))
        twist = more['twist']
    else:
        velocity, _ = _pair(data, 'velocity', VELOCITY_LIMIT)
    yaw_lock = data.get('yaw_lock', True)
    if not isinstance(yaw_lock, bool):
        raise ProtocolError('must be true or false', 'yaw_lock')
    return Control(
        seq=seq,
        client_time_ms=_number(data, 't', CLIENT_TIME_LIMIT, required=False, low=0.0),
        tilt=tilt, twist=twist, velocity_c=velocity,
        up=_number(data, 'up', UP_LIMIT, required=False) or 0.0,
        yaw_rate=_number(data, 'yaw_rate', YAW_RATE_LIMIT, required=False),
        yaw=_number(data, 'yaw', YAW_LIMIT, required=False),
        yaw_lock=yaw_lock)


# ------------------------------------------------------------------ server -> client

def encode(message: dict[str, Any]) -> str:
    """A server message as compact JSON; NaN and infinities become ``null``."""
    return json.dumps(_finite(message), separators=(',', ':'), allow_nan=False)


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def error(reason: str, field: str = '', of: str = '') -> dict[str, Any]:
    """An ``error`` message: nothing was done with the client's message."""
    message: dict[str, Any] = {'type': 'error', 'reason': reason, 'field': field}
    if of:
        message['of'] = of
    return message


# ------------------------------------------------------------------ mapping (paper Fig. 4)

def check_ranges(params: Any, ranges: dict[str, tuple[float, float]]) -> None:
    """Raise ValueError naming the first attribute of ``params`` outside its ``ranges``."""
    for name, (low, high) in ranges.items():
        value = getattr(params, name)
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(f'{name} = {value!r}: expected {low:g} .. {high:g}')


@dataclass(frozen=True)
class PhoneMapping:
    """Phone input -> command, with the parameter ranges the bridge declares.

    Attributes:
        deadzone: [rad] tilt (and twist) below this is zero (0 .. 0.5).
        full_tilt: [rad] tilt at which the speed reaches ``max_speed`` (0.1 .. 1.2,
            above ``deadzone``).
        max_speed: [m/s] horizontal speed limit in {C} (0.1 .. 5).
        max_climb: [m/s] vertical speed limit (0.1 .. 3).
        max_yaw_rate: [rad/s] yaw rate limit, also reached at ``full_tilt`` of twist
            (0.1 .. 3).
    """

    deadzone: float = 0.05
    full_tilt: float = 0.5
    max_speed: float = 1.0
    max_climb: float = 0.5
    max_yaw_rate: float = 1.0

    RANGES = {'deadzone': (0.0, 0.5), 'full_tilt': (0.1, 1.2), 'max_speed': (0.1, 5.0),
              'max_climb': (0.1, 3.0), 'max_yaw_rate': (0.1, 3.0)}
    DOC = {'deadzone': '[rad] phone tilt (and twist) below this is zero',
           'full_tilt': '[rad] tilt at which the speed reaches max_speed',
           'max_speed': '[m/s] horizontal speed limit in the pilot frame {C}',
           'max_climb': '[m/s] vertical speed limit',
           'max_yaw_rate': '[rad/s] yaw rate limit'}

    def check(self) -> None:
        """Raise ValueError naming the parameter when a value is outside its range."""
        check_ranges(self, self.RANGES)
        if self.full_tilt <= self.deadzone:
            raise ValueError(f'full_tilt = {self.full_tilt:g} must exceed deadzone = '
                             f'{self.deadzone:g}')


def _axis(value: float, deadzone: float, full: float, top: float) -> float:
    """Deadzone, then linear up to ``top`` at ``full``, then flat; odd in ``value``."""
    size = abs(value)
    if size <= deadzone:
        return 0.0
    return math.copysign(top * min(1.0, (size - deadzone) / (full - deadzone)), value)


def _limit_norm(x: float, y: float, top: float) -> tuple[float, float]:
    norm = math.hypot(x, y)
    if norm <= top:
        return x, y
    return x * top / norm, y * top / norm


def velocity_from_tilt(forward: float, right: float, m: PhoneMapping) -> tuple[float, float]:
    """Phone tilt [rad] -> velocity (forward, right) in {C} [m/s] (paper Fig. 4).

    A rotation of the phone about its e2 (top edge away) flies along e1 of
    {C}, about its e1 (right edge down) along e2, as the pitch and roll sticks
    of an RC transmitter (paper Sec. 4: channels 2 and 1 give v_x^d and v_y^d).
    Each axis has the deadzone and reaches ``max_speed`` at ``full_tilt``; the
    horizontal speed is then limited to ``max_speed``.
    """
    vx = _axis(forward, m.deadzone, m.full_tilt, m.max_speed)
    vy = _axis(right, m.deadzone, m.full_tilt, m.max_speed)
    return _limit_norm(vx, vy, m.max_speed)


@dataclass(frozen=True)
class Command:
    """What one control becomes: the fields of a ``vaa_msgs/PhoneCommand`` in MODE_VELOCITY."""

    velocity_c: tuple[float, float, float]   # [m/s] {C}: forward, right, down
    yaw: float                               # [rad] used when not yaw_lock and yaw_rate == 0
    yaw_rate: float                          # [rad/s]
    yaw_lock: bool


ZERO_COMMAND = Command((0.0, 0.0, 0.0), 0.0, 0.0, True)


def command_from_control(control: Control, m: PhoneMapping) -> Command:
    """A validated control -> the command sent to the FSM (limits of ``m`` applied).

    Yaw: ``yaw_lock`` keeps the heading; otherwise ``yaw_rate`` if given, else
    the twist of the phone mapped like a tilt to ``max_yaw_rate``, else a
    ``yaw`` heading. With none of them the heading is kept (a missing yaw must
    never mean "turn to north").
    """
    if control.tilt is not None:
        vx, vy = velocity_from_tilt(*control.tilt, m)
    else:
        assert control.velocity_c is not None
        vx, vy = _limit_norm(*control.velocity_c, m.max_speed)
    vz_down = -max(-m.max_climb, min(m.max_climb, control.up))
    if control.yaw_lock:
        return Command((vx, vy, vz_down), 0.0, 0.0, True)
    if control.yaw_rate is not None:
        rate = max(-m.max_yaw_rate, min(m.max_yaw_rate, control.yaw_rate))
    elif control.twist is not None:
        rate = _axis(control.twist, m.deadzone, m.full_tilt, m.max_yaw_rate)
    else:
        rate = 0.0
    if rate != 0.0:
        return Command((vx, vy, vz_down), 0.0, rate, False)
    if control.yaw is not None and control.yaw_rate is None and control.twist is None:
        return Command((vx, vy, vz_down), math.remainder(control.yaw, 2 * math.pi), 0.0, False)
    return Command((vx, vy, vz_down), 0.0, 0.0, True)
