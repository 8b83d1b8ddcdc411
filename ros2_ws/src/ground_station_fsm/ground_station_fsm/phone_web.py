"""The phone bridge's web-side rules (pure: no sockets, no ROS, no clock reads).

Which Origin may open the websocket, the page's files and response headers,
the pairing token's form, how often the server's ticker wakes, when the
client counters are logged, and when the telemetry subscriptions come and go.
:mod:`ground_station_fsm.phone_server` carries them out.
"""

from __future__ import annotations

from ground_station_fsm import phone_protocol as proto

#: files the page is made of (anything else is 404)
WEB_FILES = ('index.html', 'app.js', 'style.css')
MIN_TOKEN_CHARS = 8
IDLE_TICK_S = 0.5            # [s] ticker period with nobody connected
TELEMETRY_LINGER_S = 10.0    # [s] telemetry kept that long after the last client left (a reload)
#: headers of every page response besides its type and length
PAGE_HEADERS = (
    ('Cache-Control', 'no-store'), ('X-Content-Type-Options', 'nosniff'),
    ('Referrer-Policy', 'no-referrer'),
    ('Content-Security-Policy', "default-src 'self'; connect-src 'self'; "
                                "img-src 'self' data:; frame-ancestors 'none'"))


def origin_allowed(origin: str, host: str | None, tls: bool, allowed: list[str]) -> bool:
    """Whether a websocket's Origin is the page's own (``scheme://Host``) or an allowed one."""
    origin = origin.rstrip('/')
    scheme = 'https' if tls else 'http'
    return (host is not None and origin == f'{scheme}://{host}') or origin in allowed


def clean_origins(origins: list[str]) -> list[str]:
    """The ``allowed_origins`` parameter without empty entries and trailing slashes."""
    return [o.rstrip('/') for o in origins if o]


def token_problem(token: str) -> str | None:
    """Why a pairing token read from a file cannot be used, or None."""
    if not MIN_TOKEN_CHARS <= len(token) <= proto.MAX_TOKEN_CHARS or not token.isprintable():
        return (f'a token is {MIN_TOKEN_CHARS} to {proto.MAX_TOKEN_CHARS} printable '
                'characters')
    return None


def tick_period(pilot: bool, clients: bool, max_command_rate: float, state_period: float
                ) -> float:
    """[s] until the ticker's next look: the command rate with a pilot, else the state rate."""
    if pilot:
        return 1.0 / max_command_rate
    if clients:
        return state_period
    return IDLE_TICK_S


def counters_text(counts: tuple[int, int, int], reported: tuple[int, int, int]) -> str | None:
    """The warning for (dropped, refused, skipped) totals when they moved, else None."""
    if counts == reported or not any(counts):
        return None
    return (f'phone clients: {counts[0]} message(s) over the rate limit dropped, '
            f'{counts[1]} invalid refused, {counts[2]} state(s) not sent to slow '
            'clients (totals of the connected clients)')


def telemetry_wanted(paired: int, subscribed: bool, idle_since: float | None, now: float
                     ) -> tuple[bool, float | None]:
    """(keep or make the telemetry subscriptions, idle since) at wall time ``now`` [s].

    Subscribed while a client is paired and for ``TELEMETRY_LINGER_S`` after
    the last one left, so that a page reload does not lose them.
    """
    if paired > 0:
        return True, None
    idle_since = now if idle_since is None else idle_since
    return subscribed and now - idle_since < TELEMETRY_LINGER_S, idle_since
