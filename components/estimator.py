"""Target estimators: the inertial position and velocity from sonar pings (paper III).

``PingFilter`` holds what any such filter shares (ping bookkeeping, the initial polar
fix, the process noise, the estimate and its state); ``TargetEstimator`` is the paper's
UKF and ``components.ekf.EkfTargetEstimator`` an EKF for comparison.

State X = [x, y, vx, vy] [m, m, m/s, m/s], constant velocity:

    X(k+1) = F X(k),   F = [[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]]
    Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]   (white acceleration, PSD q [m^2/s^3])

Measurement z = [range, bearing] from a sensor at (sx, sy) [m], heading spsi
[rad], given with each ping:

    h(X) = [hypot(x - sx, y - sy), wrap(atan2(y - sy, x - sx) - spsi)]
    R = diag(sigma_range^2, sigma_bearing^2)

For the UKF, filterpy's ``UnscentedKalmanFilter`` with ``MerweScaledSigmaPoints`` holds
the filter; its predict and update are done by our methods of the same arithmetic in the
same order (bit for bit, tested), without filterpy's bookkeeping copies, the measurement
sigma points as pairs of Python floats; bearing residuals are wrapped to (-pi, pi] and the
bearing mean of the sigma points is a circular mean (the central point plus the weighted
mean of the wrapped deviations from it).  The filter is initialised from the first valid
ping's polar fix, never from zeros.
"""

import math
from typing import NamedTuple

import numpy as np

from components import lapack, validation
from components.angles import wrap_angle
from components.filterpy_deferred import (MerweScaledSigmaPoints, Q_continuous_white_noise,
                                          UnscentedKalmanFilter)

_DIM_X = 4
_PI = math.pi
# Most process-noise matrices kept (one per distinct dt).
_Q_CACHE_SIZE = 64


class Estimate(NamedTuple):
    """Target x, y [m], vx, vy [m/s], position std devs std_x, std_y [m]."""
    x: float
    y: float
    vx: float
    vy: float
    std_x: float
    std_y: float
    initialized: bool


def constant_velocity(state, dt):
    """Constant-velocity transition of [x, y, vx, vy] over dt [s]."""
    out = state.copy()
    out[0] += dt * state[2]
    out[1] += dt * state[3]
    return out


def range_bearing(state, sx, sy, spsi):
    """h(X): range [m] and body-frame bearing [rad] seen from (sx, sy, spsi)."""
    dx = state.item(0) - sx  # Python floats: cheaper arithmetic than numpy scalars
    dy = state.item(1) - sy
    return (math.hypot(dx, dy), wrap_angle(math.atan2(dy, dx) - spsi))


def range_bearing_pairs(states, sx, sy, spsi):
    """``range_bearing`` of every row of the (n, 4) array ``states``, as a list of
    (range, bearing) pairs of Python floats: the same float operations on the rows as
    Python lists (one ``tolist``, no frame and no numpy scalar per row)."""
    hypot, atan2 = math.hypot, math.atan2
    pairs = []
    for x, y, *_ in states.tolist():
        dx = x - sx
        dy = y - sy
        bearing = atan2(dy, dx) - spsi
        pairs.append((hypot(dx, dy), bearing if -_PI < bearing < _PI else wrap_angle(bearing)))
    return pairs


def range_bearing_rows(states, sx, sy, spsi):
    """``range_bearing_pairs`` as an (n, 2) array."""
    return np.array(range_bearing_pairs(states, sx, sy, spsi))


def measurement_residual(a, b):
    """z residual a - b with the bearing wrapped to (-pi, pi]."""
    return np.array((a[0] - b[0], wrap_angle(a[1] - b[1])))


def _wrapped_rows(pairs, range_ref, bearing_ref):
    """The (n, 2) array of (range - range_ref, bearing - bearing_ref) of the (range,
    bearing) ``pairs``, the bearing differences wrapped to (-pi, pi] (``wrap_angle``, called
    only outside (-pi, pi), where a difference is its own wrap)."""
    flat = []
    for r, b in pairs:
        d = b - bearing_ref
        flat += (r - range_ref, d if -_PI < d < _PI else wrap_angle(d))
    return np.array(flat).reshape(len(pairs), 2)  # C order; a flat list converts faster


def _circular_mean(pairs, weights):
    """Weighted mean (range, bearing) of (range, bearing) ``pairs``, circular in the bearing:
    the first pair plus sum_i w_i (pair_i - pair_0), the bearing deviations wrapped, the
    mean bearing wrapped (one BLAS product, the rest in Python floats: the same IEEE
    operations as on arrays)."""
    r0, b0 = pairs[0]
    d_range, d_bearing = np.dot(weights, _wrapped_rows(pairs, r0, b0)).tolist()
    return r0 + d_range, wrap_angle(b0 + d_bearing)


