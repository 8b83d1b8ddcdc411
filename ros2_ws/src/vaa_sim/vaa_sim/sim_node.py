"""The live ``sim`` node: the simulated vehicle on ROS topics, in lockstep or in real time.

Physics and sensors run in a dedicated thread, not in an rclpy timer:
sensor samples are produced on the simulation's exact schedule (200 Hz IMU
= 200 samples per simulated second) and published as serialized messages
the moment the simulation reaches them. Subscriptions (actuators, RC
override, setpoints for the referee) run in the executor thread. The rules
(lockstep, pacing, motors, referee, reports) are :mod:`vaa_sim.live`; at
exit the node logs the timing and the verdict in one line each, writes them
to ``stats_file`` (JSON) when set, and exits with code 1 when the flight
was unsafe (``fail_on_unsafe``).

Publishes: /uav/imu, /uav/mag, /uav/esc, /uav/rc, /gs/mocap/pose,
/sim/truth, /sim/truth/odom (IMU rate), /sim/truth/low_rate (20 Hz, for the
ground station's display; the three truth streams only while they have a
subscriber, since encoding and sending them unheard costs CPU), /sim/status
(vaa_msgs/SimStatus, 2 Hz of simulated time), /uav/gps/velocity
(geometry_msgs/TwistStamped, map ENU, when the scenario enables the GPS) and
/clock when ``publish_clock`` is true.
Subscribes: /uav/actuators (vaa_msgs/ActuatorCommand, newtons), /sim/rc/set
(vaa_msgs/RcInput: the virtual transmitter's sticks and mode switch),
/uav/setpoint (the referee's tracking).
"""

from __future__ import annotations

import json
import sys
import threading
import time

import rclpy
from rclpy.node import Node

from vaa_common.qos import CONTROL
from vaa_common.ros_cdr import CdrUnpacker
from vaa_common.ros_local import create_local_subscription
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_msgs.msg import ActuatorCommand, RcInput, TrajectorySetpoint
from vaa_sim import scenario as scenarios
from vaa_sim.live import SIM_PARAMETERS, LiveSim, report_lines
from vaa_sim.params import ParameterError
from vaa_sim.ros_outputs import SimOutputs


class SimNode(Node):
    """Runs :class:`vaa_sim.live.LiveSim` on topics (see the module docstring)."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, load the scenario, create the topics and start the loop."""
        super().__init__('sim', **node_options)

        p = {name: declare(self, name, default, text, low, high, read_only=False)
             for name, default, text, low, high in SIM_PARAMETERS}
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
        self.outputs = SimOutputs(self, self.core, bool(p['publish_clock']))
        self._actuators = CdrUnpacker(ActuatorCommand)   # /uav/actuators comes raw
        # in a process group the controller calls actuator_callback directly (ros_local)
        create_local_subscription(self, ActuatorCommand, '/uav/actuators',
                                  self.actuator_callback, CONTROL)
        self.create_subscription(RcInput, '/sim/rc/set', self.rc_callback, CONTROL)
        self.create_subscription(TrajectorySetpoint, '/uav/setpoint', self.setpoint_callback,
                                 CONTROL)
        self._answer = threading.Event()
        self._running = True
        self._thread = threading.Thread(target=self.loop, name='sim-physics', daemon=True)
        self._thread.start()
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
        self._answer.set()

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

    def loop(self) -> None:
        """Physics thread: step the simulation, in lockstep or paced by the wall clock.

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

    def _wait_for_command(self, stamp_ns: int) -> None:
        """Lockstep: block until the command for ``stamp_ns`` arrives or the timeout expires."""
        timeout = self.core.periods.timeout
        deadline = time.monotonic() + timeout
        while self._running and rclpy.ok():
            self._answer.clear()
            if self.core.answered(stamp_ns):
                return
            left = deadline - time.monotonic()
            if left <= 0.0:
                break
            self._answer.wait(min(left, 0.05))     # wakes at once on a command
        if not self._running or not rclpy.ok():
            return                             # stopping: no period is missed
        disengaged = self.core.timed_out()
        self.get_logger().warning(
            f'lockstep timeout at {self.sim.t:.3f} s: no actuator command within {timeout:g} s; '
            f'period advanced with the previous command '
            f'({self.core.periods.stats.lockstep_timeouts} so far)', throttle_duration_sec=1.0)
        if disengaged:
            self.get_logger().warning(
                f'lockstep disengaged: {self.core.periods.disengage_after} timeouts in a row (is '
                'the controller running?); free-running until a command comes again')

    def _loop(self) -> None:
        core, outputs = self.core, self.outputs
        core.start(time.time_ns(), time.monotonic())
        # rclpy.ok() takes a lock: asked once per IMU period, not per 1 kHz step (it was
        # 6 % of the vehicle process's samples); destroy_node clears _running at once.
        while self._running:
            pause = core.pace(time.monotonic())
            if pause > 0.0:
                time.sleep(pause)
                continue
            if core.slipped_first:
                self.get_logger().warning('physics cannot keep up with real time; slipping')
                core.slipped_first = False
            stamp_ns = outputs.publish(core.step())
            if stamp_ns is not None:              # an IMU period ended
                core.period_done()
                if not rclpy.ok():
                    break
                if core.status_due():
                    outputs.status(stamp_ns)
                if core.waits_for_command:
                    self._wait_for_command(stamp_ns)

    def report(self) -> None:
        """At exit: the verdict and the timing in one line each; the stats file; the exit code."""
        summary = self.core.summary(time.monotonic())
        # Printed, not logged: at exit the context is usually shut down already, and
        # rclpy would complain about /rosout for each line.
        for line in report_lines(summary):
            print(line, file=sys.stderr, flush=True)
        if self.stats_file:
            try:
                with open(self.stats_file, 'w', encoding='utf-8') as f:
                    json.dump(summary, f, indent=2, allow_nan=True)
                    f.write('\n')
            except OSError as error:
                print(f'sim: cannot write stats_file {self.stats_file}: {error}',
                      file=sys.stderr, flush=True)
        if summary['unsafe'] and self.fail_on_unsafe:
            self.exit_code = 1

    def destroy_node(self) -> None:
        """Stop the physics thread, report the flight, then destroy the node."""
        self._running = False
        self._answer.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.report()
        if self._thread.is_alive():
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
