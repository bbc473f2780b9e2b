import json
import math
import warnings

import numpy as np
import pytest

from components.angles import wrap_angle
from components.estimator import (_Q_CACHE_SIZE, Estimate, TargetEstimator,
                                  _MerwePoints, measurement_mean,
                                  measurement_residual, range_bearing, range_bearing_rows,
                                  state_transform, white_acceleration_q)
from components.sonar import Sonar

SR, SB = 0.5, math.radians(1.0)


def test_uninitialised_until_first_valid_ping():
    e = TargetEstimator()
    assert e.estimate() == Estimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False)
    e.predict(0.1)                                   # no-op
    assert not e.observe(1, False, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert not e.estimate().initialized


def test_initialisation_from_polar_fix():
    e = TargetEstimator(init_velocity_std=2.0)
    rng, brg, sx, sy, spsi = 25.0, 0.5, 3.0, -4.0, 0.3
    assert e.observe(1, True, rng, brg, sx, sy, spsi)
    est = e.estimate()
    th = spsi + brg
    assert est.initialized
    assert (est.x, est.y, est.vx, est.vy) == pytest.approx(
        (sx + rng * math.cos(th), sy + rng * math.sin(th), 0.0, 0.0))
    # J R J^T: radial variance SR^2, tangential (rng SB)^2.
    var_x = (math.cos(th) * SR) ** 2 + (rng * math.sin(th) * SB) ** 2
    var_y = (math.sin(th) * SR) ** 2 + (rng * math.cos(th) * SB) ** 2
    assert (est.std_x, est.std_y) == pytest.approx((math.sqrt(var_x), math.sqrt(var_y)))
    state = e.get_state()
    assert state["P"][2][2] == state["P"][3][3] == 4.0
    assert state["P"][0][2] == 0.0


def test_same_count_used_once_and_invalid_ignored():
    e = TargetEstimator()
    assert e.observe(1, True, 20.0, 0.1, 0.0, 0.0, 0.0)
    e.predict(0.1)
    assert e.observe(2, True, 20.5, 0.1, 0.0, 0.0, 0.0)
    after = e.get_state()
    assert not e.observe(2, True, 20.5, 0.1, 0.0, 0.0, 0.0)   # same count
    assert not e.observe(3, False, 99.0, 1.0, 0.0, 0.0, 0.0)  # invalid
    assert not e.observe(3, True, 99.0, 1.0, 0.0, 0.0, 0.0)   # count 3 is done
    assert e.get_state()["x"] == after["x"]
    assert e.get_state()["P"] == after["P"]
    assert e.get_state()["last_count"] == 3


def test_an_update_moves_the_estimate_towards_the_measurement():
    e = TargetEstimator()
    e.observe(1, True, 20.0, 0.0, 0.0, 0.0, 0.0)
    e.predict(0.1)
    std_before = e.estimate().std_x
    e.observe(2, True, 21.0, 0.0, 0.0, 0.0, 0.0)
    est = e.estimate()
    assert 20.0 < est.x < 21.0 and est.std_x < std_before
    assert est.y == pytest.approx(0.0, abs=1e-9)


def test_process_noise_is_continuous_white_acceleration():
    q, dt = 2e-3, 0.4
    e = TargetEstimator(accel_psd=q)
    e.observe(1, True, 20.0, 0.0, 0.0, 0.0, 0.0)
    p0 = np.array(e.get_state()["P"])
    e.predict(dt)
    f = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]])
    a, b, c = dt ** 3 / 3, dt ** 2 / 2, dt
    expected_q = q * np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])
    assert np.allclose(np.array(e.get_state()["P"]), f @ p0 @ f.T + expected_q,
                       rtol=1e-6, atol=1e-12)


def test_process_noise_kept_per_dt_is_the_same_as_computed_afresh():
    # steps from a nanosecond clock: 0.1 s give or take the last bits
    steps = [(k + 1) * 100_000_000 / 1e9 - k * 100_000_000 / 1e9 for k in range(300)]
    assert len(set(steps)) > 5
    e = TargetEstimator(accel_psd=3e-4)
    e.observe(1, True, 20.0, 0.0, 0.0, 0.0, 0.0)
    for dt in steps + [0.25, 0.1]:
        e.predict(dt)
        q = e._filter.Q
        assert q.tobytes() == white_acceleration_q(dt, 3e-4).tobytes()
        assert not q.flags.writeable
    assert e._process_noise(0.25) is e._process_noise(0.25)


