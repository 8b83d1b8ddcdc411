"""phone_bridge node: the phone web page and its websocket, beside rclpy (docs/PHONE.md).

A ``websockets`` (asyncio) server runs in a thread of its own next to the
node's executor (:mod:`.phone_server`): ``GET /`` serves the page
(``share/ground_station_fsm/web``), ``/ws`` is the websocket of the JSON
protocol (:mod:`.phone_protocol`). The rules (pairing token, one pilot, rate
limits, deadman) are :mod:`.phone_core` and :mod:`.phone_web`; this node
carries out what they decide:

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

import dataclasses
import os
import secrets
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter

from ground_station_fsm import phone_core as core
from ground_station_fsm import phone_protocol as proto
from ground_station_fsm import phone_web as web
from ground_station_fsm.conversions import (
    fsm_command_msg,
    phone_command_msg,
    vehicle_state_fields,
)
from ground_station_fsm.phone_page import LOOPBACK, page_url
from ground_station_fsm.phone_server import (
    BridgeConfigError,
    PhoneServer,
    ServerConfig,
    load_pages,
    read_token,
    ssl_context,
)
from vaa_common.qos import CONTROL, LATCHED
from vaa_common.ros_params import declare, descriptor
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    FsmCommand,
    FsmState,
    LinkStatus,
    PhoneCommand,
    TrajectorySetpoint,
)

TELEMETRY_CHECK_S = 0.25   # [s] how soon the telemetry is subscribed after a client pairs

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
        config = self._declare()
        self.latest = _Latest()
        self.phone_pub = self.create_publisher(PhoneCommand, '/gs/phone/command', CONTROL)
        self.fsm_pub = self.create_publisher(FsmCommand, '/gs/fsm/command', CONTROL)
        self.create_subscription(FsmState, '/gs/fsm/state', self._on_fsm, LATCHED)
        # the telemetry the page shows is subscribed only while a client is paired: with
        # nobody on the page the bridge hears one 1 Hz topic (about 90 fewer callbacks/s)
        self._telemetry: list[Any] = []
        self._idle_since: float | None = time.monotonic()
        self.create_timer(TELEMETRY_CHECK_S, self._manage_telemetry)
        self.server = PhoneServer(self.core, config, self, self.get_logger())
        self.server.start()
        # a token of start.sh stays out of the logs; one drawn here is the only way to learn it
        shown = page_url(self.host, self.server.port, config.ssl is not None,
                         None if self.token_file else self.token)
        self.get_logger().info(
            f'phone page at {shown}' + (f' (pairing token in {self.token_file})'
                                        if self.token_file else ''))
        if self.host not in LOOPBACK:
            self.get_logger().warning(
                f'listening on {self.host}: any device on the network can reach the page '
                '(the pairing token still guards the controls)')

    def _declare(self) -> ServerConfig:
        """The parameters: the core's, the mapping's and the server's configuration."""
        self.host = declare(self, 'host', '127.0.0.1',
                            'interface to listen on: 127.0.0.1 (this machine only) or 0.0.0.0 '
                            '(the network: a phone)')
        port = self._declare_int('port', 8765, 'TCP port of the page and websocket; 0 = any '
                                 'free port (logged)', 0, 65535)
        self.token_file = declare(self, 'token_file', '',
                                  'file holding the pairing token (start.sh writes one per '
                                  'start); empty: a random token is drawn and logged')
        # an empty array has no type in YAML or on the command line: declare the type only
        self.declare_parameter('allowed_origins', Parameter.Type.STRING_ARRAY, descriptor(
            "extra Origin values accepted besides the page's own (e.g. "
            "https://192.168.1.5:8765)"))
        allowed_origins = list(self.get_parameter_or(
            'allowed_origins', Parameter('allowed_origins', value=[])).value or [])
        tls_cert = declare(self, 'tls_cert', '',
                           'PEM certificate: serve https/wss (phones give motion sensors to '
                           'secure pages only); with tls_key')
        tls_key = declare(self, 'tls_key', '', 'PEM private key of tls_cert')
        state_rate = declare(self, 'state_rate', 10.0, '[Hz] vehicle state sent to the page',
                             1.0, 20.0)
        web_root = declare(self, 'web_root', '',
                           'folder of index.html, app.js, style.css; empty: the installed '
                           'share/ground_station_fsm/web')
        mapping = {name: declare(self, name, default, MAPPING_DOC[name],
                                 *proto.PhoneMapping.RANGES[name])
                   for name, default in dataclasses.asdict(proto.PhoneMapping()).items()}
        bridge = {name: self._declare_int(name, default, BRIDGE_DOC[name],
                                          *core.BridgeParams.RANGES[name])
                  if isinstance(default, int) else
                  declare(self, name, default, BRIDGE_DOC[name], *core.BridgeParams.RANGES[name])
                  for name, default in dataclasses.asdict(core.BridgeParams()).items()}
        self.token = read_token(self.token_file) if self.token_file else \
            secrets.token_urlsafe(12)
        try:
            self.core = core.BridgeCore(self.token, proto.PhoneMapping(**mapping),
                                        core.BridgeParams(**bridge))
        except ValueError as error:
            raise BridgeConfigError(str(error)) from None
        tls = ssl_context(tls_cert, tls_key)
        root = Path(web_root) if web_root else _installed_web_root()
        return ServerConfig(self.host, port, tls, web.clean_origins(allowed_origins),
                            load_pages(root), state_rate)

    def _declare_int(self, name: str, default: int, text: str, low: int, high: int) -> int:
        """An integer parameter whose range keeps its step of 1."""
        return declare(self, name, default, text, low, high, step=1)

    # ------------------------------------------------------------ ROS side (executor)

    def _on_fsm(self, msg: FsmState) -> None:
        self.latest.fsm = msg

    def _manage_telemetry(self) -> None:
        """Timer (executor thread): subscribe the telemetry while clients are paired."""
        wanted, self._idle_since = web.telemetry_wanted(
            self.server.paired, bool(self._telemetry), self._idle_since, time.monotonic())
        if wanted and not self._telemetry:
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
        elif not wanted and self._telemetry:
            for subscription in self._telemetry:
                self.destroy_subscription(subscription)
            self._telemetry = []
            self.latest.estimate = self.latest.status = self.latest.link = None
            self.latest.setpoint = None

    # ------------------------------------------------------------ server hooks (its thread)

    def publish(self, action: core.Publish) -> None:
        """The pilot's velocity command on /gs/phone/command."""
        self.phone_pub.publish(phone_command_msg(action, self.get_clock().now().to_msg()))

    def request(self, action: core.Request) -> None:
        """A button's state request on /gs/fsm/command."""
        self.fsm_pub.publish(fsm_command_msg(action, self.get_clock().now().to_msg()))

    def fsm_state(self) -> int | None:
        """The FSM's latest state code."""
        fsm = self.latest.fsm
        return None if fsm is None else int(fsm.state)

    def state_message(self) -> dict[str, Any]:
        """The ``state`` message from the newest inputs (docs/PHONE.md lists its fields)."""
        now_ns = self.get_clock().now().nanoseconds
        latest = self.latest
        return {'type': 'state', 't': now_ns * 1e-9, 'pilot': self.core.pilot_name(),
                'clients': len(self.core.paired_clients()),
                'deadman': self.core.deadman_active(),
                **vehicle_state_fields(latest.fsm, latest.estimate, latest.status, latest.link,
                                       latest.setpoint, now_ns)}

    def crashed(self, error: BaseException) -> None:
        """The server failed: a bridge without its server must not look alive (exit 1)."""
        if not self.context.ok():
            return                  # shutting down: a publish raced the context's end
        self.get_logger().error(f'phone server failed: {error!r}; stopping the node')
        self.exit_code = 1
        self.context.try_shutdown()

    def destroy_node(self) -> None:
        """Stop the server (closing every connection) before the node goes."""
        self.server.stop()
        super().destroy_node()


def _installed_web_root() -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory('ground_station_fsm')) / 'web'


NODE_CLASS = PhoneBridgeNode  # the class a process group (vaa_launch.ros_container) builds


def main(args: list[str] | None = None) -> None:
    """Run the bridge until SIGINT; exit code 2 on a bad parameter or a port in use."""
    from vaa_common.ros_node import run_node

    os.environ.setdefault('PYTHONUNBUFFERED', '1')
    run_node(PhoneBridgeNode, 'phone_bridge', args, config_errors=(BridgeConfigError,))


if __name__ == '__main__':
    main()
