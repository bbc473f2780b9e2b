import math

import pytest

from components.target import CircularTarget, TargetState


def test_paper_start_and_velocity():
    s = CircularTarget().state(0.0)
    assert isinstance(s, TargetState)
    w = math.pi / 720
    assert (s.x, s.y) == pytest.approx((300.0, 300.0))
    assert (s.vx, s.vy) == pytest.approx((100 * w, 0.0))
    assert s.heading == pytest.approx(0.0)
    assert s.speed == pytest.approx(100 * w)


def test_eq21_and_one_lap():
    tgt = CircularTarget()
    for t in (0.0, 100.0, 360.0, 1000.0):
        s = tgt.state(t)
        assert s.x == pytest.approx(300 + 100 * math.sin(t * math.pi / 180 / 4))
        assert s.y == pytest.approx(200 + 100 * math.cos(t * math.pi / 180 / 4))
    assert tuple(tgt.state(1440.0))[:2] == pytest.approx(tuple(tgt.state(0.0))[:2])
    # A quarter lap in: at the right of the circle, heading south (clockwise).
    s = tgt.state(360.0)
    assert (s.x, s.y) == pytest.approx((400.0, 200.0))
    assert s.heading == pytest.approx(-math.pi / 2)


def test_velocity_is_the_derivative():
    tgt = CircularTarget(center_x=-5.0, center_y=7.0, radius=30.0,
                         angular_rate=-0.05, phase=0.4)
    h = 1e-5
    for t in (0.0, 3.0, 40.0):
        a, b, s = tgt.state(t - h), tgt.state(t + h), tgt.state(t)
        assert s.vx == pytest.approx((b.x - a.x) / (2 * h), rel=1e-7)
        assert s.vy == pytest.approx((b.y - a.y) / (2 * h), rel=1e-7)
        assert s.heading == pytest.approx(math.atan2(s.vy, s.vx))
        assert s.speed == pytest.approx(math.hypot(s.vx, s.vy))


def test_heading_wrapped_and_zero_radius():
    for phase in (math.pi, -math.pi, 3 * math.pi):  # heading near +-pi
        s = CircularTarget(angular_rate=1.0, phase=phase).state(0.0)
        assert -math.pi < s.heading <= math.pi
        assert abs(s.heading) == pytest.approx(math.pi)
    s = CircularTarget(radius=0.0).state(12.0)
    assert (s.x, s.y, s.speed) == (300.0, 200.0, 0.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"radius": -1.0}, "radius must be >= 0 (got -1.0)"),
    ({"center_x": math.nan}, "center_x must be finite"),
    ({"angular_rate": math.inf}, "angular_rate must be finite"),
    ({"phase": "x"}, "phase must be a real number"),
])
def test_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        CircularTarget(**kwargs)


def test_retune_keeps_the_position_continuous_and_changes_the_speed():
    t = CircularTarget()
    before = t.state(600.0)
    t.retune(2 * t.angular_rate, at_time=600.0)
    after = t.state(600.0)
    assert (after.x, after.y) == pytest.approx((before.x, before.y), abs=1e-9)
    assert after.speed == pytest.approx(2 * before.speed)
    restored = CircularTarget()
    restored.set_state(t.get_state())
    assert restored.state(700.0) == t.state(700.0)
