"""EKF estimate of the target's inertial position and velocity, for comparison with the
paper's UKF (same model, same noise, same initialisation: ``PingFilter``).

filterpy's ``ExtendedKalmanFilter`` with the linearised range/bearing measurement

    H = [[ dx/rho,     dy/rho,    0, 0],
         [-dy/rho^2,   dx/rho^2,  0, 0]],   (dx, dy) = (x - sx, y - sy), rho = hypot(dx, dy)

and the constant-velocity transition F(dt); bearing residuals wrapped to (-pi, pi].

filterpy's EKF update inverts S with ``scipy.linalg.inv``, whose bits differ from
``numpy.linalg.inv``'s in the last place for 9654 of the 14398 S of a paper lap, so this
module imports ``scipy.linalg`` (0.26 s; the UKF needs no scipy): with the EKF, not at its
first update (``components.filterpy_deferred`` defers filterpy's own import of it), since a
self-contained FMU carries what its instance imports before it sees a ping.
"""
import math

import numpy as np
import scipy.linalg  # noqa: F401  (filterpy's EKF.update calls scipy.linalg.inv)

from components.estimator import (_DIM_X, PingFilter, measurement_residual,
                                  range_bearing)
from components.filterpy_deferred import ExtendedKalmanFilter


def range_bearing_jacobian(state, sx, sy, spsi):
    """dh/dX of ``range_bearing`` at state (rho floored at 1e-9 m)."""
    dx = state[0] - sx
    dy = state[1] - sy
    rho2 = max(dx * dx + dy * dy, 1e-18)
    rho = math.sqrt(rho2)
    return np.array(((dx / rho, dy / rho, 0.0, 0.0),
                     (-dy / rho2, dx / rho2, 0.0, 0.0)))


class EkfTargetEstimator(PingFilter):
    """Range/bearing EKF with a constant-velocity target model."""

    def __init__(self, sigma_range=0.5, sigma_bearing=math.radians(1.0),
                 accel_psd=1e-4, init_velocity_std=1.0):
        super().__init__(sigma_range, sigma_bearing, accel_psd, init_velocity_std)
        self._filter = ExtendedKalmanFilter(dim_x=_DIM_X, dim_z=2)
        self._filter.R = self.R
        self._f_dt = None
        self.reset()

    def _update(self, z, sx, sy, spsi):
        sensor = (sx, sy, spsi)
        self._filter.update(z, range_bearing_jacobian, range_bearing, args=sensor,
                            hx_args=sensor, residual=measurement_residual)

    def _predict(self, dt):
        if dt != self._f_dt:
            self._filter.F = np.array(((1.0, 0.0, dt, 0.0), (0.0, 1.0, 0.0, dt),
                                       (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
            self._f_dt = dt
        self._filter.predict()