def test_process_noise_cache_is_bounded():
    e = TargetEstimator()
    e.observe(1, True, 20.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(3 * _Q_CACHE_SIZE):
        dt = 0.1 + k * 1e-6
        e.predict(dt)
        assert len(e._q_by_dt) <= _Q_CACHE_SIZE
        assert e._filter.Q.tobytes() == white_acceleration_q(dt, 1e-4).tobytes()


def test_sigma_points_are_numpys_cholesky_and_vstack_bit_for_bit():
    points = _MerwePoints(4, 1e-3, 2.0, 0.0)
    lambda_ = 1e-6 * 4 - 4
    rng = np.random.default_rng(3)
    for _ in range(200):
        a = rng.standard_normal((4, 4)) * 10.0 ** rng.uniform(-3, 3)
        p = a @ a.T + 1e-9 * np.eye(4)
        x = rng.standard_normal(4) * 100.0
        upper = np.linalg.cholesky((4 + lambda_) * p).T
        expected = np.vstack((x, x + upper, x - upper))
        got = points.sigma_points(x, p)
        assert got.tobytes(order="A") == expected.tobytes(order="A")
        assert got.strides == expected.strides  # the layout the BLAS products see


def test_sigma_points_reject_a_covariance_that_is_not_positive_definite():
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        _MerwePoints(4, 1e-3, 2.0, 0.0).sigma_points(np.zeros(4), -np.eye(4))


@pytest.mark.parametrize("p", [-np.eye(4), np.diag([1.0, 1.0, 1.0, -1e-9])])
def test_a_filter_gone_bad_raises_numpys_error_and_warns_nothing(p):
    e = TargetEstimator()
    e.observe(1, True, 20.0, 0.3, 0.0, 0.0, 0.0)
    state = e.get_state()
    state["P"] = p.tolist()
    e.set_state(state)
    with warnings.catch_warnings(record=True) as issued:
        warnings.simplefilter("always")
        with pytest.raises(np.linalg.LinAlgError, match="Matrix is not positive definite"):
            e.predict(0.1)
        with pytest.raises(np.linalg.LinAlgError, match="Matrix is not positive definite"):
            e.observe(2, True, 20.0, 0.3, 0.0, 0.0, 0.0)  # the update's sigma points
    assert [str(w.message) for w in issued] == []


def test_cross_variance_reuses_the_transforms_residuals_only_for_its_own_points():
    e = TargetEstimator()
    e.observe(1, True, 20.0, math.pi - 1e-6, 0.0, 0.0, 0.0)   # bearings straddle +-pi
    e.predict(0.1)
    ukf = e._filter
    sf = ukf.sigmas_f
    sh = np.array([range_bearing(s, 0.0, 0.0, 0.0) for s in sf])
    assert sh[:, 1].min() < -3.0 and sh[:, 1].max() > 3.0

    def expected(x, z, sigmas_h):
        dz = sigmas_h - z
        dz[:, 1] = [wrap_angle(v) for v in dz[:, 1]]
        return ((sf - x).T * ukf.Wc) @ dz

    mean, _ = ukf.measurement_transform(sh, ukf.Wm, ukf.Wc, ukf.R)
    assert ukf.cross_variance(ukf.x, mean, sf, sh).tobytes() == \
        expected(ukf.x, mean, sh).tobytes()
    other = sh.copy()
    other[:, 1] = -other[:, 1]
    for z, sigmas_h in ((mean.copy(), sh), (mean, other)):
        assert ukf.cross_variance(ukf.x, z, sf, sigmas_h).tobytes() == \
            expected(ukf.x, z, sigmas_h).tobytes()


def test_state_transform_is_filterpys_unscented_transform_bit_for_bit():
    from filterpy.kalman.unscented_transform import unscented_transform
    points = _MerwePoints(4, 1e-3, 2.0, 0.0)
    rng = np.random.default_rng(6)
    for k in range(300):
        a = rng.standard_normal((4, 4)) * 10.0 ** rng.uniform(-3, 2)
        p = a @ a.T + 1e-9 * np.eye(4)
        if k % 3 == 0:          # uncorrelated blocks, as after the polar fix: exact zeros
            p[:2, 2:] = p[2:, :2] = 0.0
        x = rng.standard_normal(4) * 300.0
        x[2:] = 0.0 if k % 2 else x[2:]
        sigmas = points.sigma_points(x, p)
        sigmas[:, :2] += 0.1 * sigmas[:, 2:]
        q = white_acceleration_q(0.1, 1e-4)
        for expected, got in zip(unscented_transform(sigmas, points.Wm, points.Wc, q),
                                 state_transform(sigmas, points.Wm, points.Wc, q)):
            assert got.tobytes() == expected.tobytes() and got.strides == expected.strides


def _straight_line_run(sonar, steps=900, dt=0.1):
    """Target on a straight line seen from a sensor on an arc; returns errors."""
    e = TargetEstimator()
    est_err, raw_err = [], []
    for k in range(steps):
        t = k * dt
        tx, ty = 10.0 + 0.5 * t, 50.0 - 0.2 * t
        sx, sy, spsi = 0.3 * t, 5.0 * math.sin(0.05 * t), 0.4 + 0.01 * t
        if sonar.due(t, dt):
            p = sonar.ping(t, sx, sy, spsi, tx, ty)
            e.observe(p.count, p.valid, p.range, p.bearing, p.sensor_x,
                      p.sensor_y, p.sensor_psi)
            th = p.sensor_psi + p.bearing
            if t >= 30.0:
                raw_err.append(math.hypot(p.sensor_x + p.range * math.cos(th) - tx,
                                          p.sensor_y + p.range * math.sin(th) - ty))
                est = e.estimate()
                est_err.append(math.hypot(est.x - tx, est.y - ty))
        e.predict(dt)
    return e, est_err, raw_err


def _rms(v):
    return math.sqrt(sum(x * x for x in v) / len(v))


def test_filter_beats_the_raw_fix_on_a_straight_line():
    e, est_err, raw_err = _straight_line_run(Sonar(seed=2))
    assert _rms(est_err) < 0.5 * _rms(raw_err)
    est = e.estimate()
    assert (est.vx, est.vy) == pytest.approx((0.5, -0.2), abs=0.05)


def test_bearing_wrap_near_pi():
    # Target straight behind the sensor: bearings straddle +pi / -pi.
    e, s = TargetEstimator(), Sonar(seed=9)
    bearings = []
    for k in range(600):
        t = 0.1 * k
        tx, ty = -30.0 - 0.1 * t, 0.0
        p = s.ping(t, 0.0, 0.0, 0.0, tx, ty)
        bearings.append(p.bearing)
        e.observe(p.count, p.valid, p.range, p.bearing, 0.0, 0.0, 0.0)
        e.predict(0.1)
    assert min(bearings) < -3.1 and max(bearings) > 3.1
    est = e.estimate()
    assert math.hypot(est.x - (-30.0 - 0.1 * 60.0), est.y) < 1.0
    assert est.std_y < 1.0


def test_measurement_mean_and_residual_are_circular():
    sig = np.array([[10.0, math.pi - 0.01], [10.0, -math.pi + 0.01], [10.0, math.pi]])
    mean = measurement_mean(sig, np.array([0.25, 0.25, 0.5]))
    assert mean[0] == pytest.approx(10.0)
    assert abs(wrap_angle(mean[1] - math.pi)) < 1e-12
    res = measurement_residual(np.array([1.0, -math.pi + 0.01]),
                               np.array([0.5, math.pi - 0.01]))
    assert res == pytest.approx([0.5, 0.02])


def _drive(e, s, k0, k1):
    out = []
    for k in range(k0, k1):
        t = 0.1 * k
        p = s.ping(t, 0.2 * t, 0.0, 0.1, 20.0 + 0.3 * t, 15.0)
        e.observe(p.count, p.valid, p.range, p.bearing, p.sensor_x, p.sensor_y,
                  p.sensor_psi)
        out.append(e.estimate())
        e.predict(0.1)
    return out


@pytest.mark.parametrize("save_after_predict", [True, False])
def test_state_round_trip_is_bit_identical(save_after_predict):
    e, s = TargetEstimator(), Sonar(seed=4)
    _drive(e, s, 0, 50)
    if not save_after_predict:  # save between an update and the next predict
        p = s.ping(5.0, 10.0, 0.0, 0.1, 35.0, 15.0)
        e.observe(p.count, p.valid, p.range, p.bearing, p.sensor_x,
                  p.sensor_y, p.sensor_psi)
    saved_e = json.loads(json.dumps(e.get_state()))
    saved_s = json.loads(json.dumps(s.get_state()))
    if not save_after_predict:
        e.predict(0.1)
    first = _drive(e, s, 51, 100)
    e.set_state(saved_e)
    s.set_state(saved_s)
    if not save_after_predict:
        e.predict(0.1)
    assert _drive(e, s, 51, 100) == first


def test_reset():
    e = TargetEstimator()
    e.observe(1, True, 20.0, 0.0, 0.0, 0.0, 0.0)
    e.reset()
    assert not e.estimate().initialized
    assert e.observe(1, True, 20.0, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf])
