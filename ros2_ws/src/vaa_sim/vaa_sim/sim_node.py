"""The live ``sim`` node: the simulated vehicle on ROS topics, in lockstep or in real time.

Physics and sensors run in a dedicated thread, not in an rclpy timer:
sensor samples are produced on the simulation's exact schedule (200 Hz IMU
= 200 samples per simulated second) and published as serialized messages
the moment the simulation reaches them. Subscriptions (actuators, RC
override, setpoints for the referee) run in the executor thread.

**Lockstep** (``lockstep: true``, the default): after each IMU sample the
physics waits for the flight stack's ActuatorCommand stamped with that
sample (at most ``lockstep_timeout`` s of wall time; a timeout is counted,
logged and reported), and never runs ahead of ``real_time_factor`` x wall
time. Simulated time is published on ``/clock`` (``clock_rate`` messages
per simulated second) and every other node runs on ``use_sim_time``, so a
slow machine flies the same flight as a fast one, only slower.
**Free-running** (``lockstep: false``, ``scripts/start.sh --realtime``): the
physics follows the wall clock, as before. :mod:`vaa_sim.lockstep` keeps the
books of both; docs/SIMULATOR.md, "Lockstep and real time".

The **referee** (:mod:`vaa_sim.referee`) judges the flight from the truth:
worst tilt, ground contacts outside a landing, tracking. At exit the node
logs the timing and the verdict in one line each, writes them to
``stats_file`` (JSON) when set, and exits with code 1 when the flight was
unsafe (``fail_on_unsafe``).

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
Motors stop when no actuator command arrived for ``actuator_timeout`` s of
simulated time.
"""

from __future__ import annotations

import json
import math
import sys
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
from vaa_common.ros_cdr import CdrUnpacker
from vaa_common.ros_local import CachedCount, create_local_subscription
from vaa_common.ros_node import run_node
from vaa_msgs.msg import (
    ActuatorCommand,
    EscStatus,
    RcInput,
    SimStatus,
    SimTruth,
    TrajectorySetpoint,
)
from vaa_sim import scenario as scenarios
from vaa_sim.conversions import SimEncoder
from vaa_sim.lockstep import ControlPeriods, percentile
from vaa_sim.params import ParameterError
from vaa_sim.referee import Referee
from vaa_sim.simulation import Simulation

