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

import functools
import os
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter

from ground_station_fsm import conversions as cv
from ground_station_fsm import phone_core as core
from ground_station_fsm import phone_web as web
from ground_station_fsm.phone_page import LOOPBACK, page_url
from ground_station_fsm.phone_server import (
    ALLOWED_ORIGINS_DOC,
    SERVER_PARAMETERS,
    BridgeConfigError,
    PhoneServer,
    configure,
)
from vaa_common.qos import CONTROL, LATCHED
from vaa_common.ros_params import declare_table, descriptor
from vaa_msgs import msg as vm

TELEMETRY_CHECK_S = 0.25   # [s] how soon the telemetry is subscribed after a client pairs
#: what the page shows, subscribed while a client is paired: (field of cv.PhoneTelemetry,
#: type, topic, raw: decoded only when a state goes out)
TELEMETRY = (('estimate', vm.EstimatorState, '/gs/estimator/state', False),
             ('status', vm.ControllerStatus, '/gs/control/status', False),
             ('link', vm.LinkStatus, '/gs/link/status', False),
             ('setpoint', vm.TrajectorySetpoint, '/gs/setpoint', True))


class PhoneBridgeNode(Node):
    """Websocket + web page server for the phone; publishes PhoneCommand and FsmCommand."""

    def __init__(self, **node_options: Any) -> None:
        """Declare the parameters, create the ROS interfaces, start the server thread."""
        super().__init__('phone_bridge', **node_options)
        values = declare_table(self, SERVER_PARAMETERS + core.PARAMETERS, integer_step=1)
        # an empty array has no type in YAML or on the command line: declare the type only
        self.declare_parameter('allowed_origins', Parameter.Type.STRING_ARRAY,
                               descriptor(ALLOWED_ORIGINS_DOC))
        origins = list(self.get_parameter_or(
            'allowed_origins', Parameter('allowed_origins', value=[])).value or [])
        bridge = configure(values, origins, _installed_web_root)   # BridgeConfigError: exit 2
        self.core, self.token, self.host = bridge.core, bridge.token, bridge.config.host
        self.latest = cv.PhoneTelemetry()
        self.phone_pub = self.create_publisher(vm.PhoneCommand, '/gs/phone/command', CONTROL)
        self.fsm_pub = self.create_publisher(vm.FsmCommand, '/gs/fsm/command', CONTROL)
        self.create_subscription(vm.FsmState, '/gs/fsm/state',
                                 functools.partial(setattr, self.latest, 'fsm'), LATCHED)
        # with nobody on the page the bridge hears one 1 Hz topic (about 90 fewer callbacks/s)
        self._telemetry: list[Any] = []
        self._idle_since: float | None = time.monotonic()
        self.create_timer(TELEMETRY_CHECK_S, self._manage_telemetry)
        self.server = PhoneServer(self.core, bridge.config, self, self.get_logger())
        self.server.start()
        # a token of start.sh stays out of the logs; one drawn here is the only way to learn it
        shown = page_url(self.host, self.server.port, bridge.config.ssl is not None,
                         None if bridge.token_file else self.token)
        self.get_logger().info(f'phone page at {shown}' + (
            f' (pairing token in {bridge.token_file})' if bridge.token_file else ''))
        if self.host not in LOOPBACK:
            self.get_logger().warning(
                f'listening on {self.host}: any device on the network can reach the page '
                '(the pairing token still guards the controls)')

    def _manage_telemetry(self) -> None:
        """Timer (executor thread): subscribe the telemetry while clients are paired."""
        wanted, self._idle_since = web.telemetry_wanted(
            self.server.paired, bool(self._telemetry), self._idle_since, time.monotonic())
        if wanted and not self._telemetry:
            self._telemetry = [
                self.create_subscription(kind, topic, functools.partial(setattr, self.latest,
                                                                        name), CONTROL, raw=raw)
                for name, kind, topic, raw in TELEMETRY]
        elif not wanted and self._telemetry:
            for subscription in self._telemetry:
                self.destroy_subscription(subscription)
            self._telemetry = []
            for name, *_ in TELEMETRY:
                setattr(self.latest, name, None)

    # ------------------------------------------------------------ server hooks (its thread)

    def publish(self, action: core.Publish) -> None:
        """The pilot's velocity command on /gs/phone/command."""
        self.phone_pub.publish(cv.phone_command_msg(action, self.get_clock().now().to_msg()))

    def request(self, action: core.Request) -> None:
        """A button's state request on /gs/fsm/command."""
        self.fsm_pub.publish(cv.fsm_command_msg(action, self.get_clock().now().to_msg()))

    def fsm_state(self) -> int | None:
        """The FSM's latest state code."""
        fsm = self.latest.fsm
        return None if fsm is None else int(fsm.state)

    def state_message(self) -> dict[str, Any]:
        """The ``state`` message from the newest inputs (docs/PHONE.md lists its fields)."""
        return cv.phone_state_message(self.core, self.latest, self.get_clock().now().nanoseconds)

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
