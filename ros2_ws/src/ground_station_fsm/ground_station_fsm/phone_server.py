"""The phone bridge's web server: the page and its websocket, in a thread of its own (no ROS).

A ``websockets`` (asyncio) server: ``GET /`` serves the page, ``/ws`` is the
websocket of the JSON protocol (:mod:`.phone_protocol`). The rules (pairing
token, one pilot, rate limits, deadman) are :mod:`.phone_core`, the web-side
ones :mod:`.phone_web`; this module carries out what they decide and hands
ROS work to the node through :class:`Hooks`. Frames over 4 KiB close the
connection (1009); no permessage-deflate (no compression bombs). The server
never blocks the node's executor: the node stores the latest messages, the
asyncio thread reads them.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import mimetypes
import secrets
import ssl
import threading
import time
from collections.abc import Callable, Mapping
from http import HTTPStatus
from pathlib import Path
from typing import Any, Protocol

from ground_station_fsm import phone_core as core
from ground_station_fsm import phone_protocol as proto
from ground_station_fsm import phone_web as web
from ground_station_fsm.phone_page import page_url

SEND_TIMEOUT_S = 5.0        # a client whose socket takes longer to drain is dropped
START_TIMEOUT_S = 10.0
PING_S = 5.0                # keepalive: a client that answers no ping for 5 s is dropped
OUTBOX_LIMIT = 32           # messages waiting for a slow client; beyond: dropped, counted
STATS_PERIOD_S = 10.0       # how often drop/refusal counters are logged (when they moved)

#: websockets' logger: handshake failures of scanners and bad clients are not news
_WEBSOCKETS_LOG = logging.getLogger('vaa.phone_bridge.websockets')
_WEBSOCKETS_LOG.setLevel(logging.CRITICAL)
_WEBSOCKETS_LOG.propagate = False


class BridgeConfigError(ValueError):
    """A parameter of the bridge that cannot work (bad TLS pair, unreadable token file...)."""


class Hooks(Protocol):
    """What the server needs of the node (called from the server's thread)."""

    def publish(self, action: core.Publish) -> None:
        """Publish a phone velocity command."""

    def request(self, action: core.Request) -> None:
        """Publish an FSM state request."""

    def fsm_state(self) -> int | None:
        """The FSM's latest state code, None before the first."""

    def state_message(self) -> dict[str, Any]:
        """The ``state`` message for the page."""

    def crashed(self, error: BaseException) -> None:
        """The server failed after its start: the node must stop."""


@dataclasses.dataclass
class ServerConfig:
    """Where and how to serve: address, TLS, accepted Origins, page files, state rate [Hz]."""

    host: str
    port: int
    ssl: ssl.SSLContext | None
    allowed_origins: list[str]
    pages: dict[str, tuple[bytes, str]]
    state_rate: float


#: the server's parameters: (name, default, text, low, high); the rules' are phone_core's
SERVER_PARAMETERS: tuple[tuple[str, Any, str, Any, Any], ...] = (
    ('host', '127.0.0.1', 'interface to listen on: 127.0.0.1 (this machine only) or 0.0.0.0 '
     '(the network: a phone)', None, None),
    ('port', 8765, 'TCP port of the page and websocket; 0 = any free port (logged)', 0, 65535),
    ('token_file', '', 'file holding the pairing token (start.sh writes one per start); '
     'empty: a random token is drawn and logged', None, None),
    ('tls_cert', '', 'PEM certificate: serve https/wss (phones give motion sensors to secure '
     'pages only); with tls_key', None, None),
    ('tls_key', '', 'PEM private key of tls_cert', None, None),
    ('state_rate', 10.0, '[Hz] vehicle state sent to the page', 1.0, 20.0),
    ('web_root', '', 'folder of index.html, app.js, style.css; empty: the installed '
     'share/ground_station_fsm/web', None, None),
)
#: the one parameter of no fixed type in YAML or on the command line when empty
ALLOWED_ORIGINS_DOC = ("extra Origin values accepted besides the page's own (e.g. "
                       'https://192.168.1.5:8765)')


@dataclasses.dataclass(frozen=True)
class Bridge:
    """What the parameters make: the pairing token, the rules' core, the server's config."""

    token: str
    token_file: str             # '' when the token was drawn here (then it is logged)
    core: core.BridgeCore
    config: ServerConfig


def configure(values: Mapping[str, Any], allowed_origins: list[str],
              installed_web_root: Callable[[], Path]) -> Bridge:
    """The bridge of the parameter values by name.

    ``values``: :data:`SERVER_PARAMETERS` and ``phone_core.PARAMETERS``;
    ``installed_web_root()`` is asked for the page's folder when ``web_root`` is empty.

    Raises:
        BridgeConfigError: a value that cannot work (names the parameter).
    """
    token_file = str(values['token_file'])
    token = read_token(token_file) if token_file else secrets.token_urlsafe(12)
    try:
        bridge = core.bridge_of_values(token, values)
    except ValueError as error:
        raise BridgeConfigError(str(error)) from None
    tls = ssl_context(str(values['tls_cert']), str(values['tls_key']))
    web_root = str(values['web_root'])
    root = Path(web_root) if web_root else installed_web_root()
    return Bridge(token, token_file, bridge, ServerConfig(
        str(values['host']), int(values['port']), tls, web.clean_origins(allowed_origins),
        load_pages(root), float(values['state_rate'])))


def read_token(token_file: str) -> str:
    """The pairing token in ``token_file`` (BridgeConfigError when unusable)."""
    try:
        token = Path(token_file).read_text(encoding='utf-8').strip()
    except OSError as error:
        raise BridgeConfigError(f'token_file {token_file}: {error.strerror}') from None
    problem = web.token_problem(token)
    if problem is not None:
        raise BridgeConfigError(f'token_file {token_file}: {problem}')
    return token


def ssl_context(tls_cert: str, tls_key: str) -> ssl.SSLContext | None:
    """The TLS context of a PEM certificate and key; None when neither is given."""
    if not tls_cert and not tls_key:
        return None
    if not (tls_cert and tls_key):
        raise BridgeConfigError('tls_cert and tls_key go together')
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        context.load_cert_chain(tls_cert, tls_key)
    except (OSError, ssl.SSLError) as error:
        raise BridgeConfigError(f'tls_cert/tls_key: {error}') from None
    return context


def load_pages(root: Path) -> dict[str, tuple[bytes, str]]:
    """URL path -> (body, content type) of the page's files in ``root``; ``/`` is index.html."""
    pages = {}
    for name in web.WEB_FILES:
        path = root / name
        if not path.is_file():
            raise BridgeConfigError(f'web_root {root}: {name} is missing')
        kind = mimetypes.guess_type(name)[0] or 'application/octet-stream'
        pages['/' + name] = (path.read_bytes(), kind + '; charset=utf-8')
    pages['/'] = pages['/index.html']
    return pages


class PhoneServer:
    """The asyncio thread: connections, their writers, the ticker (deadman, state broadcast)."""

    def __init__(self, bridge: core.BridgeCore, config: ServerConfig, hooks: Hooks,
                 log: Any) -> None:
        """``log``: a logger with ``info``/``warning``/``error`` (rclpy's: throttling kwargs)."""
        self.core, self.config, self.hooks, self.log = bridge, config, hooks, log
        self.port = config.port
        self.url = ''
        self.paired = 0          # paired clients: written by the asyncio thread, read by the node
        self.skipped = 0         # states not sent to slow clients
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._outbox: dict[int, asyncio.Queue] = {}
        self._thread = threading.Thread(target=self._serve_thread, name='phone_bridge_ws',
                                        daemon=True)

    def start(self) -> None:
        """Start serving; BridgeConfigError when the server cannot listen."""
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise BridgeConfigError(f'the websocket server did not start in {START_TIMEOUT_S:g} s')
        if self._failure is not None:
            raise BridgeConfigError(f'cannot serve on {self.config.host}:{self.config.port}: '
                                    f'{self._failure}') from None

    def stop(self) -> None:
        """Stop the server (closing every connection)."""
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and self._thread.is_alive():
            loop.call_soon_threadsafe(stop.set)
            self._thread.join(3.0)

    def _serve_thread(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as error:    # reported to start(), or ends the node
            if not self._ready.is_set():
                self._failure = error
                self._ready.set()
                return
            self.hooks.crashed(error)

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        c = self.config
        async with serve(self._handler, c.host, c.port, ssl=c.ssl,
                         process_request=self._http, compression=None,
                         max_size=proto.MAX_MESSAGE_BYTES, max_queue=16,
                         ping_interval=PING_S, ping_timeout=PING_S, close_timeout=2.0,
                         server_header=None, logger=_WEBSOCKETS_LOG) as server:
            sock = next(iter(server.sockets))
            self.port = sock.getsockname()[1]
            self.url = page_url(c.host, self.port, c.ssl is not None)
            self._ready.set()
            await self._ticker()

    async def _ticker(self) -> None:
        """Deadman, pending commands and the state broadcast, on the wall clock."""
        assert self._stop is not None
        period_state = 1.0 / self.config.state_rate
        next_state = next_stats = time.monotonic()
        reported = (0, 0, 0)
        while not self._stop.is_set():
            c = self.core
            period = web.tick_period(c.pilot is not None, bool(c.clients),
                                     c.params.max_command_rate, period_state)
            try:
                await asyncio.wait_for(self._stop.wait(), period)
            except TimeoutError:
                pass
            now = time.monotonic()
            self._sync_fsm()
            self._apply(c.tick(now))
            if now >= next_state:
                next_state = now + period_state
                clients = c.paired_clients()
                if clients:
                    try:
                        text = proto.encode(self.hooks.state_message())
                    except Exception as error:      # one odd message must not end the server
                        self.log.error(f'vehicle state not sent: {error!r}',
                                       throttle_duration_sec=10.0)
                        continue
                    for client in clients:
                        self._enqueue(client.number, text, droppable=True)
            if now >= next_stats:
                next_stats = now + STATS_PERIOD_S
                counts = (sum(x.dropped for x in c.clients.values()),
                          sum(x.refused for x in c.clients.values()), self.skipped)
                text = web.counters_text(counts, reported)
                if text is not None:
                    self.log.warning(text)
                reported = counts

    def _sync_fsm(self) -> None:
        self.core.fsm_state = self.hooks.fsm_state()

    def _apply(self, actions: list[core.Action]) -> None:
        for action in actions:
            if isinstance(action, core.Send):
                self._enqueue(action.client, proto.encode(action.message))
            elif isinstance(action, core.Publish):
                self.hooks.publish(action)
            elif isinstance(action, core.Request):
                self.hooks.request(action)
            elif isinstance(action, core.Close):   # after what was queued before it
                self._enqueue(action.client, (action.code, action.reason))
        for line in self.core.notices:
            self.log.info(line)
        self.core.notices.clear()
        self.paired = len(self.core.paired_clients())

    def _enqueue(self, number: int, text: str | tuple[int, str], droppable: bool = False
                 ) -> None:
        """Queue a message (or a ``(code, reason)`` close) for the client's writer."""
        queue = self._outbox.get(number)
        if queue is None:
            return
        if queue.full():
            self.skipped += 1
            if droppable:
                return
            queue.get_nowait()      # the oldest goes: a reply must not wait behind states
        queue.put_nowait(text)

    async def _writer(self, number: int, conn: Any, queue: asyncio.Queue) -> None:
        """Send the client's messages in order; a socket that does not drain is dropped."""
        while True:
            text = await queue.get()
            try:
                if isinstance(text, tuple):
                    await conn.close(*text)
                    return
                await asyncio.wait_for(conn.send(text), SEND_TIMEOUT_S)
            except TimeoutError:
                self.log.warning(f'phone client {number} does not read: dropped')
                conn.transport.abort()
                return
            except Exception:
                return

    async def _handler(self, conn: Any) -> None:
        number, _ = self.core.connect(time.monotonic())
        if number is None:
            await conn.close(core.CLOSE_TRY_AGAIN, 'too many clients')
            self._apply([])
            return
        queue: asyncio.Queue = asyncio.Queue(OUTBOX_LIMIT)
        self._outbox[number] = queue
        writer = asyncio.ensure_future(self._writer(number, conn, queue))
        try:
            async for frame in conn:
                self._sync_fsm()
                self._apply(self.core.receive(number, frame, time.monotonic()))
        except Exception as error:   # a protocol error of the socket: the connection ends
            if not _closed_error(error):
                self.log.warning(f'phone client {number}: {error!r}')
        finally:
            writer.cancel()
            self._outbox.pop(number, None)
            self._sync_fsm()
            self._apply(self.core.disconnect(number, time.monotonic()))

    def _http(self, conn: Any, request: Any) -> Any:
        """Serve the page; let /ws through to the websocket handshake after the Origin check."""
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        path = request.path.split('?', 1)[0]
        if path == '/ws':
            origin = request.headers.get('Origin')
            if origin is not None and not web.origin_allowed(
                    origin, request.headers.get('Host'), self.config.ssl is not None,
                    self.config.allowed_origins):
                self.log.warning(f'refused a websocket from origin {origin!r}')
                return conn.respond(HTTPStatus.FORBIDDEN, 'origin not allowed\n')
            return None
        page = self.config.pages.get(path)
        if page is None:
            return conn.respond(HTTPStatus.NOT_FOUND, 'not found\n')
        body, kind = page
        headers = Headers([('Content-Type', kind), ('Content-Length', str(len(body))),
                           *web.PAGE_HEADERS])
        return Response(200, 'OK', headers, body)


def _closed_error(error: Exception) -> bool:
    from websockets.exceptions import ConnectionClosed

    return isinstance(error, ConnectionClosed)
