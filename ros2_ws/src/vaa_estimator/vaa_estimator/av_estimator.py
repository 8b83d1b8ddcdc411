"""av_estimator: the coupled body/inertial nonlinear complementary filters.

Bangura, Kuipers, Allibert, Mahony, ACRA 2015, Sec. 3. World {A} = NED,
body {B} = FRD, R maps FRD to NED, g e3 points down. The reading of the OCR'd
equations implemented here (docs/ESTIMATOR.md derives each sign):

Filter 1, body frame (Theorem 1, eqs. 6-8), air-relative velocity V1:
    dV1 = -(W - b1w) x V1 + g u1 R1^T e3 + (a - b1a) - k1v ~V1 - k1vc D1vc      (6a, 7a)
    dR1 = R1 [W - b1w]x - k1r [D1r]x R1 - k1rc [vee Pa(R1 R2^T)]x R1 + yaw terms  (6c, 8b)
    D1r = (g/u1) (R1 ~V1) x e3                                                  (7b)
    du1 = -k1u g ~V1 . R1^T e3                                                  (6d)
    db1a = k1ba ~V1 - kbac (b1a - b2a)                                          (6e)
    db1w = k1bw R1^T D1r     (body frame: the Lyapunov-consistent form of 6f)
    D1vc = V1 - R1^T (v2 - W)                                                   (8a)
  with ~V1 = V1_hat - V1_meas; V1_meas from the drag model (eq. 4)
  ``V_xy = a_xy / (c a_z)`` and, while aiding is valid, V_z from the rotated
  mocap/GPS velocity (Remark 2).
Filter 2, inertial frame (Theorem 2, eqs. 9-11), ground velocity v2:
    dv2 = R2 (a - b2a) + g u2 e3 - k2v ~v2 - k2vc ((v2 - W) - R1 V1)            (9a, 10b, 11a)
    dR2 = R2 [W - b2w]x - k2r [D2r]x R2 - k2rc [vee Pa(R2 R1^T)]x R2 + yaw      (9b, 11b)
    D2r = (g/u2) ~v2 x e3                                                       (10a)
    du2 = -k2u g ~v2 . e3;  db2a = k2ba R2^T ~v2 - kbac (b2a - b1a);  db2w = k2bw R2^T D2r
    dW  = -kw ((W - v2) + R1 V1)                                                (9d)
Yaw: the magnetometer (current compensated) and the mocap attitude (eq. 21)
each rotate the estimate about the world vertical only, by a gain times the
heading error, so roll and pitch are left to the velocity aiding (7c).

Heading at start-up: from the mocap attitude when one has arrived, else from
the magnetometer (whose uncalibrated hard iron can be several degrees off).
When the first mocap attitude arrives after a magnetometer start while the
vehicle is still on the ground, both filters are turned about the vertical
onto the mocap heading at once, with the learned field reference (as EKF2
resets its yaw when external vision yaw starts), instead of converging at
``k_vicon_yaw`` during the take-off. Then, after ``init_duration`` still on
the ground, a fine alignment takes the mocap attitude and the mean gyro and
specific force (the gyro and accelerometer biases), as the start-up does
when mocap is there from the beginning. Leaving the ground abandons it.

Aiding lost (no velocity for ``aiding_timeout``): Filter 1's coupling is off
and V1_z relaxes to 0 (no barometer); Filter 2 follows Filter 1 (Sec. 6.3).
Mocap/GPS measurements are compared with the estimate at their own stamp
(a one-second history), so radio latency does not bias the innovation.
The published attitude is Filter 1's (continuous through aiding changes).
Attitude is integrated on SO(3) with the exponential map (Rodrigues).

Rates: attitude and velocity (6a, 6c, 9a, 9b) and the roll/pitch pinning to
the mocap take every IMU sample; the biases, scales and wind (6d-f, 9d, 11a)
and the slower corrections (the yaw rate from mocap/magnetometer, the
coupling Pa(R1 R2^T) of 8b/11b) are computed once per ``SLOW_EVERY`` = 4
samples (50 Hz, above the 40 Hz mocap) over the accumulated interval, from
the window's mean innovations, and held in between, as PX4 EKF2 fuses slower
than its IMU. All arithmetic is on floats (``so3``); ``vaa bench estimator``
prints the time per step.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Sequence

from vaa_common import codes, so3
from vaa_common.so3 import Mat, Vec
from vaa_estimator.drag import DragEstimator, body_velocity_from_drag
from vaa_estimator.mag_online import OnlineMagCalibration
from vaa_estimator.params import GRAVITY, EstimatorParams

STATUS_UNINITIALIZED = codes.EstimatorState.STATUS_UNINITIALIZED
STATUS_ALIGNING = codes.EstimatorState.STATUS_ALIGNING
STATUS_OK = codes.EstimatorState.STATUS_OK
STATUS_DEGRADED = codes.EstimatorState.STATUS_DEGRADED
STATUS_FAULT = codes.EstimatorState.STATUS_FAULT

_E3: Vec = (0.0, 0.0, 1.0)
_ZERO: Vec = (0.0, 0.0, 0.0)
SLOW_EVERY = 4           # IMU steps per update of the biases, scales and wind (50 Hz)
_HISTORY = 256           # IMU steps of estimate history for delayed measurements (> 1 s at 200 Hz)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _clamp(v: Vec, limit: float) -> Vec:
    return (min(limit, max(-limit, v[0])), min(limit, max(-limit, v[1])),
            min(limit, max(-limit, v[2])))


def _finite(values: Sequence[float]) -> bool:
    try:
        return math.isfinite(sum(values))     # NaN and Inf propagate through the sum
    except TypeError:
        return False


@dataclasses.dataclass(frozen=True)
class VelocityInput:
    """An inertial velocity measurement (from mc_quat_pos_control or GPS)."""

    t: float                                   # [s] measurement (capture) time
    velocity_ned: Vec | None                   # [m/s] None if not valid
    q_ned_frd: tuple[float, float, float, float] | None = None   # mocap attitude (eq. 21)
    position_ned: Vec | None = None            # [m] mocap/GPS position (ground detection)
    t_pose: float | None = None                # [s] stamp of position and attitude (default t)
    weight: float = 1.0                        # [0-1] of the innovation: a noisier source less


@dataclasses.dataclass(slots=True)
class EstimatorOutput:
    """One estimate per IMU sample (mirrors vaa_msgs/EstimatorState)."""

    t: float
    status: int
    initialized: bool
    inertial_aiding: bool
    q_ned_frd: tuple[float, float, float, float]
    q_body_filter: tuple[float, float, float, float]
    q_inertial_filter: tuple[float, float, float, float]
    velocity_body_frd: Vec          # V1, air-relative
    velocity_world_ned: Vec         # v2, ground
    position_ned: Vec               # [m] last mocap/GPS position moved on by v2 (no filter)
    wind_ned: Vec
    angular_velocity_frd: Vec
    gyro_bias: Vec
    accel_bias: Vec
    gyro_bias_inertial: Vec
    accel_bias_inertial: Vec
    scale_body: float
    scale_inertial: float
    drag_coefficient: float
    drag_adapting: bool
    innovation_body: float          # [m/s]
    innovation_world: float         # [m/s], NaN without aiding
    mag_innovation: float           # [rad]
    filter_disagreement: float      # [rad]
    aiding_age: float               # [s]
    rejected_imu: int
    rejected_velocity: int
    aiding_resets: int
    accel_bias_observable: bool     # the accelerometer bias is being estimated now
    drag_known: bool                # the c Filter 1 uses has a relative std < drag_confidence
    drag_coefficient_std: float     # [s/m] of the online c; NaN before its first fit
    wind_observable: bool           # aided and c trusted: the wind estimate means something


class AvEstimator:
    """The two coupled filters plus start-up, aiding management and input checks.

    Feed samples in time order: :meth:`mag`, :meth:`esc`, :meth:`velocity`
    store the latest measurement; :meth:`imu` advances both filters by the
    measured sample interval and returns the estimate for that sample.
    """

    def __init__(self, params: EstimatorParams | None = None):
        """Start uninitialised; attitude comes from the start-up alignment."""
        self.p = (params or EstimatorParams()).validate()
        self._accel_limit2 = self.p.accel_limit ** 2
        self._gyro_limit2 = self.p.gyro_limit ** 2
        self.drag = DragEstimator(self.p)
        self._reset_state()
        self.rejected_imu = 0
        self.rejected_velocity = 0
        self.rejected_mag = 0
        self.aiding_resets = 0
        self.yaw_realignments = 0
        self.last_yaw_realignment = 0.0     # [rad] mocap minus estimated heading, applied
        self.fine_alignments = 0            # completed on-ground alignments on the mocap

    # ------------------------------------------------------------------ state
    def _reset_state(self) -> None:
        self.initialized = False
        self.r1: Mat = so3.IDENTITY
        self.r2: Mat = so3.IDENTITY
        self.v1: Vec = _ZERO
        self.v2: Vec = _ZERO
        self.wind: Vec = _ZERO
        self.b1w: Vec = _ZERO
        self.b1a: Vec = _ZERO
        self.b2w: Vec = _ZERO
        self.b2a: Vec = _ZERO
        self.u1 = 1.0
        self.u2 = 1.0
        self.mag_ref: Vec | None = None     # learned world field [T] (set at start-up)
        self.mag_cal = OnlineMagCalibration()   # field and offset, while the mocap pins R1
        self._t_prev: float | None = None
        self._t_first: float | None = None
        self._acc_sum = [0.0, 0.0, 0.0]
        self._gyro_sum = [0.0, 0.0, 0.0]
        self._mag_sum = [0.0, 0.0, 0.0]
        self._n_acc = 0
        self._n_mag = 0
        self._still_since: float | None = None
        self._mag: tuple[float, Vec] | None = None
        self._esc: tuple[float, tuple[float, ...]] | None = None
        self._vel: VelocityInput | None = None
        self._vel_consumed_t = -math.inf
        self._aiding = False
        self._fresh_prev = False
        self._ever_aided = False
        self._gate_since: float | None = None
        self._yaw_bias_rate = 0.0
        self._steps = 0
        self._reset_slow_sums()              # the 50 Hz window of the slow states
        self._yaw_rate_held = 0.0            # [rad/s] world vertical, this slow window's
        self._pa_held: Vec = _ZERO           # vee(Pa(R1 R2^T)) [-], this slow window's
        self._past_cache: tuple[Vec, float, Mat, Vec] | None = None
        self._corr: Vec = _ZERO              # [m/s] sum of the velocity corrections k2v ~v2 dt
        self._f_lp: Vec = (0.0, 0.0, -GRAVITY)   # [m/s^2] low-passed R2 (a - b2a), NED
        self._a_drag_lp: Vec = (0.0, 0.0, -GRAVITY)   # [m/s^2] low-passed a - b1a, FRD (eq. 4)
        self._mocap_yaw: float | None = None
        self._mocap_r: Mat | None = None     # the mocap attitude of the last measurement
        self._tilt_cache: tuple[Vec, Vec] | None = None   # its tilt and bias rates (world)
        self._accel_bias_observable = False
        self._excitation = 0.0               # [m/s^2] low-passed horizontal acceleration
        self._heading_from_mocap = False     # the heading has been set from a mocap attitude
        self._fine_pending = False           # collecting a still window for the fine alignment
        self._ground_z: float | None = None      # [m] NED height of the ground, from start-up
        self.on_ground = False
        self._history: deque[tuple[float, Vec, Mat, Vec]] = deque(maxlen=_HISTORY)
        #                                      (t, v2, R1, the correction sum at t)
        self._innov_body = 0.0
        self._saturated = False              # this step's ~v2 was saturated at velocity_gate
        self._innov_world = math.nan
        self._mag_innov = 0.0
        self._omega: Vec = _ZERO
        self._last_output: EstimatorOutput | None = None

    def reset_attitude(self, q_ned_frd: Sequence[float]) -> None:
        """Overwrite both filters' attitude (tests of convergence from bad initial conditions)."""
        self.r1 = self.r2 = so3.from_quaternion(q_ned_frd)
        self._history.clear()

    # ------------------------------------------------------------------ inputs
    def mag(self, t: float, field_frd: Sequence[float]) -> bool:
        """Store a magnetometer sample [T, FRD]; False if rejected (not finite)."""
        if not _finite(field_frd) or len(field_frd) != 3:
            self.rejected_mag += 1
            return False
        m = self._compensate(t, (float(field_frd[0]), float(field_frd[1]), float(field_frd[2])))
        if (self.initialized and self._mag is not None and self._aiding
                and self._mocap_fresh(t) and 0.0 < t - self._mag[0] <= self.p.mag_timeout):
            self.mag_cal.update(t, t - self._mag[0], m, self.r1)   # R1 pinned to the mocap
        self._mag = (t, m)
        if not self.initialized or self._fine_pending:
            for i in range(3):
                self._mag_sum[i] += m[i]
            self._n_mag += 1
        return True

    def esc(self, t: float, currents: Sequence[float]) -> bool:
        """Store ESC currents [A] (4 motors) for the magnetometer compensation."""
        if len(currents) != 4 or not _finite(currents):
            return False
        self._esc = (t, tuple(float(c) for c in currents))
        return True

    def velocity(self, meas: VelocityInput) -> bool:
        """Store an inertial velocity measurement; False if rejected (NaN, implausible)."""
        v = meas.velocity_ned
        if v is not None and (len(v) != 3 or not _finite(v) or max(abs(c) for c in v) > 50.0):
            self.rejected_velocity += 1
            return False
        if meas.q_ned_frd is not None and not _finite(meas.q_ned_frd):
            meas = dataclasses.replace(meas, q_ned_frd=None)
        self._vel = meas
        self._past_cache = None         # (v2, yaw1, R1) at the measurement's stamps, on first use
        self._tilt_cache = None
        self._mocap_r = None if meas.q_ned_frd is None else so3.from_quaternion(meas.q_ned_frd)
        self._mocap_yaw = None if self._mocap_r is None else so3.yaw_of(self._mocap_r)
        if (self.initialized and not self._heading_from_mocap and self._mocap_yaw is not None
                and self.on_ground):
            self._realign_heading(meas)
        return True

    def _realign_heading(self, meas: VelocityInput) -> None:
        """Turn both filters about the vertical onto the mocap heading (on the ground)."""
        assert self._mocap_yaw is not None
        err = _wrap(self._mocap_yaw - so3.yaw_of(self.r1))
        turn = so3.exp_rotation((0.0, 0.0, err))        # about the NED vertical
        self.r1 = so3.matmul(turn, self.r1)
        self.r2 = so3.matmul(turn, self.r2)
        self.v2 = so3.mul_vec(turn, self.v2)
        self.wind = so3.mul_vec(turn, self.wind)
        if self.mag_ref is not None:
            self.mag_ref = so3.mul_vec(turn, self.mag_ref)
        if self._ground_z is None and meas.position_ned is not None:
            self._ground_z = float(meas.position_ned[2])
        self._history.clear()
        self._past_cache = None
        self._tilt_cache = None
        self._heading_from_mocap = True
        self.yaw_realignments += 1
        self.last_yaw_realignment = err
        self._fine_pending = True
        self._restart_window()

    def _restart_window(self) -> None:
        """Empty the still-window sums (start-up and fine alignment)."""
        self._still_since = None
        self._acc_sum = [0.0, 0.0, 0.0]
        self._gyro_sum = [0.0, 0.0, 0.0]
        self._mag_sum = [0.0, 0.0, 0.0]
        self._n_acc = self._n_mag = 0

    def _still_window(self, t: float, gyro: Vec, accel: Vec) -> bool:
        """Add a raw IMU sample to the still window (restarted by motion); True once full.

        Still: |gyro| below ``still_gyro``, | |f| - g | below ``still_accel`` and,
        when a mocap/GPS velocity is fresh, its speed below ``still_velocity`` (steady
        flight is as still as the ground to an IMU); full: still for
        ``init_duration`` (Remark 3). The magnetometer sums are added by
        :meth:`mag` meanwhile.
        """
        p = self.p
        norm_a = math.sqrt(accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2)
        norm_w = math.sqrt(gyro[0] ** 2 + gyro[1] ** 2 + gyro[2] ** 2)
        meas = self._vel
        moving = (meas is not None and meas.velocity_ned is not None
                  and 0.0 <= t - meas.t <= p.aiding_timeout
                  and math.sqrt(sum(v * v for v in meas.velocity_ned)) >= p.still_velocity)
        if moving or norm_w >= p.still_gyro or abs(norm_a - GRAVITY) >= p.still_accel:
            self._restart_window()
            return False
        if self._still_since is None:
            self._still_since = t
        for i in range(3):
            self._acc_sum[i] += accel[i]
            self._gyro_sum[i] += gyro[i]
        self._n_acc += 1
        return t - self._still_since >= p.init_duration

    def _biases_from_window(self, r_known: Mat | None) -> None:
        """Biases from a full still window (Remark 3 extended).

        The mean gyro is its bias. With a known attitude (mocap) the tilt is
        known too, so the mean specific force minus ``-g R^T e3`` is the
        accelerometer bias, which the filters alone cannot separate from tilt
        and wind at constant heading.
        """
        self.b1w = self.b2w = tuple(c / self._n_acc for c in self._gyro_sum)
        if r_known is not None:
            acc = tuple(c / self._n_acc for c in self._acc_sum)
            down = so3.third_row(r_known)
            self.b1a = self.b2a = tuple(acc[i] + GRAVITY * down[i] for i in range(3))

    def _fine_align(self, t: float, gyro: Vec, accel: Vec) -> None:
        """After a heading realignment: a still window on the ground, then the mocap attitude.

        The same estimates as the start-up with mocap (Remark 3 extended): the
        mean gyro is its bias and the mean specific force minus ``-g R^T e3`` the
        accelerometer bias, with R the mocap attitude; the field reference is
        learned again in that attitude.
        """
        if not self.on_ground:             # taking off: the filters converge in the air
            self._fine_pending = False
            return
        meas = self._vel
        if (not self._still_window(t, gyro, accel) or meas is None or meas.q_ned_frd is None
                or not 0.0 <= t - meas.t <= self.p.aiding_timeout):
            return
        r = so3.from_quaternion(meas.q_ned_frd)
        self._biases_from_window(r)
        self.r1 = self.r2 = r
        if self._n_mag:
            self.mag_ref = so3.mul_vec(r, tuple(c / self._n_mag for c in self._mag_sum))
        self._history.clear()
        self._past_cache = None
        self._tilt_cache = None
        self._fine_pending = False
        self.fine_alignments += 1

    def _declination(self) -> float:
        """[rad] east of north: the heading of mag_field_ned when set, else mag_declination."""
        f = self.p.mag_field_ned
        return math.atan2(f[1], f[0]) if any(f) else self.p.mag_declination

    def _compensate(self, t: float, m: Vec) -> Vec:
        """Remove hard iron and the motor-current field K i_esc (T, FRD)."""
        h = self.p.mag_hard_iron
        out = [m[0] - h[0], m[1] - h[1], m[2] - h[2]]
        if self._esc is not None and t - self._esc[0] <= self.p.esc_timeout:
            k = self.p.mag_current_coefficients
            i = self._esc[1]
            for row in range(3):
                out[row] -= sum(k[4 * row + j] * i[j] for j in range(4))
        return (out[0], out[1], out[2])

    # ------------------------------------------------------------------ start-up
    def _try_initialize(self, t: float, gyro: Vec, accel: Vec) -> bool:
        """Start-up anywhere: a still window, else at once in motion on the mocap attitude.

        Still (on the ground or hovering steadily) for ``init_duration``: the
        averaged attitude and the biases of Remark 3. In motion (the window
        broken by the IMU or by the mocap/GPS speed) with a fresh mocap attitude:
        that attitude, the measured velocity, biases zero; they converge in the
        air. Neither after ``init_timeout``: the accelerometer/magnetometer
        attitude of this sample (TRIAD; in steady flight, even in wind, the
        specific force is -g R^T e3) with the heading from the magnetometer.
        """
        p = self.p
        if self._t_first is None:
            self._t_first = t
        ready = self._still_window(t, gyro, accel)
        timed_out = t - self._t_first >= p.init_timeout
        moving_on_mocap = (self._still_since is None and self._mocap_fresh(t))
        if not (ready or timed_out or moving_on_mocap):
            return False
        if ready:
            acc = tuple(c / self._n_acc for c in self._acc_sum)
        else:                              # in motion: best single guess, filters converge
            acc = accel
        n = math.sqrt(acc[0] ** 2 + acc[1] ** 2 + acc[2] ** 2) or 1.0
        down_body: Vec = (-acc[0] / n, -acc[1] / n, -acc[2] / n)   # f = -g R^T e3 when still
        yaw = 0.0
        if self._vel is not None and self._vel.q_ned_frd is not None:
            yaw = so3.yaw_of(so3.from_quaternion(self._vel.q_ned_frd))
        mag = (tuple(c / self._n_mag for c in self._mag_sum) if ready and self._n_mag
               else (self._mag[1] if self._mag is not None else None))
        if mag is not None and (self._vel is None or self._vel.q_ned_frd is None):
            level = so3.from_yaw_and_down(0.0, down_body)
            mw = so3.mul_vec(level, mag)
            yaw = _wrap(self._declination() - math.atan2(mw[1], mw[0]))
        r = so3.from_yaw_and_down(yaw, down_body)
        mocap_q = self._vel.q_ned_frd if self._vel is not None else None
        self._heading_from_mocap = mocap_q is not None
        if mocap_q is not None:
            r = so3.from_quaternion(mocap_q)
        if ready:
            self._biases_from_window(r if mocap_q is not None else None)
        self.r1 = self.r2 = r
        if mag is not None:
            self.mag_ref = (p.mag_field_ned if any(p.mag_field_ned)    # the site's model field
                            else so3.mul_vec(r, mag))
        if self._vel is not None and self._vel.velocity_ned is not None:
            self.v2 = tuple(self._vel.velocity_ned)
            self.v1 = so3.mul_t_vec(r, self.v2)
        if ready and self._vel is not None and self._vel.position_ned is not None:
            self._ground_z = float(self._vel.position_ned[2])
        self.initialized = True
        return True

    # ------------------------------------------------------------------ main step
    def imu(self, t: float, gyro_frd: Sequence[float], accel_frd: Sequence[float]
            ) -> EstimatorOutput:
        """Advance by one IMU sample (rad/s, m/s^2 specific force, FRD) at time t [s]."""
        p = self.p
        try:
            gx, gy, gz = gyro_frd
            ax, ay, az = accel_frd
            if not (type(gx) is type(gy) is type(gz) is type(ax) is type(ay) is type(az)
                    is float):                      # numpy, int, str: plain floats or reject
                gx, gy, gz = float(gx), float(gy), float(gz)
                ax, ay, az = float(ax), float(ay), float(az)
        except (TypeError, ValueError):
            gx = gy = gz = ax = ay = az = math.nan
        if (not math.isfinite(gx + gy + gz + ax + ay + az + t)
                or ax * ax + ay * ay + az * az > self._accel_limit2
                or gx * gx + gy * gy + gz * gz > self._gyro_limit2
                or (self._t_prev is not None and t <= self._t_prev)):
            self.rejected_imu += 1
            return self._output(t, rejected=True)
        gyro: Vec = (gx, gy, gz)
        accel: Vec = (ax, ay, az)
        dt = None if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        if not self.initialized:
            if not self._try_initialize(t, gyro, accel):
                return self._output(t)
            dt = None
        if dt is None or dt > p.imu_dt_max:
            self._history.append((t, self.v2, self.r1, self._corr))
            return self._output(t)
        self._step(t, dt, gyro, accel)
        if self._fine_pending:
            self._fine_align(t, gyro, accel)
        return self._output(t)

    def _step(self, t: float, dt: float, gyro: Vec, accel: Vec) -> None:
        """Advance both filters by one IMU sample of ``dt`` [s] (Theorems 1 and 2).

        The named steps, in order:

        1. :meth:`_inertial_innovation`: ``~v2`` (10a-b), gated; None without aiding.
        2. Filter 1, body frame: ``~V1`` (:meth:`_body_velocity_error`, eqs. 4 and 7a,
           Remark 2), ``dV1`` (:meth:`_body_velocity_rate`, 6a, 7a, 8a) and the
           corrected body rate of ``dR1`` (:meth:`_body_attitude_rate`, 6c, 7b, 8b).
        3. Filter 2, inertial frame: ``dv2`` (:meth:`_inertial_velocity_rate`, 9a,
           10b, 11a) and the corrected body rate of ``dR2``
           (:meth:`_inertial_attitude_rate`, 9b, 10a, 11b).
        4. :meth:`_add_to_slow_window` and, once per ``SLOW_EVERY`` samples, the
           biases, scales and wind (:meth:`_slow_states`: 6d-f, 9c-f, 9d).
        5. :meth:`_integrate`: Euler steps of V1 and v2, exponential-map steps of R1, R2.

        The attitude corrections both filters share (the mocap tilt pinning, the yaw
        rate of 7c / 21 and the coupling ``vee Pa(R1 R2^T)`` of 8b / 11b, the last
        two held for a slow window) are evaluated here, once per sample.
        """
        p = self.p
        v_err = self._inertial_innovation(t)       # may restart self.v2 from the measurement
        r1, r2, v1, v2, wind = self.r1, self.r2, self.v1, self.v2, self.wind

        # ---------------------------------------------------- Filter 1 (body frame)
        b1w, b1a = self.b1w, self.b1a
        w1_frd = (gyro[0] - b1w[0], gyro[1] - b1w[1], gyro[2] - b1w[2])      # Omega - b1w
        a1_frd = (accel[0] - b1a[0], accel[1] - b1a[1], accel[2] - b1a[2])   # a - b1a
        self.on_ground = self._detect_ground(t)
        if p.drag_accel_time > 0.0:       # the drag model's specific force, low-passed
            k_d, lp = min(1.0, dt / p.drag_accel_time), self._a_drag_lp   # (rotor vibration)
            self._a_drag_lp = a_drag = (lp[0] + k_d * (a1_frd[0] - lp[0]),
                                        lp[1] + k_d * (a1_frd[1] - lp[1]),
                                        lp[2] + k_d * (a1_frd[2] - lp[2]))
        else:
            a_drag = a1_frd
        v_drag = (None if self.on_ground           # the ground, not the rotors, holds it up
                  else body_velocity_from_drag(a_drag, self.drag.value, p.thrust_accel_min))
        e1_frd = self._body_velocity_error(v_drag, v_err, r1, v1, v2, wind)
        dv1 = self._body_velocity_rate(w1_frd, a1_frd, e1_frd, v_err, r1, v1, v2, wind)
        mocap_fresh = self._mocap_fresh(t)
        if mocap_fresh and p.k_vicon_tilt > 0.0:                          # world frame
            tilt_ned, tilt_bias_rate_ned = self._mocap_tilt()
        else:
            tilt_ned = tilt_bias_rate_ned = _ZERO
        if self._slow_n == 0:   # yaw and coupling corrections, held for SLOW_EVERY steps
            self._yaw_rate_held = self._yaw_corrections(t, r1, mocap_fresh)
            self._pa_held = so3.vee_pa_product_t(r1, r2) if p.k1_rc or p.k2_rc else _ZERO
        omega1_frd = self._body_attitude_rate(w1_frd, e1_frd, v_err, tilt_ned, r1)

        # ---------------------------------------------------- Filter 2 (inertial frame)
        b2a = self.b2a
        r2a_ned = so3.mul_vec(r2, (accel[0] - b2a[0], accel[1] - b2a[1],
                                   accel[2] - b2a[2]))                   # R2 (a - b2a)
        r1v1_ned = so3.mul_vec(r1, v1)                                   # R1 V1 (wind, 11a)
        dv2 = self._inertial_velocity_rate(r2a_ned, r1v1_ned, v_err, v2, wind)
        f = self._f_lp                      # the specific force of D2r, low-passed (vibration)
        k_f = min(1.0, dt / p.specific_force_time)
        self._f_lp = f = (f[0] + k_f * (r2a_ned[0] - f[0]), f[1] + k_f * (r2a_ned[1] - f[1]),
                          f[2] + k_f * (r2a_ned[2] - f[2]))
        omega2_frd = self._inertial_attitude_rate(gyro, v_err, tilt_ned, r2)
        if v_err is not None:               # the corrections the propagated innovation removes
            c, k = self._corr, dt * p.k2_v
            self._corr = (c[0] + k * v_err[0], c[1] + k * v_err[1], c[2] + k * v_err[2])

        # ---------------------------------------------------- biases, scales, wind
        self._add_to_slow_window(dt, e1_frd, tilt_bias_rate_ned, v_err, v2, r1v1_ned, a1_frd,
                                 v_drag is not None)
        if self._slow_n == SLOW_EVERY:
            self._slow_states(self._slow_dt, mocap_fresh, v_err, self._saturated, r2a_ned)
            self._reset_slow_sums()
        if self._steps % 20 == 0:         # clamp the biases (cheap enough at 10 Hz)
            self._clamp_biases()

        self._integrate(t, dt, dv1, dv2, omega1_frd, omega2_frd)
        self._omega = w1_frd

    def _inertial_innovation(self, t: float) -> Vec | None:
        """``~v2 = v2_hat(t_meas) - v_meas`` [m/s, NED], Filter 2's innovation (10a-b), or None.

        None without a fresh mocap/GPS velocity (no aiding). The estimate is taken
        at the measurement's own stamp (the history), so latency does not bias it,
        and the velocity corrections ``k2_v ~v2 dt`` applied since that stamp are
        taken off: the innovation is the error at the stamp propagated to now by the
        IMU, so a measurement held for many IMU steps (a 2-10 Hz GNSS receiver) is
        corrected once, not once per step (as a delayed-state filter fuses it once).
        When aiding is (re)gained, and when the estimate has stayed beyond
        ``5 velocity_gate`` for ``gate_reset_time``, v2 restarts from the measurement:
        ``self.v2`` is overwritten (counted in ``aiding_resets``). Beyond
        ``velocity_gate`` the innovation is saturated, not rejected (a large
        innovation after a bad start or a long dropout is information: it turns the
        attitude; mc_quat_pos_control has already refused implausible samples), and
        ``self._saturated`` keeps the biases from integrating it. Also sets the
        aiding flag and ``innovation_world``.
        """
        p = self.p
        meas = self._vel
        fresh = (meas is not None and meas.velocity_ned is not None
                 and 0.0 <= t - meas.t <= p.aiding_timeout)
        v_err: Vec | None = None
        saturated = False
        if fresh:
            vm = meas.velocity_ned
            restart = not self._fresh_prev       # aiding (re)gained: restart from the measurement
            if restart:
                self.aiding_resets += self._ever_aided
                self._ever_aided = True
                self._history.clear()
                self._past_cache = None
                self._tilt_cache = None
            past = self._past_values(meas)       # after a restart: still the v2 before it
            past_v2, past_corr, corr = past[0], past[3], self._corr
            w = meas.weight                      # the source's confidence (GNSS accuracy)
            if restart:     # v2 jumps to the measurement: its innovation is spent
                self.v2 = (vm[0], vm[1], vm[2])
                corr = self._corr = (corr[0] + w * (past_v2[0] - vm[0]),
                                     corr[1] + w * (past_v2[1] - vm[1]),
                                     corr[2] + w * (past_v2[2] - vm[2]))
            # the error at the stamp, less the corrections applied since (propagated)
            e = (w * (past_v2[0] - vm[0]) - (corr[0] - past_corr[0]),
                 w * (past_v2[1] - vm[1]) - (corr[1] - past_corr[1]),
                 w * (past_v2[2] - vm[2]) - (corr[2] - past_corr[2]))
            norm = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
            if norm > p.velocity_gate:
                if self._gate_since is None:
                    self._gate_since = t
                    self.rejected_velocity += 1
                if norm > 5.0 * p.velocity_gate and t - self._gate_since >= p.gate_reset_time:
                    self.v2 = (vm[0], vm[1], vm[2])   # diverged far: restart v2 (counted)
                    self._history.clear()
                    self._gate_since = None
                    self.aiding_resets += 1
                    e = _ZERO
                else:
                    scale = p.velocity_gate / norm
                    e = (e[0] * scale, e[1] * scale, e[2] * scale)
                saturated = True
            else:
                self._gate_since = None
            v_err = e
            self._vel_consumed_t = meas.t
        self._fresh_prev = fresh
        self._aiding = v_err is not None
        self._saturated = saturated
        self._innov_world = (math.sqrt(v_err[0] ** 2 + v_err[1] ** 2 + v_err[2] ** 2)
                             if v_err is not None else math.nan)
        return v_err

    def _body_velocity_error(self, v_drag: tuple[float, float] | None, v_err: Vec | None,
                             r1: Mat, v1: Vec, v2: Vec, wind: Vec) -> Vec:
        """``~V1 = V1_hat - V1_meas`` [m/s, FRD], Filter 1's velocity innovation (7a).

        ``V1_meas,xy`` is the drag model's ``a_xy / (c a_z)`` (eq. 4; no error where
        there is none: on the ground or at low thrust). ``V1_meas,z`` is
        ``(R1^T (v_meas - W))_z`` with ``v_meas = v2 - ~v2`` while aided (Remark 2);
        without aiding there is no V_z measurement (see :meth:`_body_velocity_rate`).
        Also sets ``innovation_body``.
        """
        if v_drag is not None:
            ex = v1[0] - v_drag[0]
            ey = v1[1] - v_drag[1]
        else:
            ex = ey = 0.0
        if v_err is not None:
            ez = v1[2] - (r1[2] * (v2[0] - v_err[0] - wind[0])
                          + r1[5] * (v2[1] - v_err[1] - wind[1])
                          + r1[8] * (v2[2] - v_err[2] - wind[2]))
        else:
            ez = 0.0
        self._innov_body = math.sqrt(ex ** 2 + ey ** 2 + ez ** 2)
        return (ex, ey, ez)

    def _body_velocity_rate(self, w1_frd: Vec, a1_frd: Vec, e1_frd: Vec, v_err: Vec | None,
                            r1: Mat, v1: Vec, v2: Vec, wind: Vec) -> Vec:
        """``dV1`` [m/s^2, FRD] (6a with 7a and 8a).

        ``dV1 = -(Omega - b1w) x V1 + g u1 R1^T e3 + (a - b1a) - k1v ~V1 - k1vc D1vc``,
        ``D1vc = V1 - R1^T (v2 - W)`` (8a), with ``k1vc`` the ground gain on the
        ground and zero without aiding. Without aiding the air-relative climb rate
        ``(R1 V1)_z`` instead leaks to zero at ``vz_leak`` along ``R1^T e3`` (there
        is no barometer).
        """
        p = self.p
        aiding = v_err is not None
        d0, d1, d2 = r1[6], r1[7], r1[8]                                  # R1^T e3
        if aiding:
            leak_z = 0.0                      # [m/s^2] along the world vertical
        else:   # no V_z measurement: the air-relative climb rate (R1 V1)_z relaxes to 0
            leak_z = p.vz_leak * (r1[6] * v1[0] + r1[7] * v1[1] + r1[8] * v1[2])
        g_times_u1 = GRAVITY * self.u1
        wx, wy, wz = w1_frd
        wxv = (wy * v1[2] - wz * v1[1], wz * v1[0] - wx * v1[2], wx * v1[1] - wy * v1[0])  # x
        k1v = p.k1_v
        k1vc = p.k1_vc_ground if self.on_ground else (p.k1_vc if aiding else 0.0)
        if k1vc:
            rel = so3.mul_t_vec(r1, (v2[0] - wind[0], v2[1] - wind[1], v2[2] - wind[2]))
            d1vc = (v1[0] - rel[0], v1[1] - rel[1], v1[2] - rel[2])
        else:
            d1vc = _ZERO
        a, e = a1_frd, e1_frd
        return (-wxv[0] + g_times_u1 * d0 + a[0] - k1v * e[0] - k1vc * d1vc[0] - leak_z * d0,
                -wxv[1] + g_times_u1 * d1 + a[1] - k1v * e[1] - k1vc * d1vc[1] - leak_z * d1,
                -wxv[2] + g_times_u1 * d2 + a[2] - k1v * e[2] - k1vc * d1vc[2] - leak_z * d2)

    def _body_attitude_rate(self, w1_frd: Vec, e1_frd: Vec, v_err: Vec | None, tilt_ned: Vec,
                            r1: Mat) -> Vec:
        """The body rate [rad/s, FRD] of ``dR1 = R1 [omega1]x`` (6c with 7b and 8b).

        ``omega1 = (Omega - b1w) + R1^T c1``, the world-frame correction
        ``c1 = -k1r D1r - k1rc vee Pa(R1 R2^T) + tilt + yaw``: the attitude
        innovation ``D1r = (g/u1) (R1 ~V1) x e3`` (7b, ``k1r_aided`` while aided),
        the coupling to Filter 2 (8b, aided only; held for the slow window), the
        roll/pitch pinning to the mocap and the yaw rate of 7c / 21 (held).
        """
        p = self.p
        aiding = v_err is not None
        e = e1_frd
        g_over_u1 = GRAVITY / self.u1
        re1x = r1[0] * e[0] + r1[1] * e[1] + r1[2] * e[2]                 # (R1 ~V1)_x
        re1y = r1[3] * e[0] + r1[4] * e[1] + r1[5] * e[2]                 # (R1 ~V1)_y
        d1r = (g_over_u1 * re1y, -g_over_u1 * re1x, 0.0)
        k1r = p.k1_r_aided if aiding else p.k1_r
        cx, cy, cz = -k1r * d1r[0], -k1r * d1r[1], 0.0                    # world-frame rate
        k1rc = p.k1_rc
        if aiding and k1rc:     # eq. 8b: the coupling Pa(R1 R2^T)
            pa = self._pa_held
            cx -= k1rc * pa[0]
            cy -= k1rc * pa[1]
            cz -= k1rc * pa[2]
        c0, c1, c2 = cx + tilt_ned[0], cy + tilt_ned[1], cz + self._yaw_rate_held
        return (w1_frd[0] + (r1[0] * c0 + r1[3] * c1 + r1[6] * c2),       # + R1^T c1
                w1_frd[1] + (r1[1] * c0 + r1[4] * c1 + r1[7] * c2),
                w1_frd[2] + (r1[2] * c0 + r1[5] * c1 + r1[8] * c2))

    def _inertial_velocity_rate(self, r2a_ned: Vec, r1v1_ned: Vec, v_err: Vec | None,
                                v2: Vec, wind: Vec) -> Vec:
        """``dv2`` [m/s^2, NED] (9a with 10b and 11a).

        ``dv2 = R2 (a - b2a) + g u2 e3 - k2v ~v2 - k2vc ((v2 - W) - R1 V1)``; the
        coupling gain is ``k2_vc`` while aided, ``coupling_dropout`` without (Filter 2
        then follows Filter 1, Sec. 6.3).
        """
        p = self.p
        e2 = v_err if v_err is not None else _ZERO
        k2vc = p.k2_vc if v_err is not None else p.coupling_dropout
        g_times_u2 = GRAVITY * self.u2
        k2v = p.k2_v
        ra = r2a_ned
        if k2vc:
            d2vc = (v2[0] - wind[0] - r1v1_ned[0], v2[1] - wind[1] - r1v1_ned[1],
                    v2[2] - wind[2] - r1v1_ned[2])
            return (ra[0] - k2v * e2[0] - k2vc * d2vc[0],
                    ra[1] - k2v * e2[1] - k2vc * d2vc[1],
                    ra[2] + g_times_u2 - k2v * e2[2] - k2vc * d2vc[2])
        return (ra[0] - k2v * e2[0], ra[1] - k2v * e2[1], ra[2] + g_times_u2 - k2v * e2[2])

    def _inertial_attitude_rate(self, gyro: Vec, v_err: Vec | None, tilt_ned: Vec,
                                r2: Mat) -> Vec:
        """The body rate [rad/s, FRD] of ``dR2 = R2 [omega2]x`` (9b with 10a and 11b).

        ``omega2 = (Omega - b2w) + R2^T c2``, the world-frame correction
        ``c2 = -k2r D2r - k2rc vee Pa(R2 R1^T) + tilt + yaw``: the attitude
        innovation ``D2r = (g/u2) ~v2 x e3`` (10a), the coupling to Filter 1 (11b;
        ``vee Pa(R2 R1^T) = -vee Pa(R1 R2^T)``, the held one; gain
        ``coupling_dropout`` without aiding), the mocap tilt pinning and, while
        aided, Filter 1's held yaw rate.
        """
        p = self.p
        aiding = v_err is not None
        b2w = self.b2w
        w2_frd = (gyro[0] - b2w[0], gyro[1] - b2w[1], gyro[2] - b2w[2])    # Omega - b2w
        e2 = v_err if v_err is not None else _ZERO
        d2r = self._d2r(e2)
        k2rc = p.k2_rc if aiding else p.coupling_dropout
        pa = self._pa_held
        pa2 = (-pa[0], -pa[1], -pa[2]) if k2rc else _ZERO                 # vee Pa(R2 R1^T)
        k2r = p.k2_r
        c0 = -k2r * d2r[0] - k2rc * pa2[0] + tilt_ned[0]                  # c2, world frame
        c1 = -k2r * d2r[1] - k2rc * pa2[1] + tilt_ned[1]
        c2 = (-p.k2_r_yaw * d2r[2] - k2rc * pa2[2]
              + (self._yaw_rate_held if aiding else 0.0))
        return (w2_frd[0] + (r2[0] * c0 + r2[3] * c1 + r2[6] * c2),       # + R2^T c2
                w2_frd[1] + (r2[1] * c0 + r2[4] * c1 + r2[7] * c2),
                w2_frd[2] + (r2[2] * c0 + r2[5] * c1 + r2[8] * c2))

    def _d2r(self, e2: Vec) -> Vec:
        """``D2r = (f x ~v2) / u2`` [m^2/s^3, NED], Filter 2's attitude innovation (10a, general).

        ``f`` is the specific force in the world frame, ``R2 (a - b2a)`` low-passed
        over ``specific_force_time`` (vibration). In a hover ``f = -g e3`` and this
        is the paper's ``(g/u2) ~v2 x e3``: a tilt error. Accelerating, ``f`` leans
        and a heading error shows in the velocity too (``~v2 = theta x f / k2_v``
        for an attitude error theta): the vertical part of ``f x ~v2`` is the
        heading's innovation, used with ``k2_r_yaw`` (0 = the paper's tilt-only
        correction). It is what lets GNSS velocity hold the yaw of a vehicle whose
        magnetometer is disturbed, as EKF2's GPS yaw estimator does.
        """
        f = self._f_lp
        inv_u2 = 1.0 / self.u2
        return ((f[1] * e2[2] - f[2] * e2[1]) * inv_u2,
                (f[2] * e2[0] - f[0] * e2[2]) * inv_u2,
                (f[0] * e2[1] - f[1] * e2[0]) * inv_u2)

    def _add_to_slow_window(self, dt: float, e1_frd: Vec, tilt_bias_rate_ned: Vec,
                            v_err: Vec | None, v2: Vec, r1v1_ned: Vec, a1_frd: Vec,
                            drag_measured: bool) -> None:
        """Add this sample to the slow window's sums, whose means the slow states take.

        ``~V1`` (noisy: the drag model), the mocap gyro-bias rate (world x, y) and,
        while aided, ``~v2`` and the wind's target ``v2 - R1 V1`` (9d, horizontal);
        the specific force ``a - b1a`` of the drag fit where the drag model measured
        (``drag_measured``) and the innovation is not saturated.
        """
        self._slow_dt += dt
        self._slow_n += 1
        s = self._sum_e1                 # ~V1
        s[0] += e1_frd[0]
        s[1] += e1_frd[1]
        s[2] += e1_frd[2]
        s = self._sum_bias_rate          # the mocap gyro-bias rate (world x, y)
        s[0] += tilt_bias_rate_ned[0]
        s[1] += tilt_bias_rate_ned[1]
        if v_err is not None:
            s = self._sum_e2             # ~v2
            s[0] += v_err[0]
            s[1] += v_err[1]
            s[2] += v_err[2]
            s = self._sum_wind_target    # the wind's target v2 - R1 V1 (9d), horizontal
            s[0] += v2[0] - r1v1_ned[0]
            s[1] += v2[1] - r1v1_ned[1]
            self._n_aided += 1
            if not self._saturated and drag_measured:   # the drag fit's specific force
                s = self._sum_drag_accel
                s[0] += a1_frd[0]
                s[1] += a1_frd[1]
                s[2] += a1_frd[2]
                self._n_drag += 1

    def _clamp_biases(self) -> None:
        """Clamp both filters' biases to ``gyro_bias_max`` and ``accel_bias_max``."""
        p = self.p
        self.b1w = _clamp(self.b1w, p.gyro_bias_max)
        self.b2w = _clamp(self.b2w, p.gyro_bias_max)
        self.b1a = _clamp(self.b1a, p.accel_bias_max)
        self.b2a = _clamp(self.b2a, p.accel_bias_max)

    def _integrate(self, t: float, dt: float, dv1: Vec, dv2: Vec, omega1_frd: Vec,
                   omega2_frd: Vec) -> None:
        """One step of ``dt``: Euler for V1 and v2, the exponential map for R1 and R2.

        ``R <- R exp([omega]x dt)`` (6c, 9b), re-orthonormalised every 200 steps;
        the new (t, v2, R1) goes into the history of delayed measurements.
        """
        v1, v2 = self.v1, self.v2
        self.v1 = (v1[0] + dt * dv1[0], v1[1] + dt * dv1[1], v1[2] + dt * dv1[2])
        self.v2 = (v2[0] + dt * dv2[0], v2[1] + dt * dv2[1], v2[2] + dt * dv2[2])
        self.r1 = so3.step(self.r1, omega1_frd, dt)
        self.r2 = so3.step(self.r2, omega2_frd, dt)
        self._steps += 1
        if self._steps % 200 == 0:
            self.r1 = so3.orthonormalize(self.r1)
            self.r2 = so3.orthonormalize(self.r2)
        self._history.append((t, self.v2, self.r1, self._corr))

    def _reset_slow_sums(self) -> None:
        """Start a slow window: no step yet, the sums of its faster inputs at zero."""
        self._slow_n, self._slow_dt = 0, 0.0         # IMU steps and [s] of the window
        self._sum_e1 = [0.0, 0.0, 0.0]               # [m/s] ~V1
        self._sum_bias_rate = [0.0, 0.0]             # [rad/s^2] mocap gyro-bias rate, world
        self._sum_e2 = [0.0, 0.0, 0.0]               # [m/s] ~v2, aided steps
        self._sum_wind_target = [0.0, 0.0]           # [m/s] v2 - R1 V1, aided steps
        self._n_aided = 0
        self._sum_drag_accel = [0.0, 0.0, 0.0]       # [m/s^2] a - b1a, drag-fit steps
        self._n_drag = 0

    def _slow_states(self, dt: float, mocap_fresh: bool, v_err: Vec | None,
                     saturated: bool, r2a_ned: Vec) -> None:
        """Biases, scales and wind (6d-f, 9c-f, 9d) over ``dt``: ``SLOW_EVERY`` IMU samples.

        These states move with time constants of seconds, so they are
        integrated at a quarter of the IMU rate, as PX4 EKF2 fuses slower than
        its IMU; attitude and velocity take every sample. What changes faster
        enters as its mean over the window: the body-velocity
        innovation (noisy: the drag model), the mocap gyro-bias rate and the
        velocity innovation (both change at the 40 Hz of the mocap, which a
        50 Hz sample would alias), the wind's target v2 - R1 V1, and the
        specific force of the drag fit (windows aided throughout); see
        ``_reset_slow_sums``. Sampled
        instead, the mocap-lost tilt and yaw of the foreign set were up to 0.1
        and 0.3 deg worse.

        In order: whether the accelerometer bias is observable
        (:meth:`_accel_bias_observability`); Filter 1's biases and scale
        (:meth:`_body_slow_states`); then, aided and not saturated, Filter 2's
        (:meth:`_inertial_slow_states`, with the wind and the drag fit), or, without
        aiding, Filter 2's biases follow Filter 1's (:meth:`_inertial_biases_follow`).
        """
        aiding = v_err is not None
        inv_n = 1.0 / SLOW_EVERY
        s = self._sum_e1
        e1_frd = (s[0] * inv_n, s[1] * inv_n, s[2] * inv_n)            # mean ~V1
        s = self._sum_bias_rate
        bias_rate_ned = (s[0] * inv_n, s[1] * inv_n, self._yaw_bias_rate)   # mean, world
        pinned, observable = self._accel_bias_observability(dt, mocap_fresh, aiding, r2a_ned)
        self._body_slow_states(dt, aiding, e1_frd, bias_rate_ned)
        if aiding and not saturated:
            self._inertial_slow_states(dt, pinned, observable, bias_rate_ned)
        elif not aiding:
            self._inertial_biases_follow(dt)

    def _accel_bias_observability(self, dt: float, mocap_fresh: bool, aiding: bool,
                                  r2a_ned: Vec) -> tuple[bool, bool]:
        """(pinned, observable): may the accelerometer bias integrate now (6e, 9e)?

        Observable while aided with the tilt pinned by the mocap attitude, or with a
        horizontal acceleration (``|R2 (a - b2a)|_xy`` low-passed over 2 s) of at
        least ``accel_excitation``: a tilt error then shows in the vertical velocity.
        Otherwise the bias is indistinguishable from tilt and is held.
        """
        p = self.p
        self._excitation += min(1.0, dt / 2.0) * (math.hypot(r2a_ned[0], r2a_ned[1])
                                                  - self._excitation)
        pinned = p.k_vicon_tilt > 0.0 and mocap_fresh
        observable = aiding and (pinned or self._excitation >= p.accel_excitation)
        self._accel_bias_observable = observable
        return pinned, observable

    def _body_slow_states(self, dt: float, aiding: bool, e1_frd: Vec,
                          bias_rate_ned: Vec) -> None:
        """Filter 1's biases (6e, 6f) and gravity scale u1 (6d) over ``dt``.

        Aided, Filter 2's biases see no wind and are the better ones
        (docs/ESTIMATOR.md): ``db1a = k_bac (b2a - b1a)``, ``db1w = k_bwc (b2w -
        b1w)``. Without aiding, ``db1a = k1_ba ~V1`` only while c is known (held
        while it is a guess) and ``db1w = k1_bw R1^T D1r`` (7b, the body-frame form
        of 6f) of the mean innovation. Both gyro biases add the mocap/magnetometer
        bias rate (``bias_rate_ned`` in the body frame).
        ``du1 = -k1_u g ~V1 . R1^T e3``, kept within [0.8, 1.2].
        """
        p = self.p
        r1 = self.r1
        yaw_bias_frd = so3.mul_t_vec(r1, bias_rate_ned)   # gyro-bias rate from mocap/mag
        if aiding:
            b1a, b2a, step_bac = self.b1a, self.b2a, dt * p.k_bac
            self.b1a = (b1a[0] + step_bac * (b2a[0] - b1a[0]),
                        b1a[1] + step_bac * (b2a[1] - b1a[1]),
                        b1a[2] + step_bac * (b2a[2] - b1a[2]))
        elif self.drag.known:                             # held while c is a guess
            step_1ba = dt * p.k1_ba
            b1a = self.b1a
            self.b1a = (b1a[0] + step_1ba * e1_frd[0], b1a[1] + step_1ba * e1_frd[1],
                        b1a[2] + step_1ba * e1_frd[2])
        b1w = self.b1w
        if aiding:
            b2w, step_bwc = self.b2w, dt * p.k_bwc
            self.b1w = (b1w[0] + step_bwc * (b2w[0] - b1w[0]) + dt * yaw_bias_frd[0],
                        b1w[1] + step_bwc * (b2w[1] - b1w[1]) + dt * yaw_bias_frd[1],
                        b1w[2] + step_bwc * (b2w[2] - b1w[2]) + dt * yaw_bias_frd[2])
        else:
            k1_bw = p.k1_bw
            if k1_bw:   # R1^T D1r (7b) of the mean innovation
                g_over_u1 = GRAVITY / self.u1
                e = e1_frd
                d1r_ned = (g_over_u1 * (r1[3] * e[0] + r1[4] * e[1] + r1[5] * e[2]),
                           -g_over_u1 * (r1[0] * e[0] + r1[1] * e[1] + r1[2] * e[2]), 0.0)
                d1r_frd = so3.mul_t_vec(r1, d1r_ned)
            else:
                d1r_frd = _ZERO
            self.b1w = (b1w[0] + dt * (k1_bw * d1r_frd[0] + yaw_bias_frd[0]),
                        b1w[1] + dt * (k1_bw * d1r_frd[1] + yaw_bias_frd[1]),
                        b1w[2] + dt * (k1_bw * d1r_frd[2] + yaw_bias_frd[2]))
        e = e1_frd
        self.u1 = min(1.2, max(0.8, self.u1 - dt * p.k1_u * GRAVITY * (
            e[0] * r1[6] + e[1] * r1[7] + e[2] * r1[8])))

    def _inertial_slow_states(self, dt: float, pinned: bool, observable: bool,
                              bias_rate_ned: Vec) -> None:
        """Filter 2's biases (9e, 9f), scale u2 (9c), the wind (9d) and the drag fit.

        Over ``dt``, aided and not saturated, on the window's means of the aided
        samples: ``db2a = k2ba R2^T ~v2`` while observable (``k2_ba_pinned`` when the
        mocap pins the tilt); ``db2w = k2_bw R2^T D2r`` with ``D2r = (g/u2) ~v2 x e3``
        (10a), plus the mocap/magnetometer bias rate; ``du2 = -k2_u g ~v2 . e3``
        within [0.8, 1.2]; ``dW = -k_w (W - (v2 - R1 V1))``, horizontal only
        (``K_r e3 = 0`` hides W_z) and frozen on the ground. The drag fit
        (:class:`DragEstimator`, c and the wind jointly) takes only windows aided
        throughout.
        """
        p = self.p
        r1, r2, wind = self.r1, self.r2, self.wind
        inv_aided = 1.0 / self._n_aided      # the aided steps of the window (>= 1: this one)
        s = self._sum_e2
        e2_ned = (s[0] * inv_aided, s[1] * inv_aided, s[2] * inv_aided)        # mean ~v2
        s = self._sum_wind_target
        target_ned = (s[0] * inv_aided, s[1] * inv_aided)                # mean v2 - R1 V1
        e2_frd = so3.mul_t_vec(r2, e2_ned)
        d2r = self._d2r(e2_ned)       # the heading part weighted as its correction (k2_r_yaw)
        yaw_weight = p.k2_r_yaw / p.k2_r if p.k2_r > 0.0 else 0.0
        d2r_frd = so3.mul_t_vec(r2, (d2r[0], d2r[1], d2r[2] * yaw_weight))   # R2^T D2r
        if observable:
            step_2ba = dt * (p.k2_ba_pinned if pinned else p.k2_ba)
            b2a = self.b2a
            self.b2a = (b2a[0] + step_2ba * e2_frd[0], b2a[1] + step_2ba * e2_frd[1],
                        b2a[2] + step_2ba * e2_frd[2])
        yaw_bias_frd = so3.mul_t_vec(r2, bias_rate_ned)
        k2_bw = p.k2_bw
        b2w = self.b2w
        self.b2w = (b2w[0] + dt * (k2_bw * d2r_frd[0] + yaw_bias_frd[0]),
                    b2w[1] + dt * (k2_bw * d2r_frd[1] + yaw_bias_frd[1]),
                    b2w[2] + dt * (k2_bw * d2r_frd[2] + yaw_bias_frd[2]))
        self.u2 = min(1.2, max(0.8, self.u2 - dt * p.k2_u * GRAVITY * e2_ned[2]))
        k_w = 0.0 if self.on_ground else p.k_w   # horizontal only: K_r e3 = 0 hides W_z
        self.wind = (wind[0] - dt * k_w * (wind[0] - target_ned[0]),
                     wind[1] - dt * k_w * (wind[1] - target_ned[1]), 0.0)
        # in any wind: the fit has the wind as unknowns (DragEstimator); its confidence
        # decides whether Filter 1 uses the result. Only windows aided throughout.
        if p.drag_adapt and self._n_drag == SLOW_EVERY:
            inv_n = 1.0 / SLOW_EVERY
            s = self._sum_drag_accel
            self.drag.update(dt, (s[0] * inv_n, s[1] * inv_n, s[2] * inv_n), self.v2, r1,
                             SLOW_EVERY)   # v2: aided and current, unlike the raw mocap
        else:
            self.drag.adapting = False

    def _inertial_biases_follow(self, dt: float) -> None:
        """Without aiding, Filter 2's biases follow Filter 1's (``k_bwc``, ``k_bac``).

        The drag fit is frozen meanwhile: Filter 1 keeps the last c (Sec. 6.3).
        """
        p = self.p
        self.drag.adapting = False
        b1w, b2w, step_bwc = self.b1w, self.b2w, dt * p.k_bwc
        self.b2w = (b2w[0] + step_bwc * (b1w[0] - b2w[0]), b2w[1] + step_bwc * (b1w[1] - b2w[1]),
                    b2w[2] + step_bwc * (b1w[2] - b2w[2]))
        b1a, b2a, step_bac = self.b1a, self.b2a, dt * p.k_bac
        self.b2a = (b2a[0] + step_bac * (b1a[0] - b2a[0]), b2a[1] + step_bac * (b1a[1] - b2a[1]),
                    b2a[2] + step_bac * (b1a[2] - b2a[2]))

    def _position(self, t: float) -> Vec:
        meas = self._vel
        if meas is not None and meas.position_ned is not None:
            tp = meas.t if meas.t_pose is None else meas.t_pose
            dt = max(0.0, min(1.0, t - tp))
            p = meas.position_ned
            return (p[0] + self.v2[0] * dt, p[1] + self.v2[1] * dt, p[2] + self.v2[2] * dt)
        return _ZERO

    def _detect_ground(self, t: float) -> bool:
        """On the ground: ESC currents below flight level, or at the start height and still."""
        p = self.p
        if self._esc is not None and t - self._esc[0] <= p.esc_timeout:
            if sum(self._esc[1]) < p.flight_current_min:
                return True
        meas = self._vel
        if (self._ground_z is not None and meas is not None and meas.position_ned is not None
                and meas.velocity_ned is not None and 0.0 <= t - meas.t <= p.aiding_timeout):
            v = meas.velocity_ned
            return (meas.position_ned[2] > self._ground_z - p.ground_margin
                    and math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2) < 0.1)
        return False

    def _past_values(self, meas: VelocityInput) -> tuple[Vec, float, Mat, Vec]:
        """(v2 and the correction sum at the velocity's stamp, yaw1 and R1 at the pose's), once.

        In the order (v2, yaw1, R1, correction sum).
        """
        if self._past_cache is None:
            v2, _, corr = self._past(meas.t)
            r1 = self._past(meas.t if meas.t_pose is None else meas.t_pose)[1]
            self._past_cache = (v2, so3.yaw_of(r1), r1, corr)
        return self._past_cache

    def _past(self, t_meas: float) -> tuple[Vec, Mat, Vec]:
        """(v2, R1, correction sum) of the estimate at the history entry closest to t_meas."""
        hist = self._history
        if not hist or t_meas >= hist[-1][0]:
            return self.v2, self.r1, self._corr
        best = hist[-1]
        for entry in reversed(hist):
            if entry[0] <= t_meas:
                best = entry
                break
            best = entry
        return best[1], best[2], best[3]

    def _mocap_fresh(self, t: float) -> bool:
        meas = self._vel
        return (meas is not None and self._mocap_r is not None
                and 0.0 <= t - meas.t <= self.p.aiding_timeout)

    def _mocap_tilt(self) -> tuple[Vec, Vec]:
        """(roll/pitch correction rate [rad/s], gyro-bias rate [rad/s^2]), world, from the mocap.

        Computed once per measurement (both attitudes are fixed) and cached.

        Beyond eq. 21 (which aligns e1, i.e. yaw and pitch): the whole small
        rotation ``vee(Pa(R_v R1^T))`` from the estimate at the pose's stamp to
        the mocap attitude, horizontal part, times ``k_vicon_tilt``. It pins the
        tilt to the mocap's, which makes the accelerometer bias observable from
        the velocity innovation in a steady hover (without it, a tilt error and
        a horizontal bias look the same). The bias rate, of both axes, only near
        convergence (anti-windup). Call only while the mocap is fresh.
        """
        if self._tilt_cache is None:
            p = self.p
            assert self._vel is not None and self._mocap_r is not None
            e = so3.vee_pa_product_t(self._mocap_r, self._past_values(self._vel)[2])
            k_tilt, k_bias = p.k_vicon_tilt, p.k_vicon_bias
            bias_rate = ((-k_bias * e[0], -k_bias * e[1], 0.0)
                         if abs(e[0]) < 0.05 and abs(e[1]) < 0.05 else _ZERO)
            self._tilt_cache = ((k_tilt * e[0], k_tilt * e[1], 0.0), bias_rate)
        return self._tilt_cache

    def _yaw_corrections(self, t: float, r1: Mat, mocap_fresh: bool) -> float:
        """World-frame yaw rate [rad/s] from the mocap attitude (eq. 21) or the magnetometer."""
        p = self.p
        self._yaw_bias_rate = 0.0
        meas = self._vel
        if self._mocap_yaw is not None and p.k_vicon_yaw > 0.0 and mocap_fresh:
            assert meas is not None
            err = _wrap(self._mocap_yaw - self._past_values(meas)[1])
            self._mag_innov = err
            # integrate the z bias only near convergence: a large yaw error (a bad start)
            # would wind the integrator up and, while the attitude is tilted, leak into x/y
            self._yaw_bias_rate = -p.k_vicon_bias * err if abs(err) < 0.05 else 0.0
            return p.k_vicon_yaw * err
        if self._mag is None or self.mag_ref is None or t - self._mag[0] > p.mag_timeout:
            return 0.0
        m = self._mag[1]
        ref = self.mag_ref
        cal = self.mag_cal
        if cal.ready and cal.field_ned is not None:    # calibrated in flight on the mocap
            o = cal.offset_frd
            m = (m[0] - o[0], m[1] - o[1], m[2] - o[2])
            ref = cal.field_ned
        norm_m = math.sqrt(m[0] ** 2 + m[1] ** 2 + m[2] ** 2)
        norm_ref = math.sqrt(ref[0] ** 2 + ref[1] ** 2 + ref[2] ** 2)
        if norm_ref <= 0.0 or abs(norm_m / norm_ref - 1.0) > p.mag_norm_tolerance:
            return 0.0                              # disturbed field: do not steer yaw with it
        if t - self._mag[0] > 0.011:    # a slow magnetometer: R1 at its stamp (the history)
            r1 = self._past(self._mag[0])[1]
        mw = so3.mul_vec(r1, m)
        dip_m = math.atan2(mw[2], math.sqrt(mw[0] ** 2 + mw[1] ** 2))
        dip_ref = math.atan2(ref[2], math.sqrt(ref[0] ** 2 + ref[1] ** 2))
        if abs(dip_m - dip_ref) > p.mag_dip_tolerance:
            return 0.0            # the field's dip is not the earth's: a disturbed magnetometer
        err = _wrap(math.atan2(ref[1], ref[0]) - math.atan2(mw[1], mw[0]))
        self._mag_innov = err
        self._yaw_bias_rate = -p.k_mag_bias * err if abs(err) < 0.05 else 0.0
        return p.k_mag * err

    # ------------------------------------------------------------------ output
    def _output(self, t: float, rejected: bool = False) -> EstimatorOutput:
        if not self.initialized:
            status = STATUS_ALIGNING if self._t_first is not None else STATUS_UNINITIALIZED
        elif self._aiding:
            status = STATUS_OK
        else:
            status = STATUS_DEGRADED
        age = (t - self._vel_consumed_t) if self._vel_consumed_t > -math.inf else math.inf
        q1 = so3.to_quaternion(self.r1)
        q2 = so3.to_quaternion(self.r2)
        out = EstimatorOutput(
            t=t, status=status, initialized=self.initialized,
            inertial_aiding=self.initialized and self._aiding,
            q_ned_frd=q1, q_body_filter=q1, q_inertial_filter=q2,
            velocity_body_frd=self.v1, velocity_world_ned=self.v2, position_ned=self._position(t),
            wind_ned=self.wind,
            angular_velocity_frd=self._omega, gyro_bias=self.b1w, accel_bias=self.b1a,
            gyro_bias_inertial=self.b2w, accel_bias_inertial=self.b2a,
            scale_body=self.u1, scale_inertial=self.u2,
            drag_coefficient=self.drag.c, drag_adapting=self.drag.adapting,
            innovation_body=self._innov_body, innovation_world=self._innov_world,
            mag_innovation=self._mag_innov,
            filter_disagreement=so3.quaternion_angle(q1, q2),
            aiding_age=age, rejected_imu=self.rejected_imu,
            rejected_velocity=self.rejected_velocity, aiding_resets=self.aiding_resets,
            accel_bias_observable=self.initialized and self._accel_bias_observable,
            drag_known=self.drag.known,
            drag_coefficient_std=self.drag.std,
            wind_observable=(self.initialized and self._aiding and not self.on_ground
                             and self.drag.known))
        self._last_output = out
        return out