def measurement_mean(sigmas, weights):
    """Weighted mean of measurement sigma points (rows), circular in the bearing."""
    return np.array(_circular_mean(sigmas.tolist(), weights))


def state_transform(sigmas, wm, wc, noise_cov, mean_fn=None, residual_fn=None):
    """filterpy's ``unscented_transform`` of the state sigma points X_i (rows), the same
    operations: x = sum_i wm_i X_i, y_i = X_i - x, P = y^T (diag(wc) y) + Q, with
    diag(wc) y formed as the row scaling wc_i y_i it is (exact: no 9 x 9 product).  This
    filter has no x_mean_fn or residual_x (``mean_fn``/``residual_fn`` are for the
    signature)."""
    x = np.dot(wm, sigmas)
    y = sigmas - x
    cov = np.dot(y.T, np.multiply(wc[:, np.newaxis], y, order="C"))
    cov += noise_cov
    return x, cov


def measurement_transform(sigmas, wm, wc, noise_cov, mean_fn=None, residual_fn=None):
    """filterpy's unscented transform for the (range, bearing) sigma points, for all points
    at once: z = measurement_mean, P_z = sum_i wc_i r_i r_i^T + R with r_i the wrapped
    residuals (``mean_fn``/``residual_fn`` are accepted for filterpy's signature)."""
    return _measurement_moments(sigmas, wm, wc, noise_cov)[:2]


def _measurement_moments(sigmas, wm, wc, noise_cov):
    # measurement_transform's z and P_z, and its wrapped residuals r_i (rows)
    mean, cov, res = _pair_moments(sigmas.tolist(), wm, wc, noise_cov)
    return np.array(mean), cov, res


def _pair_moments(pairs, wm, wc, noise_cov):
    """``_measurement_moments`` of the sigma points given as (range, bearing) pairs: the
    mean as a pair of floats, P_z and the wrapped residuals r_i (an (n, 2) array)."""
    mean = _circular_mean(pairs, wm)
    res = _wrapped_rows(pairs, *mean)
    return mean, (res.T * wc) @ res + noise_cov, res


class _MerwePoints(MerweScaledSigmaPoints):
    """filterpy's scaled sigma points, all 2n + 1 built at once: x, x + U_k, x - U_k with
    U^T U = (n + lambda) P.  U is the transposed lower Cholesky factor of
    ``numpy.linalg.cholesky`` (LAPACK dpotrf on the lower triangle), by numpy's own gufunc
    without the public function's checks (``components.lapack.cholesky_lower``; a P that is
    not positive definite raises numpy's ``LinAlgError``): the factor the Estimator took
    from scipy's LAPACK before, bit for bit on every factor of the paper lap
    (docs/performance.md), without importing scipy.  filterpy's default square root,
    ``scipy.linalg.cholesky``, is never called."""

    def __init__(self, n, alpha, beta, kappa):
        super().__init__(n, alpha, beta, kappa)
        lambda_ = self.alpha ** 2 * (self.n + self.kappa) - self.n
        self._scale = self.n + lambda_

    def sigma_points(self, x, P):
        upper = lapack.cholesky_lower(self._scale * P).T
        n = self.n
        # Column-major, as np.vstack made it from the transposed factor: the BLAS products
        # downstream (np.dot, @) sum in an order that depends on the layout.
        sigmas = np.empty((2 * n + 1, n), order="F")
        sigmas[0] = x
        np.add(x, upper, out=sigmas[1:n + 1])
        np.subtract(x, upper, out=sigmas[n + 1:])
        return sigmas


