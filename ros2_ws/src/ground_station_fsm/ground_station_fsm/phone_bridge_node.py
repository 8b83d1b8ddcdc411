"""phone_bridge node: the phone web page and its websocket, beside rclpy (docs/PHONE.md).

A ``websockets`` (asyncio) server runs in a thread of its own next to the
node's executor: ``GET /`` serves the page (``share/ground_station_fsm/web``),
``/ws`` is the websocket of the JSON protocol (:mod:`.phone_protocol`). The
rules (pairing token, one pilot, rate limits, deadman) are
:mod:`.phone_core`; this node carries out what the core decides:

* publishes /gs/phone/command (vaa_msgs/PhoneCommand, CONTROL): the pilot's
  velocity in {C}, at most ``max_command_rate`` Hz, zero velocity from the deadman;
* publishes /gs/fsm/command (vaa_msgs/FsmCommand, CONTROL): the buttons
  (take off 1, hover 2, land 3, phone 17), hover when the pilot leaves in 17;
* subscribes /gs/fsm/state (FsmState, LATCHED), /gs/estimator/state
  (EstimatorState, 10 Hz over the radio), /gs/control/status (ControllerStatus),
  /gs/link/status (LinkStatus) and /gs/setpoint (TrajectorySetpoint, raw: decoded
  only when a state goes out), and sends ``state`` at ``state_rate`` Hz to every
  paired client.

Security: the pairing token comes from ``token_file`` (start.sh writes a new
random one, mode 0600, at every start) or is drawn at start-up and logged; an
Origin header must be the page's own origin or one of ``allowed_origins``
(browsers always send it; clients without one, such as scripts, are let
through to the token check); ``host`` defaults to loopback; ``tls_cert`` and
``tls_key`` turn on https/wss. Frames over 4 KiB close the connection (1009);
no permessage-deflate (no compression bombs). The executor never waits on a
socket: ROS callbacks store the latest messages, the asyncio thread reads them.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import mimetypes
import os
import secrets
import ssl
import threading
import time
from dataclasses import dataclass
from http import HTTPStatus
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from ground_station_fsm import phone_core as core
from ground_station_fsm import phone_protocol as proto
from ground_station_fsm.phone_page import LOOPBACK, page_url
from ground_station_fsm.trajectories import rotate_z
from vaa_common.qos import CONTROL, LATCHED
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    FsmCommand,
    FsmState,
    LinkStatus,
    PhoneCommand,
    TrajectorySetpoint,
)

#: files the page is made of (anything else is 404)
WEB_FILES = ('index.html', 'app.js', 'style.css')
SEND_TIMEOUT_S = 5.0        # a client whose socket takes longer to drain is dropped
TELEMETRY_CHECK_S = 0.25   # [s] how soon the telemetry is subscribed after a client pairs
TELEMETRY_LINGER_S = 10.0  # [s] kept that long after the last client left (a reload)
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


def _float(description: str, low: float, high: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True,
                               floating_point_range=[FloatingPointRange(from_value=low,
                                                                        to_value=high)])


def _int(description: str, low: int, high: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True,
                               integer_range=[IntegerRange(from_value=low, to_value=high,
                                                           step=1)])


MAPPING_DOC = {
    'deadzone': '[rad] phone tilt (and twist) below this is zero',
    'full_tilt': '[rad] tilt at which the speed reaches max_speed',
    'max_speed': '[m/s] horizontal speed limit in the pilot frame {C}',
    'max_climb': '[m/s] vertical speed limit',
    'max_yaw_rate': '[rad/s] yaw rate limit',
}
BRIDGE_DOC = {
    'deadman_timeout': '[s] no valid control from the pilot for this long: zero velocity',
    'deadman_period': '[s] period of the deadman zero-velocity commands',
    'auth_timeout': '[s] a connection that has not paired by then is closed',
    'max_message_rate': '[1/s] messages per client per second; more are dropped, counted',
    'burst': '[-] messages a client may send at once above max_message_rate',
    'max_error_rate': '[1/s] error replies per client per second',
    'max_command_rate': '[Hz] highest rate of /gs/phone/command',
    'max_clients': '[-] connections at once (pilot and viewers)',
}


@dataclass
class _Latest:
    """The newest ROS inputs, written by the executor, read by the asyncio thread."""

    fsm: FsmState | None = None
    estimate: EstimatorState | None = None
    status: ControllerStatus | None = None
    link: LinkStatus | None = None
    setpoint: bytes | None = None


class PhoneBridgeNode(Node):
    """Websocket + web page server for the phone; publishes PhoneCommand and FsmCommand."""

    def __init__(self, **node_options: Any) -> None:
        """Declare the parameters, create the ROS interfaces, start the server thread."""
        super().__init__('phone_bridge', **node_options)
        self._declare()
        self.latest = _Latest()
        self.phone_pub = self.create_publisher(PhoneCommand, '/gs/phone/command', CONTROL)
        self.fsm_pub = self.create_publisher(FsmCommand, '/gs/fsm/command', CONTROL)
        self.create_subscription(FsmState, '/gs/fsm/state', self._on_fsm, LATCHED)
        # the telemetry the page shows is subscribed only while a client is paired: with
        # nobody on the page the bridge hears one 1 Hz topic (about 90 fewer callbacks/s)
        self._telemetry: list[Any] = []
        self.paired = 0          # paired clients: written by the asyncio thread, read here
        self._idle_since: float | None = time.monotonic()
        self.create_timer(TELEMETRY_CHECK_S, self._manage_telemetry)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self.url = ''
        self._thread = threading.Thread(target=self._serve_thread, name='phone_bridge_ws',
                                        daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise BridgeConfigError(f'the websocket server did not start in {START_TIMEOUT_S:g} s')
        if self._failure is not None:
            raise BridgeConfigError(f'cannot serve on {self.host}:{self.port}: '
                                    f'{self._failure}') from None
        # a token of start.sh stays out of the logs; one drawn here is the only way to learn it
        shown = page_url(self.host, self.port, self.ssl is not None,
                         None if self.token_file else self.token)
        self.get_logger().info(
            f'phone page at {shown}' + (f' (pairing token in {self.token_file})'
                                        if self.token_file else ''))
        if self.host not in LOOPBACK:
            self.get_logger().warning(
                f'listening on {self.host}: any device on the network can reach the page '
                '(the pairing token still guards the controls)')

    # ------------------------------------------------------------ parameters

    def _declare(self) -> None:
        d = self.declare_parameter
        self.host = d('host', '127.0.0.1', ParameterDescriptor(
            description='interface to listen on: 127.0.0.1 (this machine only) or 0.0.0.0 '
                        '(the network: a phone)', read_only=True)).value
        self.port = d('port', 8765, _int('TCP port of the page and websocket; 0 = any free '
                                         'port (logged)', 0, 65535)).value
        self.token_file = d('token_file', '', ParameterDescriptor(
            description='file holding the pairing token (start.sh writes one per start); '
                        'empty: a random token is drawn and logged', read_only=True)).value
        # an empty array has no type in YAML or on the command line: declare the type only
        d('allowed_origins', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="extra Origin values accepted besides the page's own (e.g. "
                        "https://192.168.1.5:8765)", read_only=True))
        self.allowed_origins = list(self.get_parameter_or(
            'allowed_origins', Parameter('allowed_origins', value=[])).value or [])
        self.tls_cert = d('tls_cert', '', ParameterDescriptor(
            description='PEM certificate: serve https/wss (phones give motion sensors to '
                        'secure pages only); with tls_key', read_only=True)).value
        self.tls_key = d('tls_key', '', ParameterDescriptor(
            description='PEM private key of tls_cert', read_only=True)).value
        self.state_rate = d('state_rate', 10.0, _float('[Hz] vehicle state sent to the page',
                                                       1.0, 20.0)).value
        self.web_root = d('web_root', '', ParameterDescriptor(
            description='folder of index.html, app.js, style.css; empty: the installed '
                        'share/ground_station_fsm/web', read_only=True)).value
        mapping = {}
        for name, default in dataclasses.asdict(proto.PhoneMapping()).items():
            low, high = proto.PhoneMapping.RANGES[name]
            mapping[name] = d(name, default, _float(MAPPING_DOC[name], low, high)).value
        bridge = {}
        for name, default in dataclasses.asdict(core.BridgeParams()).items():
            low, high = core.BridgeParams.RANGES[name]
            desc = (_int(BRIDGE_DOC[name], low, high) if isinstance(default, int)
                    else _float(BRIDGE_DOC[name], low, high))
            bridge[name] = d(name, default, desc).value
        self.token = self._read_token()
        try:
            self.core = core.BridgeCore(self.token, proto.PhoneMapping(**mapping),
                                        core.BridgeParams(**bridge))
        except ValueError as error:
            raise BridgeConfigError(str(error)) from None
        self.ssl = self._ssl_context()
        self.allowed_origins = [o.rstrip('/') for o in self.allowed_origins if o]
        root = Path(self.web_root) if self.web_root else _installed_web_root()
        self.pages = {}
        for name in WEB_FILES:
            path = root / name
            if not path.is_file():
                raise BridgeConfigError(f'web_root {root}: {name} is missing')
            kind = mimetypes.guess_type(name)[0] or 'application/octet-stream'
            self.pages['/' + name] = (path.read_bytes(), kind + '; charset=utf-8')
        self.pages['/'] = self.pages['/index.html']

    def _read_token(self) -> str:
        if not self.token_file:
            return secrets.token_urlsafe(12)
        try:
            token = Path(self.token_file).read_text(encoding='utf-8').strip()
        except OSError as error:
            raise BridgeConfigError(f'token_file {self.token_file}: {error.strerror}') from None
        if not 8 <= len(token) <= proto.MAX_TOKEN_CHARS or not token.isprintable():
            raise BridgeConfigError(f'token_file {self.token_file}: a token is 8 to '
                                    f'{proto.MAX_TOKEN_CHARS} printable characters')
        return token

    def _ssl_context(self) -> ssl.SSLContext | None:
        if not self.tls_cert and not self.tls_key:
            return None
        if not (self.tls_cert and self.tls_key):
            raise BridgeConfigError('tls_cert and tls_key go together')
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        try:
            context.load_cert_chain(self.tls_cert, self.tls_key)
        except (OSError, ssl.SSLError) as error:
            raise BridgeConfigError(f'tls_cert/tls_key: {error}') from None
        return context

    # ------------------------------------------------------------ ROS side (executor)

    def _on_fsm(self, msg: FsmState) -> None:
        self.latest.fsm = msg

    def _manage_telemetry(self) -> None:
        """Timer (executor thread): subscribe the telemetry while clients are paired."""
        wanted = self.paired > 0
        now = time.monotonic()
        if wanted:
            self._idle_since = None
            if not self._telemetry:
                store = self.latest
                self._telemetry = [
                    self.create_subscription(EstimatorState, '/gs/estimator/state',
                                             lambda m: setattr(store, 'estimate', m), CONTROL),
                    self.create_subscription(ControllerStatus, '/gs/control/status',
                                             lambda m: setattr(store, 'status', m), CONTROL),
                    self.create_subscription(LinkStatus, '/gs/link/status',
                                             lambda m: setattr(store, 'link', m), CONTROL),
                    self.create_subscription(TrajectorySetpoint, '/gs/setpoint',
                                             lambda m: setattr(store, 'setpoint', m), CONTROL,
                                             raw=True)]
            return
        if self._idle_since is None:
            self._idle_since = now
        if self._telemetry and now - self._idle_since >= TELEMETRY_LINGER_S:
            for subscription in self._telemetry:
                self.destroy_subscription(subscription)
            self._telemetry = []
            self.latest.estimate = self.latest.status = self.latest.link = None
            self.latest.setpoint = None

    def _publish(self, action: core.Publish) -> None:
        msg = PhoneCommand()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.mode = PhoneCommand.MODE_VELOCITY
        c = action.command
        msg.velocity.x, msg.velocity.y, msg.velocity.z = c.velocity_c
        msg.yaw, msg.yaw_rate, msg.yaw_lock = c.yaw, c.yaw_rate, c.yaw_lock
        msg.client_id, msg.seq = action.client_id, action.seq
        self.phone_pub.publish(msg)

    def _request(self, action: core.Request) -> None:
        msg = FsmCommand()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.state, msg.source = action.state, action.source
        self.fsm_pub.publish(msg)

    def state_message(self) -> dict[str, Any]:
        """The ``state`` message from the newest inputs (docs/PHONE.md lists its fields)."""
        latest = self.latest
        out: dict[str, Any] = {'type': 'state', 't': self.get_clock().now().nanoseconds * 1e-9,
                               'pilot': self.core.pilot_name(),
                               'clients': len(self.core.paired_clients()),
                               'deadman': self.core.deadman_active()}
        fsm = latest.fsm
        out['fsm'] = None if fsm is None else {
            'state': fsm.state, 'name': fsm.name, 'message': fsm.message,
            'accepted_from': fsm.accepted_from}
        yaw = None
        est = latest.estimate
        if est is not None:
            q = est.attitude
            roll, pitch, yaw = _rpy(q.w, q.x, q.y, q.z)
            v = est.velocity_world
            out['estimate'] = {
                'status': est.status, 'aiding': est.inertial_aiding,
                'position_ned': _xyz(est.position_world), 'velocity_ned': [v.x, v.y, v.z],
                'velocity_c': _to_c(v.x, v.y, v.z, yaw), 'rpy': [roll, pitch, yaw],
                'age': _age(self, est.header.stamp)}
        else:
            out['estimate'] = None
        status = latest.status
        out['vehicle'] = None if status is None else {
            'armed': status.armed, 'landed': status.landed, 'failsafe': status.failsafe,
            'mode': status.mode, 'message': status.message}
        link = latest.link
        out['link'] = None if link is None else {
            'up': link.link_up, 'mocap_rate': link.mocap_rate, 'latency': link.mean_latency,
            'lost': link.dropped_loss + link.dropped_link_down}
        out['desired'] = None
        if latest.setpoint is not None:
            sp = deserialize_message(latest.setpoint, TrajectorySetpoint)
            if sp.mode in (TrajectorySetpoint.MODE_VELOCITY,
                           TrajectorySetpoint.MODE_POSITION_VELOCITY):
                v = sp.velocity
                vc = (_to_c(v.x, v.y, v.z, yaw) if sp.frame == TrajectorySetpoint.FRAME_WORLD
                      and yaw is not None else [v.x, v.y, v.z])
                out['desired'] = {'velocity_c': vc, 'yaw': sp.yaw}
            else:
                out['desired'] = {'velocity_c': [0.0, 0.0, 0.0], 'yaw': sp.yaw}
        return out

    # ------------------------------------------------------------ asyncio side

    def _serve_thread(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as error:    # reported to __init__, or ends the node
            if not self._ready.is_set():
                self._failure = error
                self._ready.set()
                return
            if not self.context.ok():
                return                  # shutting down: a publish raced the context's end
            # a bridge without its server must not look alive: the process exits with 1
            self.get_logger().error(f'phone server failed: {error!r}; stopping the node')
            self.exit_code = 1
            self.context.try_shutdown()

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        self._conns: dict[int, Any] = {}
        self._outbox: dict[int, asyncio.Queue] = {}
        self.skipped = 0
        async with serve(self._handler, self.host, self.port, ssl=self.ssl,
                         process_request=self._http, compression=None,
                         max_size=proto.MAX_MESSAGE_BYTES, max_queue=16,
                         ping_interval=PING_S, ping_timeout=PING_S, close_timeout=2.0,
                         server_header=None, logger=_WEBSOCKETS_LOG) as server:
            sock = next(iter(server.sockets))
            self.port = sock.getsockname()[1]
            self.url = page_url(self.host, self.port, self.ssl is not None)
            self._ready.set()
            await self._ticker()

    async def _ticker(self) -> None:
        """Deadman, pending commands and the state broadcast, on the wall clock."""
        assert self._stop is not None
        period_state = 1.0 / self.state_rate
        next_state = next_stats = time.monotonic()
        reported = (0, 0, 0)
        while not self._stop.is_set():
            c = self.core
            if c.pilot is not None:
                period = 1.0 / c.params.max_command_rate
            elif c.clients:
                period = period_state
            else:
                period = 0.5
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
                        text = proto.encode(self.state_message())
                    except Exception as error:      # one odd message must not end the server
                        self.get_logger().error(f'vehicle state not sent: {error!r}',
                                                throttle_duration_sec=10.0)
                        continue
                    for client in clients:
                        self._enqueue(client.number, text, droppable=True)
            if now >= next_stats:
                next_stats = now + STATS_PERIOD_S
                counts = (sum(x.dropped for x in c.clients.values()),
                          sum(x.refused for x in c.clients.values()), self.skipped)
                if counts != reported and any(counts):
                    self.get_logger().warning(
                        f'phone clients: {counts[0]} message(s) over the rate limit dropped, '
                        f'{counts[1]} invalid refused, {counts[2]} state(s) not sent to slow '
                        'clients (totals of the connected clients)')
                reported = counts

    def _sync_fsm(self) -> None:
        fsm = self.latest.fsm
        self.core.fsm_state = None if fsm is None else int(fsm.state)

    def _apply(self, actions: list[core.Action]) -> None:
        for action in actions:
            if isinstance(action, core.Send):
                self._enqueue(action.client, proto.encode(action.message))
            elif isinstance(action, core.Publish):
                self._publish(action)
            elif isinstance(action, core.Request):
                self._request(action)
            elif isinstance(action, core.Close):   # after what was queued before it
                self._enqueue(action.client, (action.code, action.reason))
        for line in self.core.notices:
            self.get_logger().info(line)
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
                self.get_logger().warning(f'phone client {number} does not read: dropped')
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
        self._conns[number], self._outbox[number] = conn, queue
        writer = asyncio.ensure_future(self._writer(number, conn, queue))
        try:
            async for frame in conn:
                self._sync_fsm()
                self._apply(self.core.receive(number, frame, time.monotonic()))
        except Exception as error:   # a protocol error of the socket: the connection ends
            if not _closed_error(error):
                self.get_logger().warning(f'phone client {number}: {error!r}')
        finally:
            writer.cancel()
            self._conns.pop(number, None)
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
            if origin is not None and not self._origin_ok(origin, request.headers.get('Host')):
                self.get_logger().warning(f'refused a websocket from origin {origin!r}')
                return conn.respond(HTTPStatus.FORBIDDEN, 'origin not allowed\n')
            return None
        page = self.pages.get(path)
        if page is None:
            return conn.respond(HTTPStatus.NOT_FOUND, 'not found\n')
        body, kind = page
        headers = Headers([
            ('Content-Type', kind), ('Content-Length', str(len(body))),
            ('Cache-Control', 'no-store'), ('X-Content-Type-Options', 'nosniff'),
            ('Referrer-Policy', 'no-referrer'),
            ('Content-Security-Policy', "default-src 'self'; connect-src 'self'; "
                                        "img-src 'self' data:; frame-ancestors 'none'")])
        return Response(200, 'OK', headers, body)

    def _origin_ok(self, origin: str, host: str | None) -> bool:
        origin = origin.rstrip('/')
        scheme = 'https' if self.ssl else 'http'
        return (host is not None and origin == f'{scheme}://{host}') or \
            origin in self.allowed_origins

    # ------------------------------------------------------------ teardown

    def destroy_node(self) -> None:
        """Stop the server (closing every connection) before the node goes."""
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and self._thread.is_alive():
            loop.call_soon_threadsafe(stop.set)
            self._thread.join(3.0)
        super().destroy_node()


def _closed_error(error: Exception) -> bool:
    from websockets.exceptions import ConnectionClosed

    return isinstance(error, ConnectionClosed)


def _installed_web_root() -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory('ground_station_fsm')) / 'web'


def _xyz(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


def _rpy(w: float, x: float, y: float, z: float) -> list[float]:
    """Roll, pitch, yaw [rad] (ZYX) of the FRD->NED quaternion."""
    from transforms3d.euler import quat2euler

    yaw, pitch, roll = quat2euler((w, x, y, z), 'rzyx')
    return [roll, pitch, yaw]


def _to_c(vn: float, ve: float, vd: float, yaw: float | None) -> list[float]:
    """NED velocity -> {C} (forward, right, down): the FSM's rotate_z, inverted."""
    if yaw is None:
        return [vn, ve, vd]
    return [float(x) for x in rotate_z(-yaw, (vn, ve, vd))]


def _age(node: Node, stamp: Any) -> float:
    now = node.get_clock().now().nanoseconds
    return (now - (stamp.sec * 1_000_000_000 + stamp.nanosec)) * 1e-9


NODE_CLASS = PhoneBridgeNode  # the class a process group (vaa_launch.ros_container) builds


def main(args: list[str] | None = None) -> None:
    """Run the bridge until SIGINT; exit code 2 on a bad parameter or a port in use."""
    from vaa_common.ros_node import run_node

    os.environ.setdefault('PYTHONUNBUFFERED', '1')
    run_node(PhoneBridgeNode, 'phone_bridge', args, config_errors=(BridgeConfigError,))


if __name__ == '__main__':
    main()
