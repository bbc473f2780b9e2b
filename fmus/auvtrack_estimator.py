"""Estimator FMU: UKF estimate of the target's position and velocity from sonar pings."""
from components.estimator import TargetEstimator
from fmus.contract import par
from fmus.slave import ComponentSlave, defaults_of

_D = defaults_of(TargetEstimator)


class Estimator(ComponentSlave):
    """doStep(t, h): update with a new valid ping (if any), then predict to t + h."""

    role = "estimator"
    readers = {"_ping": ("ping_count", "valid", "range", "bearing", "sensor_x", "sensor_y",
                         "sensor_psi")}
    parameters = (
        par("sigma_range", "m", "range noise standard deviation assumed by the filter (R)",
            _D["sigma_range"]),
        par("sigma_bearing", "rad", "bearing noise standard deviation assumed by the filter (R)",
            _D["sigma_bearing"]),
        par("accel_psd", "m2/s3", "spectral density of the white target acceleration (Q)",
            _D["accel_psd"]),
        par("alpha", "1", "sigma-point spread (Merwe scaled sigma points)", _D["alpha"]),
        par("beta", "1", "prior-distribution parameter (2 for Gaussian)", _D["beta"]),
        par("kappa", "1", "secondary sigma-point scaling", _D["kappa"]),
        par("init_velocity_std", "m/s", "initial velocity standard deviation",
            _D["init_velocity_std"]),
    )

    def build(self):
        self.model = TargetEstimator(**self.parameter_values())

    def refresh(self):
        self.model.observe(*self._ping())
        self._show()

    def step(self, t, h):
        model = self.model
        model.observe(*self._ping())
        model.predict(h)
        self.publish(model.estimate())

    def _show(self):
        self.publish(self.model.estimate())
