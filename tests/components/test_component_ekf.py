"""The EKF shares the UKF's model and bookkeeping; checked against hand-derived values
and against the UKF on the same pings."""
import json
import math

import numpy as np
import pytest

from components.ekf import EkfTargetEstimator, range_bearing_jacobian
from components.estimator import TargetEstimator, range_bearing
from components.sonar import Sonar


def test_jacobian_matches_finite_differences():
    state = np.array([30.0, -12.0, 0.5, 0.2])
    sensor = (2.0, 3.0, 0.4)
    jac = range_bearing_jacobian(state, *sensor)
    eps = 1e-6
    for j in range(4):
        d = np.zeros(4)
        d[j] = eps
        numeric = (np.array(range_bearing(state + d, *sensor))
                   - np.array(range_bearing(state - d, *sensor))) / (2 * eps)
        assert jac[:, j] == pytest.approx(numeric, abs=1e-8)


def test_initialised_like_the_ukf_and_only_once_per_ping():
    ekf, ukf = EkfTargetEstimator(), TargetEstimator()
    for f in (ekf, ukf):
        assert f.observe(1, True, 25.0, 0.5, 3.0, -4.0, 0.3)
        assert not f.observe(1, True, 99.0, 0.0, 0.0, 0.0, 0.0)
    assert ekf.estimate() == ukf.estimate()


def _track(filter_, seed=5, steps=1200, dt=0.1):
    """A target on a straight line seen from a sensor circling it; RMSE after 30 s."""
    sonar = Sonar(seed=seed, sample_period=dt)
    sonar.reset(0.0)
    errors, raw = [], []
    for k in range(steps):
        t = k * dt
        tx, ty = 10.0 + 0.4 * t, -5.0 + 0.1 * t
        sx, sy, spsi = tx - 35.0 * math.cos(0.01 * t), ty - 35.0 * math.sin(0.01 * t), 0.01 * t
        p = sonar.ping(t, sx, sy, spsi, tx, ty)
        filter_.observe(p.count, p.valid, p.range, p.bearing, p.sensor_x, p.sensor_y,
                        p.sensor_psi)
        e = filter_.estimate()
        if t >= 30.0:
            errors.append(math.hypot(e.x - tx, e.y - ty))
            a = p.sensor_psi + p.bearing
            raw.append(math.hypot(p.sensor_x + p.range * math.cos(a) - tx,
                                  p.sensor_y + p.range * math.sin(a) - ty))
        filter_.predict(dt)
    return math.sqrt(np.mean(np.square(errors))), math.sqrt(np.mean(np.square(raw)))


def test_ekf_filters_the_noise_about_as_well_as_the_ukf():
    ekf_rmse, raw_rmse = _track(EkfTargetEstimator())
    ukf_rmse, _ = _track(TargetEstimator())
    assert ekf_rmse < 0.5 * raw_rmse
    assert ekf_rmse == pytest.approx(ukf_rmse, rel=0.2)


def test_state_round_trip_continues_identically():
    f = EkfTargetEstimator()
    f.observe(1, True, 30.0, 0.1, 0.0, 0.0, 0.0)
    f.predict(0.1)
    saved = json.loads(json.dumps(f.get_state()))
    f.observe(2, True, 30.2, 0.12, 0.1, 0.0, 0.0)
    f.predict(0.1)
    after = f.estimate()
    g = EkfTargetEstimator()
    g.set_state(saved)
    g.observe(2, True, 30.2, 0.12, 0.1, 0.0, 0.0)
    g.predict(0.1)
    assert g.estimate() == after


def test_rejects_bad_parameters():
    with pytest.raises(ValueError, match="sigma_bearing"):
        EkfTargetEstimator(sigma_bearing=-1.0)