def test_predict_rejects_bad_dt(dt):
    with pytest.raises(ValueError, match="dt must be > 0"):
        TargetEstimator().predict(dt)


@pytest.mark.parametrize("position, name", [(0, "range"), (1, "bearing"), (2, "sensor_x"),
                                             (3, "sensor_y"), (4, "sensor_psi")])
def test_observe_rejects_non_finite_measurement(position, name):
    values = [30.0, 0.1, 0.0, 0.0, 0.0]
    values[position] = math.inf if position % 2 else math.nan
    with pytest.raises(ValueError, match=f"^{name} must be finite"):
        TargetEstimator().observe(1, True, *values)


@pytest.mark.parametrize("kwargs, message", [
    ({"sigma_range": 0.0}, r"sigma_range must be > 0 \(got 0.0\)"),
    ({"sigma_bearing": -1.0}, "sigma_bearing must be > 0"),
    ({"accel_psd": -1e-4}, "accel_psd must be >= 0"),
    ({"alpha": 0.0}, "alpha must be > 0"),
    ({"beta": math.nan}, "beta must be finite"),
    ({"kappa": -4.0}, "kappa must be > -dim_x"),
    ({"init_velocity_std": 0.0}, "init_velocity_std must be > 0"),
])
def test_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TargetEstimator(**kwargs)