#: [Hz] of /sim/truth/low_rate (the ground station's attitude-error display)
LOW_RATE_TRUTH_HZ = 20.0
#: [s] of simulated time between /sim/status messages
STATUS_PERIOD = 0.5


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
            'simulated seconds per wall-clock second (at most, in lockstep)', 0.1, 10.0))
        self.declare_parameter('actuator_timeout', 0.5, _float_param(
            '[s] of simulated time: motors stop when no /uav/actuators arrived for this long',
            0.05, 5.0))
        self.declare_parameter('lockstep', True, ParameterDescriptor(
            description='wait for the flight stack\'s command after every IMU sample '
                        '(false: free-running on the wall clock)'))
        self.declare_parameter('lockstep_timeout', 0.5, _float_param(
            '[s] of wall time a lockstep period waits for its command before it is missed',
            0.01, 10.0))
        self.declare_parameter('publish_clock', True, ParameterDescriptor(
            description='publish /clock with the simulation time (for use_sim_time)'))
        self.declare_parameter('clock_rate', 50.0, _float_param(
            '[Hz] /clock messages per simulated second (the resolution of sim-time timers)',
            10.0, 1000.0))
        self.declare_parameter('stats_file', '', ParameterDescriptor(
            description='write the flight\'s timing and referee figures as JSON here at exit '
                        "('' = none)"))
        self.declare_parameter('fail_on_unsafe', True, ParameterDescriptor(
            description='exit with code 1 when the referee judged the flight unsafe'))
        name = self.get_parameter('scenario').value
        self.scenario = scenarios.load(name)        # ParameterError: exit 2 (run_node)
        seed = int(self.get_parameter('seed').value)
        self.rtf = float(self.get_parameter('real_time_factor').value)
        self.actuator_timeout = float(self.get_parameter('actuator_timeout').value)
        lockstep = bool(self.get_parameter('lockstep').value)
        self.periods = ControlPeriods(lockstep,
                                      float(self.get_parameter('lockstep_timeout').value))
        self.stats_file = str(self.get_parameter('stats_file').value)
        self.fail_on_unsafe = bool(self.get_parameter('fail_on_unsafe').value)
        self.exit_code = 0
        self.sim = Simulation(self.scenario.sim, np.random.default_rng(seed), self.scenario.faults)
        self.sim.set_rc(self.scenario.rc)
        self.referee = Referee()
        self.encoder = SimEncoder(self.scenario.sim.imu, self.scenario.sim.mag)
        self.epoch_ns = 0          # set when the physics clock starts (loop)
        self.epoch = 0.0
        imu_rate = self.scenario.sim.imu.rate
        self._clock_every = max(1, round(imu_rate / float(self.get_parameter('clock_rate').value)))
        self._low_rate_every = max(1, round(imu_rate / LOW_RATE_TRUTH_HZ))

        self.pubs = {
            'imu': self.create_publisher(Imu, '/uav/imu', SENSOR),
            'mag': self.create_publisher(MagneticField, '/uav/mag', SENSOR),
            'esc': self.create_publisher(EscStatus, '/uav/esc', SENSOR),
            'rc': self.create_publisher(RcInput, '/uav/rc', SENSOR),
            'mocap': self.create_publisher(PoseStamped, '/gs/mocap/pose', SENSOR),
            'truth': self.create_publisher(SimTruth, '/sim/truth', CONTROL),
            'truth_low': self.create_publisher(SimTruth, '/sim/truth/low_rate', CONTROL),
            'odom': self.create_publisher(Odometry, '/sim/truth/odom', CONTROL),
            'gps': self.create_publisher(TwistStamped, '/uav/gps/velocity', SENSOR),
        }
        self.clock_pub = (self.create_publisher(Clock, '/clock', 10)
                          if self.get_parameter('publish_clock').value else None)
        self.status_pub = self.create_publisher(SimStatus, '/sim/status', CONTROL)
        self._actuators = CdrUnpacker(ActuatorCommand)   # /uav/actuators comes raw
        # in a process group the controller calls actuator_callback directly (ros_local)
        create_local_subscription(self, ActuatorCommand, '/uav/actuators',
                                  self.actuator_callback, CONTROL)
        self.create_subscription(RcInput, '/sim/rc/set', self.rc_callback, CONTROL)
        self.create_subscription(TrajectorySetpoint, '/uav/setpoint', self.setpoint_callback,
                                 CONTROL)
        self._command = [0.0, 0.0, 0.0, 0.0]
        self._armed = False
        self._command_sim_t = -1e9    # simulation time of the newest command's arrival
        self._lock = threading.Lock()
        self._answer = threading.Event()
        self._status_next = 0.0
        # who listens to the evaluation streams, asked every 0.5 s (asking rcl per
        # truth sample was 1.5 % of the vehicle process)
        self._heard = {name: CachedCount(self.pubs[name])
                       for name in ('truth', 'truth_low', 'odom')}
        self._wall0 = time.monotonic()
        self._running = True
        self._thread = threading.Thread(target=self.loop, name='sim-physics', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'sim: scenario {self.scenario.name}, seed {seed}, physics '
            f'{self.scenario.sim.physics_rate:.0f} Hz, IMU {imu_rate:.0f} Hz, '
            + (f'lockstep (timeout {self.periods.timeout:g} s), at most x{self.rtf:g} real time'
               if lockstep else f'free-running at x{self.rtf:g} real time'))

    def actuator_callback(self, data: bytes) -> None:
        """Keep the latest motor thrusts [N]; refuse non-finite commands; wake the lockstep."""
        sec, nanosec, t0, t1, t2, t3, armed = self._actuators.unpack(data)
        thrust = [t0, t1, t2, t3]
        if not all(math.isfinite(v) for v in thrust):
            self.get_logger().warning('ignoring an ActuatorCommand with NaN/Inf thrust',
                                      throttle_duration_sec=1.0)
            return
        stamp_ns = sec * 1_000_000_000 + nanosec
        with self._lock:
            self._command, self._armed = thrust, bool(armed)
            self._command_sim_t = self.sim.t
            engaged = self.periods.command(stamp_ns, time.monotonic(), self.sim.t)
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
        with self._lock:
            self.referee.setpoint(int(msg.mode), (p.x, p.y, p.z))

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
        periods = self.periods
        deadline = time.monotonic() + periods.timeout
        while self._running and rclpy.ok():
            self._answer.clear()
            with self._lock:
                if periods.answered(stamp_ns) or not periods.engaged:
                    return
            left = deadline - time.monotonic()
            if left <= 0.0:
                break
            self._answer.wait(min(left, 0.05))     # wakes at once on a command
        if not self._running or not rclpy.ok():
            return                             # stopping: no period is missed
        with self._lock:
            disengaged = periods.timed_out(self.sim.t)
        self.get_logger().warning(
            f'lockstep timeout at {self.sim.t:.3f} s: no actuator command within '
            f'{periods.timeout:g} s; period advanced with the previous command '
            f'({periods.stats.lockstep_timeouts} so far)', throttle_duration_sec=1.0)
        if disengaged:
            self.get_logger().warning(
                f'lockstep disengaged: {periods.disengage_after} timeouts in a row (is the '
                'controller running?); free-running until a command comes again')

    def _loop(self) -> None:
        sim, enc, pubs, periods = self.sim, self.encoder, self.pubs, self.periods
        # Simulation time 0 is now: stamps (and /clock) = wall clock at start + sim time.
        self.epoch_ns = time.time_ns()
        self.epoch = self.epoch_ns * 1e-9
        self._wall0 = wall0 = time.monotonic()
        behind_warned = False
        imu_count = 0
        # rclpy.ok() takes a lock: asked once per IMU period, not per 1 kHz step (it was
        # 6 % of the vehicle process's samples); destroy_node clears _running at once.
        while self._running:
            now = time.monotonic()
            target = (now - wall0) * self.rtf
            # Ahead of the wall clock: wait, except in engaged lockstep for a step that
            # publishes nothing (its command is already known: a burst of them costs one
            # wake-up instead of one per physics step; docs/SIMULATOR.md, "Pacing").
            if target < sim.t and not (periods.lockstep and periods.engaged
                                       and sim.next_step_is_quiet()):
                time.sleep(min(0.002, (sim.t - target) / self.rtf))
                continue
            if target - sim.t > 0.25 or (periods.engaged and target - sim.t > 0.02):
                # Behind: free-running slips (and says so once); lockstep never catches up
                # in a burst, it resumes pacing from here.
                if not periods.lockstep and not behind_warned:
                    self.get_logger().warning('physics cannot keep up with real time; slipping')
                    behind_warned = True
                wall0 = now - sim.t / self.rtf
            with self._lock:
                command, armed = self._command, self._armed
                fresh = sim.t - self._command_sim_t < self.actuator_timeout
            out = sim.step(command, armed and fresh)
            t = self.epoch + sim.t
            if out.imu is not None:
                stamp_ns = self.epoch_ns + round(sim.t * 1e9)
                if self.clock_pub is not None and imu_count % self._clock_every == 0:
                    clock = Clock()
                    clock.clock.sec, clock.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
                    self.clock_pub.publish(clock)
                pubs['imu'].publish(enc.imu(out.imu, t))
                with self._lock:
                    periods.published(stamp_ns, time.monotonic(), sim.t)
            if out.truth is not None:
                truth = out.truth
                state = truth.state
                with self._lock:
                    self.referee.truth(sim.t, state.position_ned, state.velocity_ned,
                                       state.q_ned_frd, state.landed)
                # The truth streams are for evaluation: encoded and sent only while
                # somebody listens (a recorder, a tool); the referee reads the truth itself.
                low = imu_count % self._low_rate_every == 0
                heard = self._heard
                to_truth, to_low = heard['truth'].get(), low and heard['truth_low'].get()
                if to_truth or to_low:
                    data = enc.truth(truth, t)
                    if to_truth:
                        pubs['truth'].publish(data)
                    if to_low:
                        pubs['truth_low'].publish(data)
                if heard['odom'].get():
                    pubs['odom'].publish(enc.truth_odom(truth, t))
            if out.mag is not None:
                pubs['mag'].publish(enc.mag(out.mag[1], t))
            if out.esc is not None:
                pubs['esc'].publish(enc.esc(out.esc, t))
            if out.rc is not None:
                pubs['rc'].publish(enc.rc(out.rc, t))
            if out.gps is not None:
                pubs['gps'].publish(enc.gps_velocity(out.gps[1], self.epoch + out.gps[0]))
            for sample in out.mocap:
                pubs['mocap'].publish(enc.mocap(sample, self.epoch + sample.t))
            if out.imu is not None:
                imu_count += 1
                if not rclpy.ok():
                    break
                if sim.t >= self._status_next:
                    self._status_next = sim.t + STATUS_PERIOD
                    self.publish_status(stamp_ns)
                if periods.lockstep and periods.engaged:
                    self._wait_for_command(stamp_ns)

    def publish_status(self, stamp_ns: int) -> None:
        """/sim/status: mode, real-time factor, missed periods, latency, the referee."""
        periods, referee = self.periods, self.referee
        with self._lock:
            latency = periods.recent_latency()
            msg = SimStatus()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
            msg.mode = SimStatus.MODE_LOCKSTEP if periods.lockstep else SimStatus.MODE_REALTIME
            msg.sim_time = self.sim.t
            msg.real_time_factor = periods.real_time_factor()
            msg.lockstep_engaged = periods.engaged
            msg.control_periods = periods.stats.periods
            # live: every sample judged missed so far, confirmed by a later command or not
            msg.periods_missed = periods.stats.missed + periods.stats.unanswered_at_end
            msg.periods_missed_recent = periods.recent_misses()
            msg.at_speed = periods.at_speed(self.sim.t)
            msg.worst_tilt = referee.worst_tilt
            msg.unsafe = referee.unsafe
            msg.message = referee.verdict() if referee.unsafe else ''
        msg.latency_p50 = percentile(latency, 50)
        msg.latency_p99 = percentile(latency, 99)
        msg.latency_max = max(latency) if latency else math.nan
        self.status_pub.publish(msg)

    def summary(self) -> dict:
        """The flight's figures (the ``stats_file`` JSON; docs/SIMULATOR.md)."""
        with self._lock:
            stats, referee = self.periods.stats, self.referee
            wall = time.monotonic() - self._wall0
            lat = [v * 1e3 for v in stats.latencies]
            return {
                'mode': 'lockstep' if self.periods.lockstep else 'realtime',
                'scenario': self.scenario.name,
                'sim_time': self.sim.t,
                'wall_time': wall,
                'real_time_factor': self.sim.t / wall if wall > 0 else math.nan,
                'control_periods': stats.periods,
                'periods_missed': stats.missed,
                'periods_unanswered_at_end': stats.unanswered_at_end,
                'lockstep_timeouts': stats.lockstep_timeouts,
                'latency_ms': {'p50': percentile(lat, 50), 'p99': percentile(lat, 99),
                               'max': max(lat) if lat else math.nan, 'count': len(lat)},
                'actuator_gap_ms_p99': percentile([g * 1e3 for g in stats.gaps], 99),
                'worst_tilt_deg': math.degrees(referee.worst_tilt),
                'tracking_rms_m': referee.tracking_rms,
                'landings': sum(c.landing for c in referee.touchdowns),
                'ground_contacts_outside_landing': len(referee.contacts_outside_landing),
                'unsafe': referee.unsafe,
                'verdict': referee.verdict(),
            }

    def report(self) -> None:
        """At exit: the verdict and the timing in one line each; the stats file; the exit code."""
        summary = self.summary()
        lat = summary['latency_ms']
        timing = (f"sim: {summary['mode']}: {summary['sim_time']:.1f} s simulated in "
                  f"{summary['wall_time']:.1f} s (x{summary['real_time_factor']:.2f} real time), "
                  f"{summary['control_periods']} control periods, "
                  f"{summary['periods_missed']} missed"
                  + (f" ({summary['periods_unanswered_at_end']} unanswered after the last "
                     "command)" if summary['periods_unanswered_at_end'] else '')
                  + "; IMU -> actuator command "
                  f"p50 {lat['p50']:.2f} ms, p99 {lat['p99']:.2f} ms, max {lat['max']:.2f} ms")
        # Printed, not logged: at exit the context is usually shut down already, and
        # rclpy would complain about /rosout for each line.
        print(timing, file=sys.stderr, flush=True)
        print(f"sim: referee: {summary['verdict']}", file=sys.stderr, flush=True)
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
