"""The live ``sim`` node: the simulated vehicle in real time on ROS topics.

Physics and sensors run in a dedicated thread paced by the monotonic clock
(``real_time_factor`` x wall time), not by an rclpy timer: sensor samples
are produced on the simulation's exact schedule (200 Hz IMU = 200 samples
per simulated second) and published as serialized messages the moment the
simulation reaches them. Subscriptions (actuators, RC override) run in the
executor thread.

Publishes: /uav/imu, /uav/mag, /uav/esc, /uav/rc, /gs/mocap/pose,
/sim/truth, /sim/truth/odom, /uav/gps/velocity (geometry_msgs/TwistStamped,
map ENU, when the scenario enables the GPS) and /clock when
``publish_clock`` is true.
Subscribes: /uav/actuators (vaa_msgs/ActuatorCommand, newtons), /sim/rc/set
(vaa_msgs/RcInput: the virtual transmitter's sticks and mode switch).
Motors stop when no actuator command arrived for ``actuator_timeout`` s.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, MagneticField

from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_node import run_node
from vaa_msgs.msg import ActuatorCommand, EscStatus, RcInput, SimTruth
from vaa_sim import scenario as scenarios
from vaa_sim.conversions import SimEncoder
from vaa_sim.params import ParameterError
from vaa_sim.simulation import Simulation


def _float_param(description: str, low: float, high: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, floating_point_range=[
        FloatingPointRange(from_value=low, to_value=high)])


class SimNode(Node):
    """Wraps :class:`vaa_sim.simulation.Simulation` (see the module docstring)."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, load the scenario, create the topics and start the loop."""
        super().__init__('sim', **node_options)
        self.declare_parameter('scenario', 'hover', ParameterDescriptor(
            description='scenario name or YAML path: vehicle, wind, sensors and faults '
                        '(its mission is ignored live; the ground station flies)'))
        self.declare_parameter('seed', 0, ParameterDescriptor(
            description='random seed', integer_range=[IntegerRange(from_value=0,
                                                                   to_value=2**31 - 1)]))
        self.declare_parameter('real_time_factor', 1.0, _float_param(
            'simulated seconds per wall-clock second', 0.1, 10.0))
        self.declare_parameter('actuator_timeout', 0.5, _float_param(
            '[s] motors stop when no /uav/actuators arrived for this long', 0.05, 5.0))
        self.declare_parameter('publish_clock', False, ParameterDescriptor(
            description='publish /clock with the simulation time (for use_sim_time)'))
        name = self.get_parameter('scenario').value
        self.scenario = scenarios.load(name)        # ParameterError: exit 2 (run_node)
        seed = int(self.get_parameter('seed').value)
        self.rtf = float(self.get_parameter('real_time_factor').value)
        self.actuator_timeout = float(self.get_parameter('actuator_timeout').value)
        self.sim = Simulation(self.scenario.sim, np.random.default_rng(seed), self.scenario.faults)
        self.sim.set_rc(self.scenario.rc)
        self.encoder = SimEncoder(self.scenario.sim.imu, self.scenario.sim.mag)
        self.epoch_ns = 0          # set when the physics clock starts (loop)
        self.epoch = 0.0

        self.pubs = {
            'imu': self.create_publisher(Imu, '/uav/imu', SENSOR),
            'mag': self.create_publisher(MagneticField, '/uav/mag', SENSOR),
            'esc': self.create_publisher(EscStatus, '/uav/esc', SENSOR),
            'rc': self.create_publisher(RcInput, '/uav/rc', SENSOR),
            'mocap': self.create_publisher(PoseStamped, '/gs/mocap/pose', SENSOR),
            'truth': self.create_publisher(SimTruth, '/sim/truth', CONTROL),
            'odom': self.create_publisher(Odometry, '/sim/truth/odom', CONTROL),
            'gps': self.create_publisher(TwistStamped, '/uav/gps/velocity', SENSOR),
        }
        self.clock_pub = (self.create_publisher(Clock, '/clock', 10)
                          if self.get_parameter('publish_clock').value else None)
        self.create_subscription(ActuatorCommand, '/uav/actuators', self.actuator_callback,
                                 CONTROL)
        self.create_subscription(RcInput, '/sim/rc/set', self.rc_callback, CONTROL)
        self._command = [0.0, 0.0, 0.0, 0.0]
        self._armed = False
        self._last_command_wall = -1e9
        self._running = True
        self._thread = threading.Thread(target=self.loop, name='sim-physics', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'sim: scenario {self.scenario.name}, seed {seed}, physics '
            f'{self.scenario.sim.physics_rate:.0f} Hz, IMU {self.scenario.sim.imu.rate:.0f} Hz, '
            f'x{self.rtf:g} real time')

    def actuator_callback(self, msg: ActuatorCommand) -> None:
        """Keep the latest motor thrusts [N]; refuse non-finite commands."""
        thrust = [float(v) for v in msg.motor_thrust]
        if not all(np.isfinite(thrust)):
            self.get_logger().warning('ignoring an ActuatorCommand with NaN/Inf thrust',
                                      throttle_duration_sec=1.0)
            return
        self._command, self._armed = thrust, bool(msg.armed)
        self._last_command_wall = time.monotonic()

    def rc_callback(self, msg: RcInput) -> None:
        """Set the virtual transmitter."""
        try:
            self.sim.set_rc(list(msg.channels), msg.valid)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring RC input: {exc}')

    def loop(self) -> None:
        """Physics thread: step the simulation to keep up with wall time.

        SIGINT shuts the context down from rclpy's signal thread while this
        thread may be publishing; the publish then raises ("context is
        invalid"), which ends the thread quietly instead of printing a
        traceback. The same error with the context still ok is a real fault.
        """
        try:
            self._loop()
        except Exception:
            if self._running and rclpy.ok():
                raise

    def _loop(self) -> None:
        sim, enc = self.sim, self.encoder
        # Simulation time 0 is now, on both clocks: stamps = node clock at start + sim time.
        self.epoch_ns = self.get_clock().now().nanoseconds
        self.epoch = self.epoch_ns * 1e-9
        wall0 = time.monotonic()
        behind_warned = False
        while self._running and rclpy.ok():
            target = (time.monotonic() - wall0) * self.rtf
            if target - sim.t > 0.25:                 # cannot keep up: slip, say so once
                if not behind_warned:
                    self.get_logger().warning('physics cannot keep up with real time; slipping')
                    behind_warned = True
                wall0 = time.monotonic() - sim.t / self.rtf
            while sim.t < target and self._running:
                fresh = time.monotonic() - self._last_command_wall < self.actuator_timeout
                out = sim.step(self._command, self._armed and fresh)
                t = self.epoch + sim.t
                if out.imu is not None:
                    self.pubs['imu'].publish(enc.imu(out.imu, t))
                if out.truth is not None:
                    self.pubs['truth'].publish(enc.truth(out.truth, t))
                    self.pubs['odom'].publish(enc.truth_odom(out.truth, t))
                if out.mag is not None:
                    self.pubs['mag'].publish(enc.mag(out.mag[1], t))
                if out.esc is not None:
                    self.pubs['esc'].publish(enc.esc(out.esc, t))
                if out.rc is not None:
                    self.pubs['rc'].publish(enc.rc(out.rc, t))
                if out.gps is not None:
                    self.pubs['gps'].publish(enc.gps_velocity(out.gps[1], self.epoch + out.gps[0]))
                for sample in out.mocap:
                    self.pubs['mocap'].publish(enc.mocap(sample, self.epoch + sample.t))
                if self.clock_pub is not None and out.imu is not None:
                    ns = self.epoch_ns + int(round(sim.t * 1e9))
                    clock = Clock()
                    clock.clock.sec, clock.clock.nanosec = divmod(ns, 1_000_000_000)
                    self.clock_pub.publish(clock)
            time.sleep(0.001)

    def destroy_node(self) -> None:
        """Stop the physics thread, then the node."""
        self._running = False
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        super().destroy_node()


NODE_CLASS = SimNode  # the class a process group (vaa_common.container) builds


def main(args=None) -> None:
    """Run the sim node until SIGINT; exit code 2 on a bad scenario or parameter."""
    run_node(SimNode, 'sim', args, config_errors=(ParameterError,))


if __name__ == '__main__':
    main()
