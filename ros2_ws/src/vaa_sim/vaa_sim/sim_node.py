"""The live ``sim`` node: the simulated vehicle on ROS topics, in lockstep or in real time.

Physics and sensors run in a dedicated thread (:mod:`vaa_sim.live_runner`),
not in an rclpy timer: sensor samples are produced on the simulation's exact
schedule (200 Hz IMU = 200 samples per simulated second) and published as
serialized messages the moment the simulation reaches them. Subscriptions
(actuators, RC override, setpoints for the referee) run in the executor
thread. The rules (lockstep, pacing, motors, referee, reports) are
:mod:`vaa_sim.live`; at exit the node prints the timing and the verdict in
one line each, writes them to ``stats_file`` (JSON) when set, and exits with
code 1 when the flight was unsafe (``fail_on_unsafe``).

Publishes: /uav/imu, /uav/mag, /uav/esc, /uav/rc, /gs/mocap/pose,
/sim/truth, /sim/truth/odom (IMU rate), /sim/truth/low_rate (20 Hz, for the
ground station's display; the three truth streams only while they have a
subscriber, since encoding and sending them unheard costs CPU), /sim/status
(vaa_msgs/SimStatus, 2 Hz of simulated time), /uav/gps/velocity
(geometry_msgs/TwistStamped, map ENU) and /uav/gps/fix (sensor_msgs/NavSatFix)
when the scenario enables the GPS, stamped with the measurement time and sent
``gps_latency`` later (with ``ground_position: gps`` /gs/mocap/pose is then the
GPS position, no orientation, instead of the Vicon), and /clock when
``publish_clock`` is true.
Subscribes: /uav/actuators (vaa_msgs/ActuatorCommand, newtons), /sim/rc/set
(vaa_msgs/RcInput: the virtual transmitter's sticks and mode switch),
/uav/setpoint (the referee's tracking).
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.node import Node

from vaa_common.qos import CONTROL
from vaa_common.ros_cdr import CdrUnpacker
from vaa_common.ros_local import create_local_subscription
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare_table
from vaa_msgs.msg import ActuatorCommand, RcInput, TrajectorySetpoint
from vaa_sim import scenario as scenarios
from vaa_sim.live import SIM_PARAMETERS, LiveSim
from vaa_sim.live_runner import PhysicsThread, write_report
from vaa_sim.params import ParameterError
from vaa_sim.ros_outputs import SimOutputs


class SimNode(Node):
    """Runs :class:`vaa_sim.live.LiveSim` on topics (see the module docstring)."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, load the scenario, create the topics and start the loop."""
        super().__init__('sim', **node_options)
        p = declare_table(self, SIM_PARAMETERS, read_only=False)
        self.stats_file = str(p['stats_file'])
        self.fail_on_unsafe = bool(p['fail_on_unsafe'])
        lockstep, lockstep_timeout = bool(p['lockstep']), float(p['lockstep_timeout'])
        seed, rtf = int(p['seed']), float(p['real_time_factor'])
        self.scenario = scenarios.load(p['scenario'])   # ParameterError: exit 2 (run_node)
        self.exit_code = 0
        self.core = LiveSim(self.scenario, seed, real_time_factor=rtf,
                            actuator_timeout=float(p['actuator_timeout']), lockstep=lockstep,
                            lockstep_timeout=lockstep_timeout,
                            clock_rate=float(p['clock_rate']),
                            wall=time.monotonic())
        self.sim = self.core.sim
        outputs = SimOutputs(self, self.core, bool(p['publish_clock']))
        self._actuators = CdrUnpacker(ActuatorCommand)   # /uav/actuators comes raw
        # in a process group the controller calls actuator_callback directly (ros_local)
        create_local_subscription(self, ActuatorCommand, '/uav/actuators',
                                  self.actuator_callback, CONTROL)
        self.create_subscription(RcInput, '/sim/rc/set', self.rc_callback, CONTROL)
        self.create_subscription(TrajectorySetpoint, '/uav/setpoint', self.setpoint_callback,
                                 CONTROL)
        self.physics = PhysicsThread(self.core, outputs, rclpy.ok, self.get_logger())
        self.physics.start()
        self.get_logger().info(
            f'sim: scenario {self.scenario.name}, seed {seed}, physics '
            f'{self.scenario.sim.physics_rate:.0f} Hz, IMU {self.scenario.sim.imu.rate:.0f} Hz, '
            + (f'lockstep (timeout {lockstep_timeout:g} s), at most x{rtf:g} real time'
               if lockstep else f'free-running at x{rtf:g} real time'))

    def actuator_callback(self, data: bytes) -> None:
        """Keep the latest motor thrusts [N]; refuse non-finite commands; wake the lockstep."""
        sec, nanosec, t0, t1, t2, t3, armed = self._actuators.unpack(data)
        engaged = self.core.command((t0, t1, t2, t3), armed, sec * 1_000_000_000 + nanosec,
                                    time.monotonic())
        if engaged is None:
            self.get_logger().warning('ignoring an ActuatorCommand with NaN/Inf thrust',
                                      throttle_duration_sec=1.0)
            return
        if engaged:
            self.get_logger().info(f'lockstep engaged at {self.sim.t:.3f} s: every control '
                                   'period now waits for its actuator command')
        self.physics.answer()

    def rc_callback(self, msg: RcInput) -> None:
        """Set the virtual transmitter."""
        try:
            self.sim.set_rc(list(msg.channels), msg.valid)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring RC input: {exc}')

    def setpoint_callback(self, msg: TrajectorySetpoint) -> None:
        """Score position setpoints against the truth (the referee's tracking figure)."""
        p = msg.position
        self.core.setpoint(int(msg.mode), (p.x, p.y, p.z))

    def destroy_node(self) -> None:
        """Stop the physics thread, report the flight (exit code 1 if unsafe), then destroy."""
        stopped = self.physics.stop()
        summary = self.core.summary(time.monotonic())
        write_report(summary, self.stats_file)
        if summary['unsafe'] and self.fail_on_unsafe:
            self.exit_code = 1
        if not stopped:
            # Destroying the publishers under a thread that still publishes crashes the
            # process (seen once: SIGSEGV under a CPU hog); the process exit frees them.
            print('sim: the physics thread did not stop within 2 s; the node is left to the '
                  'process exit', file=sys.stderr, flush=True)
            return
        super().destroy_node()


NODE_CLASS = SimNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the sim node until SIGINT; exit code 2 on a bad scenario or parameter."""
    run_node(SimNode, 'sim', args, config_errors=(ParameterError,))


if __name__ == '__main__':
    main()