def _filterpys_steps(e):
    """``e`` stepped by filterpy's own ``predict`` and ``update`` (with our hooks) instead of
    the filter's ``predict_cv`` and ``update_range_bearing``."""
    from functools import partial

    from components.filterpy_deferred import UnscentedKalmanFilter
    ukf = e._filter
    ukf.predict_cv = lambda dt: UnscentedKalmanFilter.predict(ukf, dt=dt, UT=state_transform)
    ukf.update_range_bearing = lambda z, sx, sy, spsi: UnscentedKalmanFilter.update(
        ukf, z, UT=ukf.measurement_transform, hx=partial(range_bearing, sx=sx, sy=sy, spsi=spsi))
    return e


def test_predict_and_update_are_filterpys_bit_for_bit():
    ours, theirs = TargetEstimator(), _filterpys_steps(TargetEstimator())
    rng = np.random.default_rng(11)
    wrapped = 0
    for k in range(400):
        t = 0.1 * k
        # the target passes behind the sensor now and then: bearings straddle +-pi
        tx, ty = 20.0 * math.cos(0.02 * t), 20.0 * math.sin(0.02 * t) + 3.0 * math.sin(t)
        sx, sy = 0.05 * t, -0.02 * t
        spsi = math.atan2(ty - sy, tx - sx) + (math.pi + 0.05 * math.sin(t) if k % 40 < 20
                                               else 0.5)
        rho = math.hypot(tx - sx, ty - sy) + 0.5 * rng.standard_normal()
        brg = wrap_angle(math.atan2(ty - sy, tx - sx) - spsi + 0.02 * rng.standard_normal())
        wrapped += abs(brg) > 3.0
        for e in (ours, theirs):
            e.observe(k + 1, k % 7 != 3, rho, brg, sx, sy, spsi)
            e.predict(0.1 if k % 5 else 0.1 + 1e-12)
        for a, b in ((ours._filter.x, theirs._filter.x), (ours._filter.P, theirs._filter.P),
                     (ours._filter.sigmas_f, theirs._filter.sigmas_f)):
            assert a.tobytes() == b.tobytes() and a.strides == b.strides, k
        assert ours.estimate() == theirs.estimate()
    assert wrapped > 10  # the wrapped bearings were exercised


def test_range_bearing_rows_are_range_bearing_of_each_row():
    rng = np.random.default_rng(12)
    for _ in range(200):
        states = rng.standard_normal((9, 4)) * 30.0
        pose = (*(rng.standard_normal(2) * 30.0), rng.uniform(-4.0, 4.0))
        expected = np.atleast_2d([range_bearing(s, *pose) for s in states])
        got = range_bearing_rows(np.asfortranarray(states), *pose)
        assert got.tobytes() == expected.tobytes() and got.strides == expected.strides
