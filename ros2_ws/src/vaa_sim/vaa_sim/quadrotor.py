"""Rigid-body quadrotor with motor dynamics, rotor drag and ground contact.

Frames: world {A} = NED (gravity +g e3), body {B} = FRD. State:
position p and velocity v in NED, attitude q (FRD -> NED), body rate
omega in FRD, and the four motor thrusts. Model (paper Sec. 2, eqs. 1-3):

    m dv/dt = R (-T e3 + D + F_p) + m g e3
    D   = -T K_r V_air,  K_r = diag(c, c, 0),  V_air = R^T (v - wind)   (rotor drag)
    F_p = -k_p |V_air| V_air                                            (parasitic drag, optional)
    J domega/dt = tau - omega x J omega
    tau = sum_i r_i x (-T_i e3) + sum_i s_i k_m T_i e3                  (s_i = +1 CCW rotor)
    dT_i/dt = (T_i,cmd - T_i) / tau_m                                   (motor lag)

The true accelerometer reading (specific force) is ``(-T e3 + D + F_p) / m``
in the air and ``-R^T g e3`` at rest on the ground.

Integration at the physics rate: the motor lag exactly, velocity and
position semi-implicitly, the attitude with the exponential map (exact for
a constant rate over the step), the body rate with a midpoint step (keeps
torque-free rotation energy and angular momentum to 1e-6 over 10 s at 1 kHz).
The ground is the plane z = 0; the vehicle rests on it (zero velocity and
rate, level with its yaw kept) until the thrust lifts it. A vehicle placed
above the ground is in the air at the given velocity with its motors off;
:meth:`Quadrotor.trim` (which the simulation calls) puts it in steady flight
in the wind there (tilted and throttled so that thrust and drag balance
gravity, rates zero, equal motor thrusts): an airborne start, for
estimators that must initialise in the air.

Two rotor-drag models (``VehicleParams.drag_model``): ``thrust`` is the
paper's ``D = -T K_r V_air``; ``rotor_speed`` is the blade-flapping form
``D_xy = -lambda (sum_i w_i) V_air`` (drag grows with the rotor speeds, i.e.
with sqrt(T) at equal speeds, not with T), with lambda set so both agree at
hover: ``sum_i c sqrt(T_i m g / 4)`` replaces ``c T``. A vehicle with it is
not the estimator's model (eq. 4) away from hover thrust.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_sim import rotation
from vaa_sim.params import GRAVITY, VehicleParams
from vaa_sim.rotation import Array

#: Touchdown faster than this vertical speed counts as a crash [m/s].
CRASH_SPEED = 3.0


@dataclasses.dataclass(frozen=True)
class RigidBodyState:
    """Snapshot of the true state of the vehicle (NED/FRD, SI)."""

    position_ned: Array          # [m]
    velocity_ned: Array          # [m/s]
    acceleration_ned: Array      # [m/s^2]
    q_ned_frd: Array             # (w, x, y, z)
    omega_frd: Array             # [rad/s]
    specific_force_frd: Array    # [m/s^2] what a perfect accelerometer reads
    velocity_air_frd: Array      # [m/s] V_air = R^T (v - wind)
    motor_thrust: Array          # [N] per motor
    landed: bool
    crashed: bool


class Quadrotor:
    """The vehicle's physics. ``step`` advances the state by one physics period.

    The hot path works on Python floats (about 5x faster than small numpy
    arrays); :meth:`snapshot` returns the state as numpy arrays.
    """

    def __init__(self, params: VehicleParams, position_ned=(0.0, 0.0, 0.0), yaw: float = 0.0,
                 velocity_ned=(0.0, 0.0, 0.0)):
        """Place the vehicle: landed at rest on the ground (z = 0), else in the air at ``v``."""
        self.params = params.validate()
        p = params
        self._inv_mass = 1.0 / p.mass
        self._j = tuple(float(v) for v in p.inertia)
        self._rotors = tuple(zip(p.rotor_x, p.rotor_y,
                                 (s * p.moment_coefficient for s in p.rotor_spin), strict=True))
        #: Per-motor thrust multiplier (fault injection: a weak motor has < 1).
        self.motor_efficiency = [1.0, 1.0, 1.0, 1.0]
        self.p = [float(v) for v in position_ned]
        self.v = [0.0, 0.0, 0.0]
        self.a = [0.0, 0.0, 0.0]
        self.q = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
        self.w = [0.0, 0.0, 0.0]
        self.thrust = [0.0, 0.0, 0.0, 0.0]
        self.f = [0.0, 0.0, -GRAVITY]       # specific force FRD
        self.v_air = [0.0, 0.0, 0.0]
        self.landed = self.p[2] >= 0.0
        self.crashed = False
        # Sums of specific force and body rate since the last IMU sample (see imu_average).
        self._sum_f = [0.0, 0.0, 0.0]
        self._sum_w = [0.0, 0.0, 0.0]
        self._n_sum = 0
        self._hover_quarter = p.mass * GRAVITY / 4.0    # [N] per motor (rotor_speed drag)
        if not self.landed:                 # in the air, motors off until trim() or commands
            self.v = [float(v) for v in velocity_ned]
            self.f = [0.0, 0.0, 0.0]

    @property
    def collective_thrust(self) -> float:
        """Sum of the motor thrusts T [N]."""
        return sum(self.thrust)

    def rotor_speed(self) -> Array:
        """Rotor speeds [rad/s] from the thrusts (T_i = k_f w_i^2)."""
        return np.sqrt(np.maximum(self.thrust, 0.0) / self.params.thrust_coefficient)

    def rotation_matrix(self) -> Array:
        """R (FRD -> NED) of the current attitude."""
        return rotation.rotation_matrix(np.array(self.q))

    def snapshot(self) -> RigidBodyState:
        """The current state as numpy arrays."""
        return RigidBodyState(
            position_ned=np.array(self.p), velocity_ned=np.array(self.v),
            acceleration_ned=np.array(self.a), q_ned_frd=np.array(self.q),
            omega_frd=np.array(self.w), specific_force_frd=np.array(self.f),
            velocity_air_frd=np.array(self.v_air), motor_thrust=np.array(self.thrust),
            landed=self.landed, crashed=self.crashed)

    def imu_average(self) -> tuple[list[float], list[float]]:
        """Mean specific force [m/s^2] and body rate [rad/s] (FRD) since the last call.

        What an IMU's anti-alias filter and decimation report: velocity and angle
        increments are kept, so an impact (a one-step velocity or attitude change at
        touchdown) shows in the next sample instead of falling between samples.
        """
        n = self._n_sum
        if n == 0:
            return list(self.f), list(self.w)
        f = [v / n for v in self._sum_f]
        w = [v / n for v in self._sum_w]
        self._sum_f = [0.0, 0.0, 0.0]
        self._sum_w = [0.0, 0.0, 0.0]
        self._n_sum = 0
        return f, w

    def step(self, dt: float, thrust_command, armed: bool, wind_ned) -> None:
        """Advance by ``dt`` s with per-motor thrust commands [N] and the wind [m/s NED]."""
        self._physics(dt, thrust_command, armed, wind_ned)
        sf, sw, f, w = self._sum_f, self._sum_w, self.f, self.w     # IMU increments
        sf[0] += f[0]
        sf[1] += f[1]
        sf[2] += f[2]
        sw[0] += w[0]
        sw[1] += w[1]
        sw[2] += w[2]
        self._n_sum += 1

    def trim(self, wind_ned) -> None:
        """Airborne only: attitude (yaw kept) and equal thrusts with no net force at ``v``.

        Fixed-point iteration on ``R f + g e3 = 0`` with the body force f of
        :meth:`_body_force`: the body z axis is turned against f (the specific
        force must point straight up in the world) and the thrust scaled until
        ``|f| = g``. Converges in a few iterations for tilts below about 60 deg.
        """
        if self.landed:
            return
        p = self.params
        yaw = rotation.yaw_of(np.array(self.q))
        v_rel = np.array(self.v) - np.asarray(wind_ned, dtype=float)
        share = min(p.max_thrust, self._hover_quarter)
        q = np.array(self.q)
        r = rotation.rotation_matrix(q)
        for _ in range(50):
            v_air = r.T @ v_rel
            f = np.array(self._body_force([share] * 4, *v_air))
            up_body = f / np.linalg.norm(f)             # the specific force, world up in FRD
            q = _quat_from_yaw_and_down(yaw, -up_body)
            r = rotation.rotation_matrix(q)
            share = min(p.max_thrust, share * GRAVITY / float(np.linalg.norm(f)))
        self.thrust = [share] * 4
        self.q = [float(x) for x in q]
        self.v_air = [float(x) for x in r.T @ v_rel]
        self.f = [float(x) for x in self._body_force(self.thrust, *self.v_air)]

    def _body_force(self, th, vb0: float, vb1: float, vb2: float) -> tuple[float, float, float]:
        """Specific force [m/s^2, FRD]: thrust -T e3, rotor drag, parasitic drag, over m."""
        p = self.params
        total = th[0] + th[1] + th[2] + th[3]
        c = p.drag_coefficient
        if p.drag_model == 'rotor_speed':         # sum_i c sqrt(T_i T_hover_i) instead of c T
            h = self._hover_quarter
            k = c * (math.sqrt(max(th[0], 0.0) * h) + math.sqrt(max(th[1], 0.0) * h)
                     + math.sqrt(max(th[2], 0.0) * h) + math.sqrt(max(th[3], 0.0) * h))
        else:
            k = c * total
        f0 = -k * vb0
        f1 = -k * vb1
        f2 = -total
        if p.parasitic_drag > 0.0:
            kp = p.parasitic_drag * math.sqrt(vb0 * vb0 + vb1 * vb1 + vb2 * vb2)
            f0 -= kp * vb0
            f1 -= kp * vb1
            f2 -= kp * vb2
        im = self._inv_mass
        return f0 * im, f1 * im, f2 * im

    def _physics(self, dt: float, thrust_command, armed: bool, wind_ned) -> None:
        """Advance the true state by one physics period ``dt`` [s] (paper Sec. 2, eqs. 1-3).

        The named steps, in order: :meth:`_motor_lag` (``dT_i/dt``);
        :meth:`_rotation_floats` (R from q); :meth:`_air_velocity`
        (``V_air = R^T (v - wind)``); :meth:`_body_force` (thrust ``-T e3``, rotor drag
        ``D = -T K_r V_air``, parasitic drag, over m); :meth:`_world_acceleration`
        (``R f + g e3``); the ground contact (at rest while the ground carries the
        weight, else lift-off); :meth:`_integrate_translation` (semi-implicit
        Euler); :meth:`_rotor_torques` and :meth:`_integrate_body_rate` (``J dw =
        tau - w x J w``, midpoint); :meth:`_integrate_attitude` (exponential map);
        :meth:`_touchdown` when the step ends at or below z = 0.
        """
        th = self._motor_lag(dt, thrust_command, armed)
        r = self._rotation_floats()
        vb0, vb1, vb2 = self._air_velocity(r, wind_ned)
        self.v_air = [vb0, vb1, vb2]
        f0, f1, f2 = self._body_force(th, vb0, vb1, vb2)
        acc0, acc1, acc2 = self._world_acceleration(r, f0, f1, f2)
        if self.landed:
            if acc2 >= 0.0:            # the ground carries the weight: stay at rest
                self._rest_on_ground()
                return
            self.landed = False        # thrust exceeds weight: lift off, from rest (a
            self.w = [0.0, 0.0, 0.0]   # touchdown step left its snap rate there for the IMU)
        self.f = [f0, f1, f2]
        self.a = [acc0, acc1, acc2]
        self._integrate_translation(dt, acc0, acc1, acc2)
        w_before = self.w
        tx, ty, tz = self._rotor_torques(th)
        self._integrate_body_rate(dt, tx, ty, tz)
        self._integrate_attitude(dt, w_before, self.w)
        if self.p[2] >= 0.0:           # touchdown: an impulse stops the vehicle in this step
            self._touchdown(dt)

    def _motor_lag(self, dt: float, thrust_command, armed: bool) -> list[float]:
        """Motor thrusts [N] after ``dt``: ``dT_i/dt = (T_i,cmd - T_i) / tau_m``, exactly.

        The command is clipped to [min_thrust, max_thrust] and scaled by the motor's
        efficiency (fault injection); disarmed, it is zero. Updates ``self.thrust``
        in place and returns it.
        """
        p = self.params
        alpha = 1.0 - math.exp(-dt / p.motor_time_constant)   # exact first-order step
        th = self.thrust
        for i in range(4):
            cmd = 0.0
            if armed:
                cmd = min(max(float(thrust_command[i]), p.min_thrust), p.max_thrust)
                cmd *= self.motor_efficiency[i]
            th[i] += alpha * (cmd - th[i])
        return th

    def _rotation_floats(self) -> tuple[float, float, float, float, float, float, float,
                                        float, float]:
        """R (FRD -> NED) of the current attitude q, row-major, as 9 floats."""
        qw, qx, qy, qz = self.q
        return (1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz),
                2.0 * (qx * qz + qw * qy),
                2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz),
                2.0 * (qy * qz - qw * qx),
                2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx),
                1.0 - 2.0 * (qx * qx + qy * qy))

    def _air_velocity(self, r, wind_ned) -> tuple[float, float, float]:
        """Air-relative body velocity [m/s, FRD]: ``V_air = R^T (v - wind)``."""
        v = self.v
        dv0, dv1, dv2 = v[0] - wind_ned[0], v[1] - wind_ned[1], v[2] - wind_ned[2]
        return (r[0] * dv0 + r[3] * dv1 + r[6] * dv2,
                r[1] * dv0 + r[4] * dv1 + r[7] * dv2,
                r[2] * dv0 + r[5] * dv1 + r[8] * dv2)

    @staticmethod
    def _world_acceleration(r, f0: float, f1: float, f2: float) -> tuple[float, float, float]:
        """World acceleration [m/s^2, NED] ``a = R f + g e3`` of the specific force f (FRD)."""
        return (r[0] * f0 + r[1] * f1 + r[2] * f2,
                r[3] * f0 + r[4] * f1 + r[5] * f2,
                r[6] * f0 + r[7] * f1 + r[8] * f2 + GRAVITY)

    def _integrate_translation(self, dt: float, acc0: float, acc1: float, acc2: float) -> None:
        """Semi-implicit Euler: v += a dt, then p += v dt with the new v (NED)."""
        v = self.v
        v[0] += acc0 * dt
        v[1] += acc1 * dt
        v[2] += acc2 * dt
        pos = self.p
        pos[0] += v[0] * dt
        pos[1] += v[1] * dt
        pos[2] += v[2] * dt

    def _rotor_torques(self, th) -> tuple[float, float, float]:
        """Body torque [N m, FRD] of the thrusts: ``sum_i r_i x (-T_i e3) + s_i k_m T_i e3``.

        ``r_i x (-T_i e3) = (-y_i T_i, x_i T_i, 0)``; the rotor reaction
        ``s_i k_m T_i`` acts about z.
        """
        tx = ty = tz = 0.0
        for (rx, ry, km), t_i in zip(self._rotors, th, strict=True):
            tx -= ry * t_i
            ty += rx * t_i
            tz += km * t_i
        return tx, ty, tz

    def _integrate_body_rate(self, dt: float, tx: float, ty: float, tz: float) -> None:
        """Euler's equations ``J dw/dt = tau - w x J w`` (J diagonal), one midpoint step.

        Sets ``self.w`` to a new list (the caller keeps the old one).
        """
        jx, jy, jz = self._j
        w0, w1, w2 = self.w
        d0 = (tx - (w1 * jz * w2 - w2 * jy * w1)) / jx
        d1 = (ty - (w2 * jx * w0 - w0 * jz * w2)) / jy
        d2 = (tz - (w0 * jy * w1 - w1 * jx * w0)) / jz
        m0, m1, m2 = w0 + 0.5 * dt * d0, w1 + 0.5 * dt * d1, w2 + 0.5 * dt * d2
        n0 = w0 + dt * (tx - (m1 * jz * m2 - m2 * jy * m1)) / jx
        n1 = w1 + dt * (ty - (m2 * jx * m0 - m0 * jz * m2)) / jy
        n2 = w2 + dt * (tz - (m0 * jy * m1 - m1 * jx * m0)) / jz
        self.w = [n0, n1, n2]

    def _integrate_attitude(self, dt: float, w_before, w_after) -> None:
        """``q <- q exp(w_avg dt / 2)`` with the step's mean body rate, then renormalised.

        Exact for a constant rate over the step.
        """
        qw, qx, qy, qz = self.q
        h0 = 0.5 * dt * (w_before[0] + w_after[0])
        h1 = 0.5 * dt * (w_before[1] + w_after[1])
        h2 = 0.5 * dt * (w_before[2] + w_after[2])
        angle = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        if angle > 1e-12:
            sc = math.sin(0.5 * angle) / angle
            ew, ex, ey, ez = math.cos(0.5 * angle), sc * h0, sc * h1, sc * h2
        else:
            ew, ex, ey, ez = 1.0, 0.5 * h0, 0.5 * h1, 0.5 * h2
        nw = qw * ew - qx * ex - qy * ey - qz * ez
        nx = qw * ex + qx * ew + qy * ez - qz * ey
        ny = qw * ey - qx * ez + qy * ew + qz * ex
        nz = qw * ez + qx * ey - qy * ex + qz * ew
        norm = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.q = [nw / norm, nx / norm, ny / norm, nz / norm]

    def _touchdown(self, dt: float) -> None:
        """Stop the vehicle on the ground within this step; the IMU feels the impulse.

        Faster than ``CRASH_SPEED`` down is a crash. The velocity change shows as
        specific force and the snap to level (yaw kept) as a body rate, over ``dt``
        (R is level-with-yaw after :meth:`_rest_on_ground`).
        """
        v = self.v
        if v[2] > CRASH_SPEED:
            self.crashed = True
        self.landed = True
        q_before = np.array(self.q)
        v_before = list(v)
        self._rest_on_ground()
        r_after = rotation.rotation_matrix(np.array(self.q))
        impact = r_after.T @ (np.array([-v_before[0], -v_before[1], -v_before[2]]) / dt
                              - np.array([0.0, 0.0, GRAVITY]))
        self.f = [float(x) for x in impact]
        dq = rotation.multiply(q_before * np.array([1.0, -1.0, -1.0, -1.0]),
                               np.array(self.q))
        if dq[0] < 0.0:
            dq = -dq
        angle = 2.0 * math.atan2(math.sqrt(float(dq[1:] @ dq[1:])), float(dq[0]))
        axis = dq[1:] / max(math.sqrt(float(dq[1:] @ dq[1:])), 1e-12)
        self.w = [float(x) for x in axis * angle / dt]

    def _rest_on_ground(self) -> None:
        """Hold the vehicle still and level on z = 0, keeping its yaw."""
        yaw = rotation.yaw_of(np.array(self.q))
        self.q = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
        self.v = [0.0, 0.0, 0.0]
        self.w = [0.0, 0.0, 0.0]
        self.a = [0.0, 0.0, 0.0]
        self.p[2] = 0.0
        self.f = [0.0, 0.0, -GRAVITY]


def _quat_from_yaw_and_down(yaw: float, down_frd) -> Array:
    """The quaternion (FRD -> NED) of Rz(yaw) Ry(pitch) Rx(roll) with ``down_frd`` as R row 3.

    The third row of R is world down seen in the body, ``(-sin pitch,
    cos pitch sin roll, cos pitch cos roll)``, independent of the yaw.

    ``vaa_common.so3.from_yaw_and_down`` does the same for the estimator; this
    copy stays on purpose (docs/FRAMES.md): the simulator makes the truth the
    estimator is judged against, so it shares none of the estimator's rotation
    code, and a convention bug there cannot cancel out here. It is built from
    ``vaa_sim.rotation`` (Euler angles composed as quaternions), not the
    estimator's matrix construction.
    """
    d = np.asarray(down_frd, dtype=float)
    d = d / np.linalg.norm(d)
    pitch = math.asin(max(-1.0, min(1.0, -float(d[0]))))
    roll = math.atan2(float(d[1]), float(d[2]))
    qz = np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])
    qy = np.array([math.cos(0.5 * pitch), 0.0, math.sin(0.5 * pitch), 0.0])
    qx = np.array([math.cos(0.5 * roll), math.sin(0.5 * roll), 0.0, 0.0])
    return rotation.multiply(rotation.multiply(qz, qy), qx)
