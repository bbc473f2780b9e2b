"""EkfEstimator FMU: the Estimator role with an EKF instead of the UKF (for comparison)."""
from components.ekf import EkfTargetEstimator
from fmus.auvtrack_estimator import Estimator

_UKF_ONLY = ("alpha", "beta", "kappa")


class EkfEstimator(Estimator):
    """Same interface, parameters and timing as the Estimator; filterpy's EKF inside."""

    parameters = tuple(p for p in Estimator.parameters if p.name not in _UKF_ONLY)

    def build(self):
        self.model = EkfTargetEstimator(**self.parameter_values())
