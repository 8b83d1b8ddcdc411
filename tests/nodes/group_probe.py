"""Test node for process groups (vaa_launch.ros_container): one small node class, many instances.

``tests/test_launcher.py`` installs it as the package ``group_probe`` (a
dist-info with the console script ``group_probe = group_probe:main`` and an
ament prefix with ``lib/group_probe/group_probe``), so the launcher and the
container find it like any project node. Parameters:

- ``value`` (int): read back with ``ros2 param get``;
- ``fail_at_start`` (bool): raise RuntimeError while the node is built;
- ``fail_after`` (s, 0 = never): raise RuntimeError in a timer callback then;
- ``clock_log`` (s, 0 = never): log ``probe NAME clock T`` (T: the node clock
  in seconds) from a timer of that period on the node clock;
- ``talk`` (topic, '' = none): publish a counting std_msgs/Int32 there at
  50 Hz through a ``vaa_common.ros_local.LocalPublisher``;
- ``listen`` (topic, '' = none): subscribe there with
  ``create_local_subscription`` and log ``probe NAME heard N`` for every 25th
  message (N: the count so far).

Logs ``probe NAME ready in pid PID`` once built.
"""

from __future__ import annotations

import os
import struct

from rclpy.node import Node
from std_msgs.msg import Int32

from vaa_common.ros_local import LocalPublisher, create_local_subscription
from vaa_common.ros_node import run_node


class ProbeNode(Node):
    """Declares its parameters, logs that it is ready, fails on request."""

    def __init__(self, **node_options) -> None:
        super().__init__('group_probe', **node_options)
        self.value = self.declare_parameter('value', 0).value
        fail_at_start = self.declare_parameter('fail_at_start', False).value
        fail_after = self.declare_parameter('fail_after', 0.0).value
        clock_log = self.declare_parameter('clock_log', 0.0).value
        if clock_log > 0.0:
            self.clock_timer = self.create_timer(clock_log, self.log_clock)
        talk = self.declare_parameter('talk', '').value
        listen = self.declare_parameter('listen', '').value
        self.said = self.heard = 0
        if talk:
            self.talker = LocalPublisher(self, Int32, talk, 10)
            self.talk_timer = self.create_timer(0.02, self.say)
        if listen:
            create_local_subscription(self, Int32, listen, self.hear, 10)
        if fail_at_start:
            raise RuntimeError(f'{self.get_name()}: probe failure at construction')
        if fail_after > 0.0:
            self.fail_timer = self.create_timer(fail_after, self.fail)
        self.get_logger().info(f'probe {self.get_name()} ready in pid {os.getpid()}, '
                               f'value {self.value}')

    def say(self) -> None:
        """Publish the next count (serialized by hand: CDR header, little-endian int32)."""
        self.said += 1
        self.talker.publish(b'\x00\x01\x00\x00' + struct.pack('<i', self.said))

    def hear(self, data: bytes) -> None:
        """Count a serialized Int32; log every 25th."""
        self.heard += 1
        if self.heard % 25 == 0:
            self.get_logger().info(f'probe {self.get_name()} heard {self.heard}')

    def log_clock(self) -> None:
        """The timer callback that says what time the node's clock reads."""
        now = self.get_clock().now().nanoseconds * 1e-9
        self.get_logger().info(f'probe {self.get_name()} clock {now:.3f}')

    def fail(self) -> None:
        """The timer callback that raises."""
        raise RuntimeError(f'{self.get_name()}: probe failure in a callback')


NODE_CLASS = ProbeNode


def main(args=None) -> None:
    """Run one probe node in its own process."""
    run_node(ProbeNode, 'group_probe', args)


if __name__ == '__main__':
    main()
