"""Attitude-only landing when the estimator is stale or invalid (pure logic).

When no usable estimate arrives (the av_estimator process died, or it
reports a fault) the vehicle must still come down upright. From the last
good estimate (attitude, ground velocity, gyro and accelerometer biases) the
controller dead-reckons on the raw IMU at its own rate, FRD -> NED:

    dq/dt = q (x) (0, omega - b_w) / 2              (attitude)
    dv_z/dt = (R (a - b_a))_z + g                   (vertical velocity only)

and flies a level attitude at the current heading with a PI on the vertical
velocity towards ``land_speed`` (down):

    T = m (g - k_p (v_land - v_z) - k_i int(v_land - v_z)) / cos(tilt)

On the ground the vehicle cannot descend, so the integral lowers the thrust;
below 70 % of hover thrust (:mod:`vaa_controller.touchdown`) for the touchdown
time counts as landed (in the air so little thrust would make it fall, and the
loop would push back) and the supervisor disarms. The touchdown impact (specific force above
``impact`` = 2 g) is a faster sign: from then on the thrust goes to its
minimum at once, so the vehicle cannot bounce back up on a velocity estimate
that missed the impact (a lost IMU sample). Gyro integration drifts slowly (the biases were
estimated up to the failure) and the vertical velocity by ``|b_a error| t``
(0.02 m/s^2 gives 0.1 m/s after 5 s): good for the few seconds a landing from
the lab's 1.5 m takes, not for flying on. So that a drifting estimate cannot
hover the vehicle forever, the descent speed asked for grows by ``ramp``
(m/s per s) after ``ramp_after`` s.

The dead reckoning takes every IMU sample, also while the estimator is
fine, so that it is current when it takes over: the estimator is declared
dead only ``estimator_timeout`` after its last estimate, and the vehicle
moves meanwhile. Each estimate re-seeds it at the estimate's stamp, and the
IMU samples stamped after it (kept for ``REPLAY_SAMPLES``) are applied
again, since an estimate reaches the controller a few samples late.
The samples are integrated lazily: :meth:`AttitudeOnlyLanding.propagate`
only queues them, and reading the state (``q``, ``omega``, ``v_z``,
``touched_down``, :meth:`~AttitudeOnlyLanding.command`,
:meth:`~AttitudeOnlyLanding.landed`) integrates what is queued first, or
the queue reaching ``MAX_QUEUED`` does. While estimates come, each seed
drops the queue unread, so the integration (about 0.2 ms per sample in
Python, ahead of the estimate's control step when the IMU callback runs
first) is not paid in normal flight; the state read is the same.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vaa_common.rotations import quat_canonical, quat_multiply, rotation_matrix, yaw_of_quaternion
from vaa_controller.touchdown import thrust_below_touchdown
from vaa_controller.velocity_controller import GRAVITY

#: IMU samples kept to bring a late estimate up to date (2 s at 200 Hz).
REPLAY_SAMPLES = 400
#: Queued (not yet integrated) IMU samples at most: then they are integrated (memory bound).
MAX_QUEUED = 64


class AttitudeOnlyLanding:
    """Dead reckoning from the last good estimate and a level PI descent (module docstring)."""

    def __init__(self, mass: float, land_speed: float, thrust_min: float, thrust_max: float,
                 kp: float = 3.0, ki: float = 1.0, ramp_after: float = 5.0,
                 ramp: float = 0.1):
        """Believed mass [kg], descent speed [m/s], thrust band [N], PI gains [1/s, 1/s^2]."""
        if not (mass > 0 and land_speed > 0 and 0 <= thrust_min < thrust_max and kp > 0
                and ki >= 0):
            raise ValueError('invalid attitude-only landing parameters')
        self.mass, self.land_speed = mass, land_speed
        self.thrust_min, self.thrust_max = thrust_min, thrust_max
        self.kp, self.ki = kp, ki
        self.ramp_after, self.ramp = ramp_after, ramp
        self._t = 0.0
        self.impact = 2.0 * GRAVITY
        self._touched_down = False
        self.seeded = False
        self._q = np.array([1.0, 0.0, 0.0, 0.0])
        self._v_z = 0.0
        self.gyro_bias = np.zeros(3)
        self.accel_bias = np.zeros(3)
        self._omega = np.zeros(3)
        self._queued: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.thrust = mass * GRAVITY
        self._integral = 0.0
        self._engaged = False
        self._samples: deque[tuple[float, float, np.ndarray, np.ndarray]] = deque(
            maxlen=REPLAY_SAMPLES)

    def seed(self, q_ned_frd, v_ned, gyro_bias_frd, accel_bias_frd,
             t: float | None = None) -> None:
        """Take the latest good estimate; ends an engaged landing's integral.

        With the estimate's stamp ``t`` [s] (the clock of :meth:`propagate`'s
        ``t``), the IMU samples stamped after it are applied again.
        """
        self._q = quat_canonical(q_ned_frd)
        self._v_z = float(v_ned[2])
        self.gyro_bias = np.array(gyro_bias_frd, float)
        self.accel_bias = np.array(accel_bias_frd, float)
        self.seeded = True
        self._engaged = False
        self._touched_down = False
        self._queued.clear()                   # superseded by the estimate
        if t is not None:
            while self._samples and self._samples[0][0] <= t:
                self._samples.popleft()
            for _, dt, gyro, accel in self._samples:
                self._integrate(dt, gyro, accel)

    @property
    def q(self) -> np.ndarray:
        """Dead-reckoned attitude q_ned_frd (w, x, y, z)."""
        self._catch_up()
        return self._q

    @property
    def omega(self) -> np.ndarray:
        """Bias-corrected body rate of the last sample [rad/s] FRD."""
        self._catch_up()
        return self._omega

    @property
    def v_z(self) -> float:
        """Dead-reckoned vertical velocity [m/s] NED (down positive)."""
        self._catch_up()
        return self._v_z

    @property
    def touched_down(self) -> bool:
        """Whether an engaged landing felt the touchdown impact."""
        self._catch_up()
        return self._touched_down

    def landed(self, hover_thrust: float) -> bool:
        """Whether the thrust is so low that the vehicle must be on the ground."""
        return bool(self._engaged and (self.touched_down
                                     or thrust_below_touchdown(self.thrust, hover_thrust)))

    def propagate(self, dt: float, gyro_frd, accel_frd, t: float | None = None) -> None:
        """Advance the attitude and vertical velocity by one IMU sample of ``dt`` [s].

        ``t`` [s] is the sample's stamp; stamped samples are kept for :meth:`seed`.
        The sample is integrated when the state is next read (module docstring).
        """
        gyro, accel = np.asarray(gyro_frd, float), np.asarray(accel_frd, float)
        if t is not None:
            self._samples.append((t, dt, gyro, accel))
        if not self.seeded or dt <= 0:
            return                             # nothing to integrate it into
        self._queued.append((dt, gyro, accel))
        if len(self._queued) >= MAX_QUEUED:
            self._catch_up()

    def _catch_up(self) -> None:
        """Integrate the queued samples in order."""
        if self._queued:
            queued, self._queued = self._queued, []
            for dt, gyro, accel in queued:
                self._integrate(dt, gyro, accel)

    def _integrate(self, dt: float, gyro_frd: np.ndarray, accel_frd: np.ndarray) -> None:
        if not self.seeded or dt <= 0:
            return
        w = gyro_frd - self.gyro_bias
        self._omega = w
        rate = math.sqrt(float(w @ w))         # (np.linalg.norm costs ~7 us on a 3-vector)
        angle = rate * dt
        if angle > 0.0:
            s = math.sin(angle / 2) / rate
            dq = np.array([math.cos(angle / 2), w[0] * s, w[1] * s, w[2] * s])
            self._q = quat_canonical(quat_multiply(self._q, dq))
        f = accel_frd - self.accel_bias
        self._v_z += dt * (float(rotation_matrix(self._q)[2, :] @ f) + GRAVITY)
        if self._engaged and math.sqrt(float(f @ f)) > self.impact:
            self._touched_down = True

    def command(self, dt: float) -> tuple[tuple[float, float, float, float], float]:
        """(level q_d at the current heading, collective thrust [N]) for this step."""
        _, x, y, _ = self.q
        yaw = yaw_of_quaternion(self.q)
        q_d = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        if q_d[0] < 0:
            q_d = tuple(-v for v in q_d)
        if not self._engaged:
            self._integral, self._engaged, self._t = 0.0, True, 0.0
        self._t += dt
        v_land = self.land_speed + self.ramp * max(0.0, self._t - self.ramp_after)
        err = v_land - self.v_z                        # > 0: should descend faster
        self._integral = max(-GRAVITY, min(GRAVITY, self._integral + dt * err))
        cos_tilt = max(0.5, 1.0 - 2.0 * (x * x + y * y))
        thrust = self.mass * (GRAVITY - self.kp * err - self.ki * self._integral) / cos_tilt
        if self.touched_down:
            thrust = self.thrust_min
        self.thrust = min(self.thrust_max, max(self.thrust_min, thrust))
        return q_d, self.thrust
