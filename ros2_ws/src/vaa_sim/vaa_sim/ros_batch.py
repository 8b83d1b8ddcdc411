"""Batch simulation: physics, sensors, radio link and flight stack in one process.

Runs a scenario closed loop faster than real time and writes a rosbag2 MCAP
bag with the same topics and types as a live recording of the graph. The
flight stack is a :class:`vaa_sim.flight_stack.FlightStack`: by default the
truth-fed ``TruthAutopilot``, or the project's estimator and controller cores
(``vaa_sim.paper_stack``), whose outputs are recorded too. The mission's
phases are recorded as ``/gs/fsm/state`` (the ground-station FSM's codes of
the equivalent states, on change and at 1 Hz). Log times: when each message
would have been received (mocap after its latency; the vehicle's mocap and
setpoints after the radio); header stamps: when each was measured. Stamps are simulation time
plus ``start_time`` (seconds since the Unix epoch; default 2026-01-01).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from vaa_bag import BagWriter
from vaa_bag.ros_qos import bag_profile
from vaa_common.qos import CONTROL, LATCHED, SENSOR
from vaa_sim.conversions import SimEncoder
from vaa_sim.flight_stack import FlightStack, TruthAutopilot
from vaa_sim.link import RadioLink
from vaa_sim.mission import Mission, Setpoint
from vaa_sim.scenario import Scenario
from vaa_sim.simulation import Simulation

DEFAULT_START_TIME = 1_767_225_600.0   # [s] 2026-01-01T00:00:00Z
SETPOINT_RATE = 50.0                   # [Hz] ground station -> vehicle

#: topic -> (type, QoS) of everything a batch run records.
TOPICS: dict[str, tuple[str, object]] = {
    '/uav/imu': ('sensor_msgs/msg/Imu', SENSOR),
    '/uav/mag': ('sensor_msgs/msg/MagneticField', SENSOR),
    '/uav/esc': ('vaa_msgs/msg/EscStatus', SENSOR),
    '/uav/rc': ('vaa_msgs/msg/RcInput', SENSOR),
    '/gs/mocap/pose': ('geometry_msgs/msg/PoseStamped', SENSOR),
    '/uav/mocap/pose': ('geometry_msgs/msg/PoseStamped', SENSOR),
    '/gs/setpoint': ('vaa_msgs/msg/TrajectorySetpoint', CONTROL),
    '/uav/setpoint': ('vaa_msgs/msg/TrajectorySetpoint', CONTROL),
    '/uav/actuators': ('vaa_msgs/msg/ActuatorCommand', CONTROL),
    '/gs/link/status': ('vaa_msgs/msg/LinkStatus', CONTROL),
    '/gs/fsm/state': ('vaa_msgs/msg/FsmState', LATCHED),
    '/sim/truth': ('vaa_msgs/msg/SimTruth', CONTROL),
    '/sim/truth/odom': ('nav_msgs/msg/Odometry', CONTROL),
}
#: Recorded only when the scenario enables the GPS (``sim.mocap.gps_enabled``).
GPS_TOPIC = ('/uav/gps/velocity', 'geometry_msgs/msg/TwistStamped', SENSOR)
GPS_FIX_TOPIC = ('/uav/gps/fix', 'sensor_msgs/msg/NavSatFix', SENSOR)


@dataclasses.dataclass
class BatchResult:
    """Outcome of a batch run."""

    sim_time: float                      # [s] simulated
    wall_time: float                     # [s] spent
    counts: dict[str, int]               # messages written per topic
    landed: bool
    crashed: bool

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float('inf')


class _Recorder:
    """Serialises messages into the bag (or only counts them when there is no bag)."""

    def __init__(self, bag: BagWriter | None, start_time: float, gps: bool,
                 stack_topics: dict[str, tuple[str, object]] | None = None):
        self.bag = bag
        self.start_ns = int(round(start_time * 1e9))
        topics = dict(TOPICS)
        if gps:
            topics[GPS_TOPIC[0]] = GPS_TOPIC[1:]
            topics[GPS_FIX_TOPIC[0]] = GPS_FIX_TOPIC[1:]
        topics.update(stack_topics or {})
        self.counts = dict.fromkeys(topics, 0)
        if bag is not None:
            for topic, (type_name, qos) in topics.items():
                bag.add_topic(topic, type_name, bag_profile(qos))

    def write(self, topic: str, data: bytes, t_log: float) -> None:
        self.counts[topic] += 1
        if self.bag is not None:
            self.bag.write(topic, data, self.start_ns + int(round(t_log * 1e9)))


def run_batch(scenario: Scenario, duration: float, seed: int, out_dir: str | Path | None,
              flight_stack: FlightStack | None = None, start_time: float = DEFAULT_START_TIME,
              progress: Callable[[float], None] | None = None) -> BatchResult:
    """Fly ``scenario`` for ``duration`` s with ``seed``; write a bag to ``out_dir`` if given."""
    rng = np.random.default_rng(seed)
    sim_rng, link_rng = rng.spawn(2)
    sim = Simulation(scenario.sim, sim_rng, scenario.faults)
    sim.set_rc(scenario.rc)
    link = RadioLink(scenario.link, link_rng)
    stack = flight_stack or TruthAutopilot(scenario.sim.vehicle, rate=scenario.sim.imu.rate)
    mission = Mission(scenario.mission, scenario.sim.initial_position_ned,
                      scenario.sim.initial_yaw, airborne=not sim.vehicle.landed)
    epoch = start_time
    bag = BagWriter(out_dir) if out_dir is not None else None
    wall0 = time.perf_counter()
    try:
        recorded = getattr(stack, 'recorded_topics', None)
        take = getattr(stack, 'take_messages', None)
        rec = _Recorder(bag, start_time, scenario.sim.mocap.gps_enabled,
                        recorded() if recorded is not None else None)
        phase, next_phase = None, 0.0
        enc = SimEncoder(scenario.sim.imu, scenario.sim.mag)
        gps_pose = scenario.sim.mocap.ground_position == 'gps'
        steps = int(round(duration * scenario.sim.physics_rate))
        setpoint_period = 1.0 / SETPOINT_RATE
        next_setpoint = 0.0
        next_status = 1.0
        ground_sp: Setpoint = mission.setpoint(0.0, np.array(sim.vehicle.p), True)
        vehicle_sp = ground_sp
        # an airborne start flies its trim thrust until the stack's first command
        thrust, armed = list(sim.vehicle.thrust), not sim.vehicle.landed
        out = sim.step(thrust, armed)
        next_delivery = None            # earliest radio delivery still in flight [s]
        for _ in range(steps):
            t = sim.t
            if t + 1e-9 >= next_setpoint:
                next_setpoint += setpoint_period
                ground_sp = mission.setpoint(t, np.array(sim.vehicle.p), sim.vehicle.landed)
                msg = enc.setpoint(ground_sp, epoch + t)
                rec.write('/gs/setpoint', msg, t)
                link.offer('setpoint', t, (ground_sp, msg), None)
                next_delivery = link.next_delivery()
            for sample in out.mocap:
                msg = enc.mocap(sample, epoch + sample.t)
                rec.write('/gs/mocap/pose', msg, t)
                link.offer('mocap', t, (sample, msg), scenario.link.mocap_rate_cap_hz)
                next_delivery = link.next_delivery()
            if next_delivery is not None and t >= next_delivery:
                for channel, payload in link.due(t):
                    if channel == 'mocap':
                        sample, msg = payload
                        rec.write('/uav/mocap/pose', msg, t)
                        on_mocap = getattr(stack, 'on_mocap', None)
                        if on_mocap is not None:      # the vehicle side receives the Vicon
                            on_mocap(sample)
                    elif channel == 'setpoint':
                        vehicle_sp, msg = payload
                        rec.write('/uav/setpoint', msg, t)
                next_delivery = link.next_delivery()
            thrust, armed = stack.update(out, vehicle_sp)
            if take is not None:
                for topic, data, t_msg in take(epoch):
                    rec.write(topic, data, t_msg)
            if mission.phase != phase or t + 1e-9 >= next_phase:
                phase, next_phase = mission.phase, t + 1.0
                rec.write('/gs/fsm/state', enc.fsm_state(phase, mission.previous_phase,
                                                         mission.phase_since, t, epoch + t), t)
            if out.imu is not None:
                rec.write('/uav/imu', enc.imu(out.imu, epoch + t), t)
                rec.write('/uav/actuators', enc.actuators(thrust, armed, epoch + t), t)
            if out.truth is not None:
                rec.write('/sim/truth', enc.truth(out.truth, epoch + t), t)
                rec.write('/sim/truth/odom', enc.truth_odom(out.truth, epoch + t), t)
            if out.mag is not None:
                rec.write('/uav/mag', enc.mag(out.mag[1], epoch + t), t)
            if out.esc is not None:
                rec.write('/uav/esc', enc.esc(out.esc, epoch + t), t)
            if out.rc is not None:
                rec.write('/uav/rc', enc.rc(out.rc, epoch + t), t)
            if out.gps is not None:
                rec.write(GPS_FIX_TOPIC[0], enc.gps_fix(out.gps, epoch + out.gps.t), t)
                rec.write(GPS_TOPIC[0], enc.gps_velocity(out.gps.velocity_ned,
                                                         epoch + out.gps.t), t)
                if gps_pose:                       # outdoors: no Vicon, the GPS position
                    rec.write('/gs/mocap/pose', enc.gps_pose(out.gps, epoch + out.gps.t), t)
            if t + 1e-9 >= next_status:
                next_status += 1.0
                rec.write('/gs/link/status', link_status(enc, link, t, epoch), t)
                if progress is not None:
                    progress(t)
            out = sim.step(thrust, armed)
    finally:
        if bag is not None:
            bag.close()
    return BatchResult(sim.t, time.perf_counter() - wall0, rec.counts, sim.vehicle.landed,
                       sim.vehicle.crashed)


def link_status(enc: SimEncoder, link: RadioLink, t: float, epoch: float) -> bytes:
    """Serialized vaa_msgs/LinkStatus from the link's counters."""
    c = link.counters()
    return enc.link_status(epoch + t, link.link_up(t), c.forwarded, c.dropped_loss,
                           c.dropped_rate_cap, c.dropped_link_down, link.mean_latency(t),
                           link.mocap_rate(t))
