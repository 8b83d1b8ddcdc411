"""Test node: prints every /gs/phone/command and /gs/fsm/command as one JSON line.

Each line has ``topic``, the message's fields and ``t``, the monotonic time of
arrival (CLOCK_MONOTONIC is one clock for every process of the machine, so a
test can measure the delay from its own send). Runs until SIGINT.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from vaa_common.qos import CONTROL
from vaa_msgs.msg import FsmCommand, PhoneCommand


def say(record: dict) -> None:
    """One JSON line on stdout, stamped with the arrival time."""
    record['t'] = time.monotonic()
    sys.stdout.write(json.dumps(record) + '\n')
    sys.stdout.flush()


class PhoneListener(Node):
    """Reports what the phone bridge publishes."""

    def __init__(self) -> None:
        super().__init__('phone_listener')
        phone = self.create_subscription(PhoneCommand, '/gs/phone/command', self.on_phone,
                                         CONTROL)
        fsm = self.create_subscription(FsmCommand, '/gs/fsm/command', self.on_fsm, CONTROL)
        # matched publishers: a command sent before the match would be missed, so a test
        # waits for them before its first click
        self.create_timer(0.5, lambda: say({'topic': 'alive',
                                            'phone_publishers': phone.get_publisher_count(),
                                            'fsm_publishers': fsm.get_publisher_count()}))

    def on_phone(self, msg: PhoneCommand) -> None:
        say({'topic': 'phone', 'mode': msg.mode, 'client_id': msg.client_id, 'seq': msg.seq,
             'velocity': [msg.velocity.x, msg.velocity.y, msg.velocity.z], 'yaw': msg.yaw,
             'yaw_rate': msg.yaw_rate, 'yaw_lock': msg.yaw_lock})

    def on_fsm(self, msg: FsmCommand) -> None:
        say({'topic': 'fsm_command', 'state': msg.state, 'source': msg.source})


def main() -> None:
    rclpy.init()
    node = PhoneListener()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