class _ConstantVelocityUKF(UnscentedKalmanFilter):
    """filterpy's UKF with its per-sigma-point loops done for all points at once: the
    constant-velocity transition, the measurement function and the state/measurement
    cross-covariance.  Its ``measurement_transform`` is the update's UT; ``predict_cv``
    and ``update_range_bearing`` are filterpy's ``predict`` and ``update`` without their
    bookkeeping."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._z_residuals = (None, None, None)

    def compute_process_sigmas(self, dt, fx=None, **fx_args):
        sigmas = self.points_fn.sigma_points(self.x, self.P)
        sigmas[:, :2] += dt * sigmas[:, 2:]
        self.sigmas_f = sigmas

    def measurement_transform(self, sigmas, wm, wc, noise_cov, mean_fn=None,
                              residual_fn=None):
        """``measurement_transform``, keeping its residuals: filterpy's update calls
        ``cross_variance`` next with the same sigma points and mean."""
        mean, cov, res = _measurement_moments(sigmas, wm, wc, noise_cov)
        self._z_residuals = (sigmas, mean, res)
        return mean, cov

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        sigmas, mean, dz = self._z_residuals
        if sigmas is not sigmas_h or mean is not z:
            dz = _wrapped_rows(sigmas_h.tolist(), *z.tolist())
        return ((sigmas_f - x).T * self.Wc) @ dz

    def predict_cv(self, dt):
        """filterpy's ``predict(dt, UT=state_transform)``, its arithmetic alone: the process
        sigma points, their unscented transform plus Q into x and P, the sigma points of
        the new (x, P) for the next update; without the copies into ``x_prior`` and
        ``P_prior`` that nothing here reads."""
        self.compute_process_sigmas(dt)
        self.x, self.P = state_transform(self.sigmas_f, self.Wm, self.Wc, self.Q)
        self.sigmas_f = self.points_fn.sigma_points(self.x, self.P)

    def update_range_bearing(self, z, sx, sy, spsi):
        """filterpy's ``update(z, UT=measurement_transform, hx=range_bearing from (sx, sy,
        spsi))``, its arithmetic alone, in its order: the measurement sigma points, their
        transform (z_p, S), S^-1, P_xz, K = P_xz S^-1, the wrapped residual y, x + K y and
        P - K (S K^T); without the copies into ``z``, ``x_post`` and ``P_post`` and the
        likelihood resets that nothing here reads. The measurement sigma points stay
        (range, bearing) pairs of Python floats (``sigmas_h`` is not kept): the products
        are numpy's, on arrays of the same values and layout, and the elementwise
        differences and sums the same IEEE operations on floats as on arrays."""
        (zp_range, zp_bearing), self.S, dz = _pair_moments(
            range_bearing_pairs(self.sigmas_f, sx, sy, spsi), self.Wm, self.Wc, self.R)
        self.SI = self.inv(self.S)
        pxz = ((self.sigmas_f - self.x).T * self.Wc) @ dz  # cross_variance, same residuals
        self.K = np.dot(pxz, self.SI)
        self.y = np.array((z[0] - zp_range, wrap_angle(z[1] - zp_bearing)))  # residual_z
        self.x = np.add(self.x, np.dot(self.K, self.y))
        self.P = self.P - np.dot(self.K, np.dot(self.S, self.K.T))


def white_acceleration_q(dt, accel_psd):
    """Q over dt [s] of a white acceleration with spectral density accel_psd [m^2/s^3]."""
    return Q_continuous_white_noise(dim=2, dt=dt, spectral_density=accel_psd,
                                    block_size=2, order_by_dim=False)


class PingFilter:
    """A constant-velocity target filter fed with range/bearing pings.

    Subclasses create ``self._filter`` (a filterpy filter with ``x``, ``P``, ``Q``, ``R``)
    in ``__init__`` before calling ``reset`` and implement ``_update(z, sx, sy, spsi)``
    and ``_predict(dt)``.
    """

    def __init__(self, sigma_range, sigma_bearing, accel_psd, init_velocity_std):
        self.sigma_range = validation.positive("sigma_range", sigma_range)
        self.sigma_bearing = validation.positive("sigma_bearing", sigma_bearing)
        self.accel_psd = validation.non_negative("accel_psd", accel_psd)
        self.init_velocity_std = validation.positive("init_velocity_std",
                                                     init_velocity_std)
        self.R = np.diag([self.sigma_range ** 2, self.sigma_bearing ** 2])
        self._q_by_dt = {}

    def reset(self):
        """Forget everything: uninitialised, no ping processed."""
        self._filter.x = np.zeros(_DIM_X)
        self._filter.P = np.eye(_DIM_X)
        self._initialized = False
        self._last_count = 0
        self._seen_count = False
        self._restored()

    @property
    def initialized(self):
        """True once a valid ping has initialised the filter."""
        return self._initialized

    def observe(self, count, valid, range, bearing, sensor_x, sensor_y,
                sensor_psi):
        """Process a ping once: initialise or update on a new valid count.

        Returns True when the ping was used.  The count is recorded as
        processed whether or not the ping was valid.
        """
        # pylint: disable=redefined-builtin,too-many-arguments
        count = int(count)
        if self._seen_count and count == self._last_count:
            return False
        self._last_count = count
        self._seen_count = True
        if not valid:
            return False
        finite = math.isfinite
        if not (finite(range) and finite(bearing) and finite(sensor_x) and finite(sensor_y)
                and finite(sensor_psi)):
            for name, value in (("range", range), ("bearing", bearing),
                                ("sensor_x", sensor_x), ("sensor_y", sensor_y),
                                ("sensor_psi", sensor_psi)):
                if not finite(value):
                    raise ValueError(f"{name} must be finite (got {value!r})")
        if self._initialized:
            self._update(np.array((range, bearing)), sensor_x, sensor_y, sensor_psi)
            self._filter.P = 0.5 * (self._filter.P + self._filter.P.T)
        else:
            self._initialize(range, bearing, sensor_x, sensor_y, sensor_psi)
        return True

    def _initialize(self, rng, brg, sx, sy, spsi):
        # Polar fix and its covariance J R J^T; the tangential spread uses
        # max(range, sigma_range) so P stays positive definite at range 0.
        theta = spsi + brg
        c = math.cos(theta)
        s = math.sin(theta)
        rho = max(rng, self.sigma_range)
        jac = np.array(((c, -rho * s), (s, rho * c)))
        p = np.zeros((_DIM_X, _DIM_X))
        p[:2, :2] = jac @ self.R @ jac.T
        p[2, 2] = p[3, 3] = self.init_velocity_std ** 2
        self._filter.x = np.array((sx + rng * c, sy + rng * s, 0.0, 0.0))
        self._filter.P = p
        self._initialized = True
        self._restored()

    def predict(self, dt):
        """Propagate the estimate by dt [s] > 0 (no-op before initialisation)."""
        validation.time_step("dt", dt)
        if not self._initialized:
            return
        self._filter.Q = self._process_noise(dt)
        self._predict(dt)

    def _process_noise(self, dt):
        # Q per dt, kept: a master's clock (t1 - t in nanoseconds) gives steps that differ
        # in the last bits, but few distinct ones (15 in the paper run).  Read-only, shared.
        q = self._q_by_dt.get(dt)
        if q is None:
            if len(self._q_by_dt) >= _Q_CACHE_SIZE:
                self._q_by_dt.clear()
            q = self._q_by_dt[dt] = white_acceleration_q(dt, self.accel_psd)
            q.flags.writeable = False
        return q

    def estimate(self):
        """Current ``Estimate`` (zeros, initialized=False before any fix)."""
        if not self._initialized:
            return Estimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False)
        x = self._filter.x.tolist()
        p = self._filter.P
        return Estimate(x[0], x[1], x[2], x[3], math.sqrt(max(p.item(0, 0), 0.0)),
                        math.sqrt(max(p.item(1, 1), 0.0)), True)

    def get_state(self):
        """JSON-serialisable state: x, P, last processed count, initialised."""
        return {"x": self._filter.x.tolist(), "P": self._filter.P.tolist(),
                "last_count": self._last_count, "seen_count": self._seen_count,
                "initialized": self._initialized}

    def set_state(self, state):
        """Restore a state from ``get_state``."""
        x = np.array(state["x"], dtype=float)
        p = np.array(state["P"], dtype=float)
        if x.shape != (_DIM_X,) or p.shape != (_DIM_X, _DIM_X):
            raise ValueError(f"x must have shape (4,) and P (4, 4) "
                             f"(got {x.shape} and {p.shape})")
        self._filter.x = x
        self._filter.P = p
        self._last_count = int(state["last_count"])
        self._seen_count = bool(state["seen_count"])
        self._initialized = bool(state["initialized"])
        self._restored()

    def _restored(self):
        """Called whenever x and P were set from outside the filter's own steps."""

    def _update(self, z, sx, sy, spsi):
        raise NotImplementedError

    def _predict(self, dt):
        raise NotImplementedError


