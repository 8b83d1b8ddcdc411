"""Velocity from motion-capture positions (pure core of ``mc_quat_pos_control``).

In Bangura et al. (ACRA 2015) the Vicon pose reaches the vehicle at 40 Hz
over the radio and ``mc_quat_pos_control`` turns it into the inertial
velocity that aids the estimator (Sec. 5). Like the authors' later code,
:class:`MocapVelocity` differences positions and low-passes the result
0.5/0.5; unlike it, an implausible speed is rejected, not clipped at 5 m/s
(a clipped value is a wrong velocity that looks plausible).

**Differencing** uses the measured stamps, not the nominal 1/40 s: the radio
forwards a 100 Hz Vicon stream at 40 Hz, so consecutive samples are 20 or
30 ms apart. For an accepted sample ``n`` and the last accepted sample
``m`` before it::

    dt = t_n - t_m,    v_raw = (p_n - p_m) / dt

which is exact for a constant velocity and, for a constant acceleration,
the velocity at the interval's midpoint (``dt / 2`` old).

**Low-pass** (exponential moving average, one step per accepted sample)::

    v_f[n] = alpha * v_raw[n] + (1 - alpha) * v_f[n-1],    beta = 1 - alpha

The first velocity after a (re)start initialises ``v_f = v_raw``. After a
velocity step from ``v0`` to ``v1`` (first raw sample at the new velocity
``k = 1``), ``v_f[k] = v1 + (v0 - v1) * beta**k``. Its transfer function
``H(z) = alpha / (1 - beta z^-1)`` falls to -3 dB at
``cos(w_c) = (1 + beta**2 - 2 alpha**2) / (2 beta)``, ``f_c = w_c f_s / (2 pi)``:
for ``alpha = 0.5`` at ``f_s = 40`` Hz, ``cos(w_c) = 0.75`` and
``f_c = 4.60`` Hz. Its delay at low frequency (group delay at DC) is
``beta / alpha`` samples, 1 sample = 25 ms at 40 Hz for ``alpha = 0.5``; with
the half interval of the differencing, a ramp in velocity is followed
``(beta / alpha + 1/2) dt`` late (37.5 ms at 40 Hz, ``alpha = 0.5``).

**Outlier and timing rules**, in this order (a rejected sample is counted in
:attr:`MocapVelocity.rejected`, changes no state and is never differenced
against; the next sample is differenced against the last *accepted* one):

1. ``t``, the position or the quaternion not finite, or a zero quaternion:
   rejected (``REJECTED_NOT_FINITE``); NaN and Inf never reach the output.
2. ``t`` more than ``max_gap`` before the last accepted stamp: the clock
   restarted (a simulation started over); differencing restarts
   (``CLOCK_RESET``, not counted).
3. ``dt < min_dt`` (a duplicate, a stamp going backwards, or one too close
   for differencing): rejected (``REJECTED_STAMP``).
4. ``dt > max_gap``: differencing restarts (``GAP``, not counted): the sample
   is the new reference, no velocity (``valid = False``), the filter is
   cleared. Rejected samples do not advance the last accepted stamp, so a
   persistent jump (a marker swap, a re-defined origin) is rejected for at
   most ``max_gap`` and then taken as the new reference.
5. ``|v_raw| > max_speed``: rejected (``REJECTED_SPEED``). At 40 Hz and
   5 m/s this refuses a jump of more than 0.125 m between samples.
6. Once a filtered velocity exists, ``|p_n - (p_m + v_f dt)| > max_jump``:
   rejected (``REJECTED_JUMP``). The position must stay within ``max_jump`` of
   the constant-velocity prediction: this bounds jumps across long intervals
   (dropouts up to ``max_gap``), where the speed rule alone allows up to
   ``max_speed * dt``, without refusing honest fast flight after a dropout.

**velocity_std** (1-sigma per axis) propagates white position noise of
``position_noise_std = sigma`` through both steps exactly. Consecutive raw
velocities share one position sample, so they are correlated; with ``c`` the
weight of the newest position in ``v_f``::

    first velocity:  var = 2 sigma**2 / dt**2,                     c = 1 / dt
    then:            var = beta**2 var + 2 alpha**2 sigma**2 / dt**2
                           - 2 alpha beta c sigma**2 / dt,         c = alpha / dt

At a constant ``dt`` this settles at ``var = 2 sigma**2 alpha**2 / ((2 - alpha) dt**2)``,
so ``std = sqrt(2) sigma / dt * sqrt(alpha**2 / (2 - alpha))``: 11.5 mm/s for
0.5 mm, 40 Hz and ``alpha = 0.5`` (differencing alone gives 28.3 mm/s). The
factor ``alpha / (2 - alpha)`` of white noise through the filter would
overstate it by ``1 / sqrt(alpha)``: the filter averages the anti-correlated
raw errors, which telescope.

Times are float seconds on the caller's time base (the pose stamps, i.e. the
measurement times, not arrival times). Vectors are NED, quaternions
``q_ned_frd`` as ``(w, x, y, z)``. No clocks, no I/O, no ROS.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Below this norm a quaternion carries no rotation and is refused.
_MIN_QUAT_NORM = 1e-6


class MocapVelocityError(ValueError):
    """An invalid parameter or a malformed input (wrong shape, not a number)."""


class SampleStatus(enum.Enum):
    """What :meth:`MocapVelocity.update` did with one sample."""

    OK = 'ok'                                    # accepted, velocity valid
    START = 'start'                              # first sample: reference only
    GAP = 'gap'                                  # after more than max_gap: restart
    CLOCK_RESET = 'clock_reset'                  # stamp far back: restart
    REJECTED_NOT_FINITE = 'rejected_not_finite'  # NaN/Inf input or zero quaternion
    REJECTED_STAMP = 'rejected_stamp'            # duplicate, backwards or dt < min_dt
    REJECTED_SPEED = 'rejected_speed'            # |v_raw| > max_speed
    REJECTED_JUMP = 'rejected_jump'              # too far from the predicted position

    @property
    def accepted(self) -> bool:
        """Whether the sample became the new reference (it is not an outlier)."""
        return not self.value.startswith('rejected')


@dataclass(frozen=True)
class MocapVelocityParams:
    """Parameters of :class:`MocapVelocity`, validated on construction.

    Attributes:
        lowpass_alpha: Weight of the new raw velocity (-), in (0, 1]; 1 = no
            filtering; 0.5 = the authors' 0.5/0.5.
        max_speed: Largest plausible differenced speed (m/s), > 0.
        max_jump: Largest distance (m), > 0, of a position from the
            constant-velocity prediction ``p_m + v_f dt``.
        max_gap: Longest interval (s), > min_dt, between accepted samples
            that is still differenced; longer restarts differencing.
        min_dt: Shortest interval (s), >= 0, that is differenced; closer,
            equal or backwards stamps are rejected.
        position_noise_std: White position noise per axis (m), >= 0, of the
            mocap; only sets ``velocity_std`` (0 = unknown).

    Raises:
        MocapVelocityError: On a value out of range, a non-number, NaN or Inf.
    """

    lowpass_alpha: float = 0.5
    max_speed: float = 5.0
    max_jump: float = 0.5
    max_gap: float = 0.25
    min_dt: float = 0.005
    position_noise_std: float = 0.0005

    def __post_init__(self) -> None:
        """Check every field and store it as a float."""
        rules = (
            ('lowpass_alpha', lambda v: 0.0 < v <= 1.0, 'in (0, 1]'),
            ('max_speed', lambda v: v > 0.0, '> 0'),
            ('max_jump', lambda v: v > 0.0, '> 0'),
            ('max_gap', lambda v: v > 0.0, '> 0'),
            ('min_dt', lambda v: v >= 0.0, '>= 0'),
            ('position_noise_std', lambda v: v >= 0.0, '>= 0'),
        )
        for name, ok, rule in rules:
            value = getattr(self, name)
            if isinstance(value, bool):
                raise MocapVelocityError(f'{name} must be a number, got {value!r}')
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise MocapVelocityError(f'{name} must be a number, got {value!r}') from None
            if not math.isfinite(number) or not ok(number):
                raise MocapVelocityError(f'{name} must be finite and {rule}, got {value!r}')
            object.__setattr__(self, name, number)
        if self.min_dt >= self.max_gap:
            raise MocapVelocityError(
                f'min_dt ({self.min_dt} s) must be smaller than max_gap ({self.max_gap} s)')


@dataclass(frozen=True)
class VelocityOutput:
    """Result of one :meth:`MocapVelocity.update`.

    Attributes:
        t: Stamp of the sample (s), as given.
        velocity_ned: Filtered NED velocity (m/s), shape (3,); the last valid
            one (zeros before any) when ``valid`` is False.
        valid: Whether ``velocity_ned`` is a velocity from this sample.
        position_ned: NED position (m) of the last accepted sample (this one
            when ``accepted``; zeros before any).
        q_ned_frd: Unit FRD->NED attitude ``(w, x, y, z)``, ``w >= 0``, of the
            last accepted sample (identity before any).
        velocity_std: 1-sigma noise per axis of ``velocity_ned`` (m/s) from
            ``position_noise_std``; 0 when not ``valid``.
        rejected: Samples rejected since the start (count).
        status: What happened to the sample.
        delay: How long before ``t`` the motion that ``velocity_ned`` describes
            happened (s): half the differencing interval, aged through the
            low-pass, ``d[n] = alpha dt/2 + beta (d[n-1] + dt)``; 0 when not valid.
    """

    t: float
    velocity_ned: FloatArray
    valid: bool
    position_ned: FloatArray
    q_ned_frd: FloatArray
    velocity_std: float
    rejected: int
    status: SampleStatus = field(default=SampleStatus.OK)
    delay: float = 0.0

    @property
    def accepted(self) -> bool:
        """Whether the sample was accepted (position and attitude are this sample's)."""
        return self.status.accepted


def plausible_velocity(v_ned: ArrayLike, max_speed: float) -> bool:
    """Whether a velocity (m/s) is a finite 3-vector no faster than ``max_speed`` (m/s).

    The check that GPS velocities pass before they reach the estimator.
    """
    v = np.asarray(v_ned, dtype=np.float64)
    return v.shape == (3,) and bool(np.all(np.isfinite(v))) and (
        float(np.linalg.norm(v)) <= max_speed)


class MocapVelocity:
    """Differenced, low-passed, outlier-checked velocity from mocap poses.

    See the module docstring for the rules and formulas.

    Args:
        params: Validated parameters.
    """

    def __init__(self, params: MocapVelocityParams) -> None:
        """Create an estimator waiting for its first sample."""
        self.params = params
        self._rejected = 0
        self._restarts = 0
        self.reset()

    def reset(self) -> None:
        """Forget the reference sample and the filter (the rejection count is kept)."""
        self._t: float | None = None               # last accepted stamp (s)
        self._p = np.zeros(3)                      # last accepted position (m, NED)
        self._q = np.array([1.0, 0.0, 0.0, 0.0])   # last accepted attitude (w, x, y, z)
        self._v: FloatArray | None = None          # filtered velocity (m/s, NED)
        self._var = 0.0                            # its noise variance per axis (m^2/s^2)
        self._weight = 0.0                         # weight of _p's noise in _v (1/s)
        self._delay = 0.0                          # age of the motion _v describes (s)

    @property
    def rejected(self) -> int:
        """Samples rejected since the start (not finite, bad stamp, speed, jump)."""
        return self._rejected

    @property
    def restarts(self) -> int:
        """Times differencing restarted after the first sample (gaps, clock resets)."""
        return self._restarts

    def update(self, t: float, position_ned: ArrayLike, q_ned_frd: ArrayLike) -> VelocityOutput:
        """Take one mocap sample.

        Args:
            t: The pose's stamp (s): the measurement time, not the arrival time.
            position_ned: Position of the body origin (m, NED), 3 values.
            q_ned_frd: Attitude FRD->NED ``(w, x, y, z)``, any non-zero norm.

        Returns:
            The velocity and the status of this sample.

        Raises:
            MocapVelocityError: If an input has the wrong shape or is not a number
                (NaN and Inf are rejected and counted, not raised).
        """
        t, p, q = _inputs(t, position_ned, q_ned_frd)
        q_norm = float(np.linalg.norm(q))
        if not (math.isfinite(t) and np.all(np.isfinite(p)) and math.isfinite(q_norm)
                and q_norm >= _MIN_QUAT_NORM):
            return self._reject(t, SampleStatus.REJECTED_NOT_FINITE)
        q = q / q_norm
        if q[0] < 0.0:
            q = -q
        if self._t is None:
            return self._restart(t, p, q, SampleStatus.START)
        dt = t - self._t
        if dt < -self.params.max_gap:
            return self._restart(t, p, q, SampleStatus.CLOCK_RESET)
        if dt < self.params.min_dt or dt <= 0.0:
            return self._reject(t, SampleStatus.REJECTED_STAMP)
        if dt > self.params.max_gap:
            return self._restart(t, p, q, SampleStatus.GAP)
        v_raw = (p - self._p) / dt
        if float(np.linalg.norm(v_raw)) > self.params.max_speed:
            return self._reject(t, SampleStatus.REJECTED_SPEED)
        if self._v is not None and (
                float(np.linalg.norm(p - (self._p + self._v * dt))) > self.params.max_jump):
            return self._reject(t, SampleStatus.REJECTED_JUMP)
        self._filter(v_raw, dt)
        self._t, self._p, self._q = t, p, q
        return self._output(t, SampleStatus.OK)

    # ---- internals --------------------------------------------------------------------

    def _filter(self, v_raw: FloatArray, dt: float) -> None:
        """Low-pass step and exact noise propagation (module docstring)."""
        sigma2 = self.params.position_noise_std ** 2
        if self._v is None:
            self._v = v_raw
            self._var = 2.0 * sigma2 / dt ** 2
            self._weight = 1.0 / dt
            self._delay = 0.5 * dt
            return
        alpha = self.params.lowpass_alpha
        beta = 1.0 - alpha
        self._v = alpha * v_raw + beta * self._v
        self._delay = alpha * 0.5 * dt + beta * (self._delay + dt)
        self._var = max(0.0, beta ** 2 * self._var + 2.0 * alpha ** 2 * sigma2 / dt ** 2
                        - 2.0 * alpha * beta * self._weight * sigma2 / dt)
        self._weight = alpha / dt

    def _restart(self, t: float, p: FloatArray, q: FloatArray,
                 status: SampleStatus) -> VelocityOutput:
        if status is not SampleStatus.START:
            self._restarts += 1
        self.reset()
        self._t, self._p, self._q = t, p, q
        return self._output(t, status)

    def _reject(self, t: float, status: SampleStatus) -> VelocityOutput:
        self._rejected += 1
        return self._output(t, status)

    def _output(self, t: float, status: SampleStatus) -> VelocityOutput:
        valid = status is SampleStatus.OK
        v = self._v if self._v is not None else np.zeros(3)
        return VelocityOutput(
            t=t, velocity_ned=v.copy(), valid=valid, position_ned=self._p.copy(),
            q_ned_frd=self._q.copy(), velocity_std=math.sqrt(self._var) if valid else 0.0,
            rejected=self._rejected, status=status,
            delay=self._delay if valid else 0.0)


def _inputs(t: object, position_ned: ArrayLike,
            q_ned_frd: ArrayLike) -> tuple[float, FloatArray, FloatArray]:
    """The inputs as a float and float arrays of shapes (3,) and (4,)."""
    try:
        t_s = float(t)  # type: ignore[arg-type]
        p = np.array(position_ned, dtype=np.float64)
        q = np.array(q_ned_frd, dtype=np.float64)
    except (TypeError, ValueError):
        raise MocapVelocityError(
            f'expected a stamp, a 3-vector and a quaternion, got {t!r}, {position_ned!r}, '
            f'{q_ned_frd!r}') from None
    if p.shape != (3,):
        raise MocapVelocityError(f'position_ned must have 3 values, got shape {p.shape}')
    if q.shape != (4,):
        raise MocapVelocityError(f'q_ned_frd must be (w, x, y, z), got shape {q.shape}')
    return t_s, p, q
