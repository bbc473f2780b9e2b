import json
import math

import pytest

from components.angles import wrap_angle
from components.sonar import Ping, Sonar

POSE = (0.0, 0.0, 0.2)          # auv x, y, psi
TARGET = (30.0, 10.0)
RHO = math.hypot(30.0, 10.0)
BETA = math.atan2(10.0, 30.0) - 0.2


def _pings(sonar, n, pose=POSE, target=TARGET, t0=0.0, h=0.1):
    return [sonar.ping(t0 + k * h, *pose, *target) for k in range(n)]


def test_reset_placeholder_and_first_due():
    s = Sonar()
    assert s.held == Ping(0.0, 0.0, 0.0, False, 0, 0.0, 0.0, 0.0)
    assert s.due(0.0, 0.1)
    s.reset(start_time=2.0)
    assert s.held.time == 2.0 and s.held.count == 0
    assert not s.due(1.8, 0.1)
    assert s.due(1.95, 0.1)


def test_noise_statistics():
    s = Sonar(sigma_range=0.5, sigma_bearing=math.radians(1.0), seed=7)
    n = 10000
    pings = _pings(s, n)
    er = [p.range - RHO for p in pings]
    eb = [wrap_angle(p.bearing - BETA) for p in pings]
    for err, sigma in ((er, 0.5), (eb, math.radians(1.0))):
        mean = sum(err) / n
        std = math.sqrt(sum((e - mean) ** 2 for e in err) / (n - 1))
        assert abs(mean) < 4 * sigma / math.sqrt(n)
        assert abs(std / sigma - 1) < 0.04      # ~ 5.7 sigma of the std estimate
    assert all(p.valid for p in pings)
    assert [p.count for p in pings] == list(range(1, n + 1))
    assert pings[-1] == s.held
    assert (pings[0].sensor_x, pings[0].sensor_y, pings[0].sensor_psi) == POSE


def test_noise_free_geometry_in_body_frame():
    s = Sonar(sigma_range=0.0, sigma_bearing=0.0)
    p = s.ping(0.0, 1.0, 2.0, math.pi / 2, 1.0, 12.0)   # dead ahead
    assert (p.range, p.bearing) == pytest.approx((10.0, 0.0))
    p = s.ping(0.1, 1.0, 2.0, math.pi / 2, -9.0, 2.0)   # to the left
    assert (p.range, p.bearing) == pytest.approx((10.0, math.pi / 2))
    p = s.ping(0.2, 0.0, 0.0, 0.0, -10.0, 0.0)          # behind: +pi, not -pi
    assert p.bearing == math.pi


def test_range_never_negative():
    s = Sonar(sigma_range=0.5)
    assert min(p.range for p in _pings(s, 2000, target=(0.1, 0.0))) == 0.0


def test_reproducible_with_seed():
    a = _pings(Sonar(seed=3), 50)
    b = _pings(Sonar(seed=3), 50)
    c = _pings(Sonar(seed=4), 50)
    assert a == b
    assert [p.range for p in a] != [p.range for p in c]
    s = Sonar(seed=3)
    _pings(s, 10)
    s.reset()
    assert _pings(s, 50) == a


def test_range_gating_holds_last_valid_and_consumes_noise():
    s = Sonar(max_range=60.0)
    far = (70.0, 0.0)
    p0 = s.ping(0.0, *POSE, *far)
    assert (p0.valid, p0.count, p0.range, p0.bearing) == (False, 1, 0.0, 0.0)
    p1 = s.ping(0.1, *POSE, *TARGET)
    p2 = s.ping(0.2, 5.0, 5.0, 1.0, *far)
    assert p1.valid and not p2.valid
    assert (p2.range, p2.bearing, p2.count, p2.time) == (p1.range, p1.bearing, 3, 0.2)
    assert (p2.sensor_x, p2.sensor_y, p2.sensor_psi) == POSE  # pose of the fix
    p3 = s.ping(0.3, *POSE, *TARGET)
    reference = _pings(Sonar(), 4)
    assert (p3.range, p3.bearing) == (reference[3].range, reference[3].bearing)
    edge = Sonar(sigma_range=0.0, max_range=RHO)
    assert edge.ping(0.0, *POSE, *TARGET).valid  # rho <= max_range


def _schedule(period, h, steps, start=0.0):
    s = Sonar(sample_period=period)
    s.reset(start)
    t, times = start, []
    for k in range(steps):
        if s.due(t, h):
            s.ping(t, *POSE, *TARGET)
            times.append(k)
        t += h   # accumulates round-off on purpose
    return s, times


def test_schedule_period_longer_than_step():
    _, ks = _schedule(0.3, 0.1, 300)
    assert ks == list(range(0, 300, 3))


def test_schedule_period_equal_to_step():
    s, ks = _schedule(0.1, 0.1, 10000)
    assert ks == list(range(10000)) and s.held.count == 10000
    _, ks = _schedule(0.25, 0.05, 100, start=1.0)
    assert ks == list(range(0, 100, 5))


def test_schedule_period_shorter_than_step_is_one_per_step():
    s, ks = _schedule(0.03, 0.1, 100)
    assert ks == list(range(100))
    assert s.next_ping_time == pytest.approx(9.93)


def test_preview_changes_nothing():
    a, b = Sonar(seed=5), Sonar(seed=5)
    out = []
    for k in range(30):
        t = 0.1 * k
        pre = a.preview(t, *POSE, *TARGET)
        a.preview(t, *POSE, 500.0, 0.0)
        state = json.dumps(a.get_state())
        assert json.dumps(a.get_state()) == state
        p = a.ping(t, *POSE, *TARGET)
        assert pre == p
        out.append(p)
    assert out == _pings(b, 30)


def test_state_round_trip():
    s = Sonar(sample_period=0.2, seed=11)
    for k in range(7):
        if s.due(0.1 * k, 0.1):
            s.ping(0.1 * k, *POSE, *(TARGET if k % 3 else (80.0, 0.0)))
    saved = json.loads(json.dumps(s.get_state()))

    def run():
        got = []
        for k in range(7, 30):
            t = 0.1 * k
            if s.due(t, 0.1):
                got.append(s.ping(t, *POSE, *(TARGET if k % 3 else (80.0, 0.0))))
        return got, s.held, s.next_ping_time

    first = run()
    s.set_state(saved)
    assert run() == first


@pytest.mark.parametrize("kwargs, message", [
    ({"sigma_range": -0.5}, r"sigma_range must be >= 0 \(got -0.5\)"),
    ({"sigma_bearing": math.nan}, "sigma_bearing must be finite"),
    ({"max_range": 0.0}, r"max_range must be > 0 \(got 0.0\)"),
    ({"sample_period": -1.0}, "sample_period must be > 0"),
    ({"seed": -1}, r"seed must be >= 0 \(got -1\)"),
    ({"seed": 1.5}, "seed must be an integer"),
])
def test_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Sonar(**kwargs)
