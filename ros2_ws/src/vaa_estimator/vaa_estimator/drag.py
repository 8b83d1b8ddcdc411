"""The rotor-drag model as a body-velocity sensor, and an online estimate of c.

Paper eq. 4: with D = -T K_r V, K_r = diag(c, c, 0), the specific force is
``a = (D - T e3)/m``, so ``a_z = -T/m`` and ``a_x = c a_z V_x``,
``a_y = c a_z V_y``: the accelerometer measures the air-relative body
velocity ``V_xy = a_xy / (c a_z)``. In flight a_z is about -g (FRD), so
forward motion reads a negative a_x. The inversion is meaningless when the
thrust is near zero (on the ground, in free fall): ``body_velocity_from_drag``
returns None unless ``-a_z`` exceeds a threshold.

Beyond the paper (which calibrates c offline, Fig. 6): while an inertial
velocity is available, ``DragEstimator`` fits ``a_xy = c (a_z V_xy)`` by
exponentially forgotten least squares (a scalar recursive least squares
with time constant ``drag_adapt_time``), using the air-relative velocity
from the mocap/GPS velocity and the wind estimate; it adapts only while the
thrust is high and the air speed is informative, is bounded, and freezes
when aiding is lost so Filter 1 keeps the last good value.
"""

from __future__ import annotations

import math
from collections import deque

from vaa_estimator.params import EstimatorParams

Vec = tuple[float, float, float]


def body_velocity_from_drag(accel_frd: Vec, c: float, thrust_accel_min: float
                            ) -> tuple[float, float] | None:
    """(V_x, V_y) [m/s] from bias-corrected specific force [m/s^2, FRD] (eq. 4), or None."""
    a_z = accel_frd[2]
    if -a_z < thrust_accel_min or c <= 0.0:
        return None
    k = 1.0 / (c * a_z)
    return accel_frd[0] * k, accel_frd[1] * k


