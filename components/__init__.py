"""Pure-Python models of the AUV target-tracking loop (no FMI).

Modules, each doing one thing (SI units, radians):

- ``angles``: ``wrap_angle`` into (-pi, pi].
- ``validation``: parameter checks raising ``ValueError``.
- ``target``: ``CircularTarget``, the target's circle, eq. (21).
- ``vehicle``: ``Vehicle``, INFANTE 3-DOF dynamics with current, eqs. (1)-(8), RK4.
- ``sonar``: ``Sonar``, noisy range/bearing pings on a schedule.
- ``estimator``: ``TargetEstimator``, filterpy UKF, eqs. (9)-(20); ``ekf``: an EKF
  for comparison.
- ``filterpy_deferred``: filterpy's filters without the scipy modules they never
  call (the only module that imports filterpy).
- ``lapack``: ``cholesky_lower`` and ``inv``, numpy.linalg's bit for bit without its
  per-call checks (the UKF's factors and S^-1).
- ``guidance``: ``pure_pursuit``.
- ``controller``: ``PID`` and ``TrackingController`` (heading, surge, strategy).

Stateful components offer ``reset()``, ``get_state() -> dict`` (JSON-safe) and
``set_state(dict)``.
"""
