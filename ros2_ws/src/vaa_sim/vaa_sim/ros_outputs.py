"""The live simulator's publishers, and one physics step's outputs sent as serialized messages.

Every output is encoded by :class:`vaa_sim.conversions.SimEncoder` straight to CDR bytes
(no rclpy message objects on the 1 kHz physics thread). The three truth streams are for
evaluation: they are encoded and sent only while somebody listens (a recorder, a tool),
asked every 0.5 s through :class:`vaa_common.ros_local.CachedCount` (asking rcl per truth
sample was 1.5 % of the vehicle process); the referee reads the truth itself.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, MagneticField, NavSatFix

from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_local import CachedCount
from vaa_msgs.msg import EscStatus, RcInput, SimStatus, SimTruth
from vaa_sim.conversions import SimEncoder, clock_message, sim_status_message
from vaa_sim.live import LiveSim
from vaa_sim.simulation import StepOutput

#: topic, type, QoS of the simulator's sensor and truth streams
OUTPUTS = (
    ('/uav/imu', Imu, SENSOR), ('/uav/mag', MagneticField, SENSOR),
    ('/uav/esc', EscStatus, SENSOR), ('/uav/rc', RcInput, SENSOR),
    ('/gs/mocap/pose', PoseStamped, SENSOR), ('/sim/truth', SimTruth, CONTROL),
    ('/sim/truth/low_rate', SimTruth, CONTROL), ('/sim/truth/odom', Odometry, CONTROL),
    ('/uav/gps/velocity', TwistStamped, SENSOR), ('/uav/gps/fix', NavSatFix, SENSOR))
#: the evaluation streams, sent only while heard
TRUTH_TOPICS = ('/sim/truth', '/sim/truth/low_rate', '/sim/truth/odom')


class SimOutputs:
    """The sim node's publishers; :meth:`publish` sends what one physics step produced."""

    def __init__(self, node: Node, core: LiveSim, publish_clock: bool) -> None:
        """Create the publishers of :data:`OUTPUTS`, ``/sim/status`` and maybe ``/clock``."""
        self.core = core
        self.encoder = SimEncoder(core.scenario.sim.imu, core.scenario.sim.mag)
        self.pubs = {topic: node.create_publisher(msg_type, topic, qos)
                     for topic, msg_type, qos in OUTPUTS}
        self.clock_pub = node.create_publisher(Clock, '/clock', 10) if publish_clock else None
        self.status_pub = node.create_publisher(SimStatus, '/sim/status', CONTROL)
        self.heard = {topic: CachedCount(self.pubs[topic]) for topic in TRUTH_TOPICS}
        #: /gs/mocap/pose carries the GPS position instead of the Vicon (``ground_position``)
        self.gps_pose = core.scenario.sim.mocap.ground_position == 'gps'

    def publish(self, out: StepOutput) -> int | None:
        """Send the step's samples, each stamped at its own time; the IMU stamp [ns] or None."""
        core, enc, pubs = self.core, self.encoder, self.pubs
        t = core.epoch + core.sim.t
        stamp_ns = None
        if out.imu is not None:
            stamp_ns = core.stamp_ns()
            if self.clock_pub is not None and core.clock_due():
                self.clock_pub.publish(clock_message(stamp_ns))
            pubs['/uav/imu'].publish(enc.imu(out.imu, t))
            core.imu_published(stamp_ns, time.monotonic())   # for the latency books
        if out.truth is not None:
            self._truth(out, t)
        if out.mag is not None:
            pubs['/uav/mag'].publish(enc.mag(out.mag[1], t))
        if out.esc is not None:
            pubs['/uav/esc'].publish(enc.esc(out.esc, t))
        if out.rc is not None:
            pubs['/uav/rc'].publish(enc.rc(out.rc, t))
        if out.gps is not None:
            self._gps(out)
        for sample in out.mocap:
            pubs['/gs/mocap/pose'].publish(enc.mocap(sample, core.epoch + sample.t))
        return stamp_ns

    def _gps(self, out: StepOutput) -> None:
        """A GPS solution, stamped with its measurement time: fix, velocity, maybe the pose."""
        enc, pubs, sample = self.encoder, self.pubs, out.gps
        t = self.core.epoch + sample.t
        pubs['/uav/gps/fix'].publish(enc.gps_fix(sample, t))
        pubs['/uav/gps/velocity'].publish(enc.gps_velocity(sample.velocity_ned, t))
        if self.gps_pose:
            pubs['/gs/mocap/pose'].publish(enc.gps_pose(sample, t))

    def _truth(self, out: StepOutput, t: float) -> None:
        """The referee's truth sample, and the truth streams that somebody hears."""
        core, enc, pubs, heard = self.core, self.encoder, self.pubs, self.heard
        core.truth(out.truth)
        to_truth = heard['/sim/truth'].get()
        to_low = core.low_rate_due() and heard['/sim/truth/low_rate'].get()
        if to_truth or to_low:
            data = enc.truth(out.truth, t)
            if to_truth:
                pubs['/sim/truth'].publish(data)
            if to_low:
                pubs['/sim/truth/low_rate'].publish(data)
        if heard['/sim/truth/odom'].get():
            pubs['/sim/truth/odom'].publish(enc.truth_odom(out.truth, t))

    def status(self, stamp_ns: int) -> None:
        """Publish ``/sim/status`` (2 Hz of simulated time)."""
        self.status_pub.publish(sim_status_message(self.core.status(), stamp_ns))