class DragEstimator:
    """Least squares of c and the wind in ``a_xy = c a_z [R^T (v - W)]_xy``, forgetting.

    Unknowns ``theta = (c, c W_n, c W_e)`` (W_z = 0): each IMU sample gives
    two linear equations (the estimator passes their means over 20 ms),
    ``a_x = c a_z (R^T v)_x - a_z (R^T)_{x,n} (c W_n) - a_z (R^T)_{x,e} (c W_e)``
    and the same for y, with the ground velocity v
    from mocap/GPS. Fitting the wind jointly keeps c observable: fitted
    against the filter's own wind estimate instead, any c is self-consistent
    (a wrong c makes a matching wrong wind). Normal equations with
    exponential forgetting (time constant ``drag_adapt_time``), solved by
    Cramer's rule every 0.1 s (``SOLVE_SAMPLES``) once they are well
    conditioned.

    Only the ground velocity's changes make c observable (in a steady hover
    only the product c W is); gusts, which the fit takes for a constant wind,
    make its residuals coloured for seconds. So the standard deviation of c is
    the sandwich (heteroscedasticity and autocorrelation consistent) one,
    ``[A^-1 S A^-1]_cc``: S is the Newey-West sum over 1 s blocks of the scores
    ``g_k = b_k - A_k theta`` (each block's own normal equations, kept for
    ``3 drag_adapt_time``, so the scores use the current theta), with Bartlett
    weights ``1 - l / (L + 1)`` on the products of blocks ``l = 1 .. L = 5``
    apart (longer than gusts stay correlated) and the squared weights of the
    forgetting.

    That deviation does not see a bias: a gust pushes the vehicle, so its
    velocity is correlated with the gust the fit cannot see, which biases c by
    about that correlation times ``sigma_gust / sigma_v`` (measured: +40 to +70 %
    in a slow figure-eight in 0.5 m/s gusts). So the fit is also required to
    be excited: ``excitation``, the ratio of the body ground velocity's
    standard deviation to the gusts' (``c`` times the regressor's standard
    deviation over that of the 1 s block means of the residual, in which the
    accelerometer noise has averaged out and the gusts have not), at least
    ``EXCITATION_MIN``.

    ``trusted`` is the last online c that was excited and had a standard
    deviation below the configured c's (``drag_coefficient_std``), with that
    deviation (None before): Filter 1 uses it instead of the configured c, and
    a passing wobble does not switch back.
    """

    BLOCK = 200                  # IMU samples per score block (1 s at 200 Hz)
    SOLVE_SAMPLES = 20           # IMU samples per solution (0.1 s at 200 Hz)
    LAGS = 5                     # Newey-West lags [blocks]
    EXCITATION_MIN = 2.5         # [-] sigma_v / sigma_gust (measured: 1.1-2.3 with 40-70 % bias)

    def __init__(self, params: EstimatorParams):
        """Start at the configured c, nothing learned."""
        self.p = params
        self.c = params.drag_coefficient
        self.std = math.nan          # [s/m] NaN until the first fit
        self.trusted: float | None = None   # [s/m] the last c more certain than the prior
        self.trusted_std = params.drag_coefficient_std
        self.adapting = False
        self._a = [0.0] * 9          # 3x3 normal matrix, row major
        self._b = [0.0] * 3
        self._theta = (params.drag_coefficient, 0.0, 0.0)
        self._blk_a = [0.0] * 9      # the current block's normal equations
        self._blk_b = [0.0] * 3
        self._blk_n = 0
        self._blocks: deque[tuple[list[float], list[float]]] = deque(
            maxlen=max(2 * self.LAGS + 1, int(3.0 * params.drag_adapt_time)))
        self._lam_block = 1.0
        self._blk_m = [0.0] * 10       # the block's sum x0, x0^2; per axis sum y, x0, x1, x2
        self.excitation = 0.0
        self._dt = self._lam = math.nan
        self.samples = 0             # IMU samples taken
        self._blk_t = 0.0            # [s] the current block's duration

    def update(self, dt: float, accel_frd: Vec, v_ned: Vec, r: tuple[float, ...],
               n: int = 1) -> None:
        """Add the mean of ``n`` IMU samples over ``dt``: specific force (FRD, bias-corrected).

        ``v_ned`` (ground velocity) and ``r`` are those of the last sample (over
        20 ms they change little: the aided v2 is smooth). The mean gives two
        rows of weight ``n``, the scale of a fit sample by sample.
        """
        p = self.p
        a_x, a_y, a_z = accel_frd
        if not p.drag_adapt or -a_z < p.thrust_accel_min or n < 1:
            self.adapting = False
            return
        self.adapting = True
        solve = (self.samples + n) // self.SOLVE_SAMPLES > self.samples // self.SOLVE_SAMPLES
        self.samples += n
        # body-frame ground velocity, and the rows
        # a_x = c a_z vb_x - a_z r00 (c W_n) - a_z r10 (c W_e), the same for y
        vb_x = r[0] * v_ned[0] + r[3] * v_ned[1] + r[6] * v_ned[2]
        vb_y = r[1] * v_ned[0] + r[4] * v_ned[1] + r[7] * v_ned[2]
        x0, x1, x2, y = a_z * vb_x, -a_z * r[0], -a_z * r[3], a_x
        z0, z1, z2, w = a_z * vb_y, -a_z * r[1], -a_z * r[4], a_y
        if dt != self._dt:                       # the IMU period rarely changes
            self._dt, self._lam = dt, math.exp(-dt / p.drag_adapt_time)
        lam = self._lam
        a, b, ba, bb, bm = self._a, self._b, self._blk_a, self._blk_b, self._blk_m
        # both rows at once, weight n, the symmetric 3x3 written out
        s00, s01, s02 = n * (x0 * x0 + z0 * z0), n * (x0 * x1 + z0 * z1), n * (x0 * x2 + z0 * z2)
        s11, s12, s22 = n * (x1 * x1 + z1 * z1), n * (x1 * x2 + z1 * z2), n * (x2 * x2 + z2 * z2)
        t0, t1, t2 = n * (x0 * y + z0 * w), n * (x1 * y + z1 * w), n * (x2 * y + z2 * w)
        a[0] = lam * a[0] + s00
        a[1] = a[3] = lam * a[1] + s01
        a[2] = a[6] = lam * a[2] + s02
        a[4] = lam * a[4] + s11
        a[5] = a[7] = lam * a[5] + s12
        a[8] = lam * a[8] + s22
        ba[0] += s00
        ba[1] = ba[3] = ba[1] + s01
        ba[2] = ba[6] = ba[2] + s02
        ba[4] += s11
        ba[5] = ba[7] = ba[5] + s12
        ba[8] += s22
        b[0] = lam * b[0] + t0
        b[1] = lam * b[1] + t1
        b[2] = lam * b[2] + t2
        bb[0] += t0
        bb[1] += t1
        bb[2] += t2
        bm[0] += n * (x0 + z0)
        bm[1] += s00                             # n (x0^2 + z0^2)
        bm[2] += n * y
        bm[3] += n * x0
        bm[4] += n * x1
        bm[5] += n * x2
        bm[6] += n * w
        bm[7] += n * z0
        bm[8] += n * z1
        bm[9] += n * z2
        self._blk_n += n
        self._blk_t += dt
        if self.samples >= p.drag_adapt_min_samples and solve:
            self._solve()
        if self._blk_n >= self.BLOCK:
            self._blocks.append((self._blk_a, self._blk_b, self._blk_m))
            self._lam_block = math.exp(-self._blk_t / p.drag_adapt_time)
            self._blk_a, self._blk_b, self._blk_n, self._blk_t = [0.0] * 9, [0.0] * 3, 0, 0.0
            self._blk_m = [0.0] * 10
            if self.samples >= p.drag_adapt_min_samples:
                self._update_std()

    @property
    def value(self) -> float:
        """[s/m] the c Filter 1 uses: the trusted online one, else the configured one."""
        return self.p.drag_coefficient if self.trusted is None else self.trusted

    @property
    def known(self) -> bool:
        """That c's relative standard deviation is below ``drag_confidence``."""
        std = self.p.drag_coefficient_std if self.trusted is None else self.trusted_std
        return std <= self.p.drag_confidence * self.value

    def _solve(self) -> None:
        a, b = self._a, self._b
        m00 = a[4] * a[8] - a[5] * a[7]
        det = a[0] * m00 - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6])
        scale = a[0] * a[4] * a[8]
        if scale <= 0.0 or det < 1e-6 * scale:       # not enough excitation yet
            return
        det_c = (b[0] * m00 - a[1] * (b[1] * a[8] - a[5] * b[2])
                 + a[2] * (b[1] * a[7] - a[4] * b[2]))
        det_n = (a[0] * (b[1] * a[8] - a[5] * b[2]) - b[0] * (a[3] * a[8] - a[5] * a[6])
                 + a[2] * (a[3] * b[2] - b[1] * a[6]))
        det_e = (a[0] * (a[4] * b[2] - b[1] * a[7]) - a[1] * (a[3] * b[2] - b[1] * a[6])
                 + b[0] * (a[3] * a[7] - a[4] * a[6]))
        c0, k = self.p.drag_coefficient, self.p.drag_adapt_range
        self.c = min(c0 * k, max(c0 / k, det_c / det))
        self._theta = (det_c / det, det_n / det, det_e / det)
        if (self.std < self.p.drag_coefficient_std and c0 / k < self.c < c0 * k
                and self.excitation >= self.EXCITATION_MIN):
            self.trusted, self.trusted_std = self.c, self.std

    def _update_std(self) -> None:
        """The sandwich standard deviation of c from the kept blocks (see the class)."""
        if len(self._blocks) <= 2 * self.LAGS:
            return
        a = self._a
        m00 = a[4] * a[8] - a[5] * a[7]
        det = a[0] * m00 - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6])
        if det <= 0.0:
            return
        # r = row 0 of A^-1; only r . g_k is needed: var = sum_kl w_kl (r.g_k)(r.g_l)
        r0 = m00 / det
        r1 = -(a[1] * a[8] - a[2] * a[7]) / det
        r2 = (a[1] * a[5] - a[2] * a[4]) / det
        th = self._theta
        lam2 = self._lam_block ** 2
        proj = []
        n = len(self._blocks)
        w_sum = rr = sx = sxx = 0.0                  # for the excitation: forgotten moments
        for age, (ba, bb, bm) in enumerate(reversed(self._blocks)):
            g0 = bb[0] - (ba[0] * th[0] + ba[1] * th[1] + ba[2] * th[2])
            g1 = bb[1] - (ba[3] * th[0] + ba[4] * th[1] + ba[5] * th[2])
            g2 = bb[2] - (ba[6] * th[0] + ba[7] * th[1] + ba[8] * th[2])
            proj.append((r0 * g0 + r1 * g1 + r2 * g2) * lam2 ** (0.5 * age))
            w = lam2 ** (0.5 * age)
            # block-mean residuals per axis at the current theta: white noise averages out
            # over the block, what is left is what the constant-wind model misses (gusts)
            for o in (2, 6):
                mean = (bm[o] - th[0] * bm[o + 1] - th[1] * bm[o + 2] - th[2] * bm[o + 3]) / \
                    self.BLOCK
                rr += w * mean * mean
            sx += w * bm[0]
            sxx += w * bm[1]
            w_sum += w
        var = 0.0
        for k in range(n):
            var += proj[k] * proj[k]
            for lag in range(1, min(self.LAGS, n - 1 - k) + 1):
                var += 2.0 * (1.0 - lag / (self.LAGS + 1)) * proj[k] * proj[k + lag]
        self.std = math.sqrt(max(var, 0.0))
        if rr > 0.0:
            n_x = 2.0 * self.BLOCK * w_sum                    # samples of x0 (two axes)
            var_x = max(0.0, sxx / n_x - (sx / n_x) ** 2)
            self.excitation = abs(self.c) * math.sqrt(var_x / (rr / (2.0 * w_sum)))
        c0, k = self.p.drag_coefficient, self.p.drag_adapt_range
        if (self.std < self.p.drag_coefficient_std and c0 / k < self.c < c0 * k
                and self.excitation >= self.EXCITATION_MIN):
            self.trusted, self.trusted_std = self.c, self.std