class TargetEstimator(PingFilter):
    """Range/bearing UKF with a constant-velocity target model."""

    def __init__(self, sigma_range=0.5, sigma_bearing=math.radians(1.0),
                 accel_psd=1e-4, alpha=1e-3, beta=2.0, kappa=0.0,
                 init_velocity_std=1.0):
        super().__init__(sigma_range, sigma_bearing, accel_psd, init_velocity_std)
        self.alpha = validation.positive("alpha", alpha)
        self.beta = validation.real("beta", beta)
        self.kappa = validation.greater_than("kappa", kappa, -_DIM_X, "-dim_x")
        self._points = _MerwePoints(_DIM_X, self.alpha, self.beta, self.kappa)
        self._filter = _ConstantVelocityUKF(
            dim_x=_DIM_X, dim_z=2, dt=1.0, hx=range_bearing,
            fx=constant_velocity, points=self._points,
            z_mean_fn=measurement_mean, residual_z=measurement_residual)
        self._filter.R = self.R
        # S^-1: filterpy's default numpy.linalg.inv, by numpy's gufunc without its checks
        self._filter.inv = lapack.inv
        self.reset()

    def _restored(self):
        self._sigmas_fresh = False

    def _update(self, z, sx, sy, spsi):
        ukf = self._filter
        if not self._sigmas_fresh:
            # filterpy's update uses the sigma points predict() left for
            # (x, P); rebuild them after an init, update or set_state.
            ukf.sigmas_f = self._points.sigma_points(ukf.x, ukf.P)
        ukf.update_range_bearing(z, sx, sy, spsi)
        self._sigmas_fresh = False

    def _predict(self, dt):
        self._filter.predict_cv(dt)
        self._sigmas_fresh = True
