import math
import random

import pytest

from components.angles import wrap_angle


@pytest.mark.parametrize("a, expected", [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (1.0, 1.0),
    (-1.0, -1.0), (2 * math.pi, 0.0), (math.pi / 2 + 2 * math.pi, math.pi / 2),
    (-math.pi / 2 - 4 * math.pi, -math.pi / 2)])
def test_known_values(a, expected):
    assert wrap_angle(a) == pytest.approx(expected, abs=1e-12)


def test_range_and_congruence():
    rnd = random.Random(0)
    for _ in range(10000):
        a = rnd.uniform(-1e4, 1e4)
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        k = (a - w) / (2 * math.pi)
        assert k == pytest.approx(round(k), abs=1e-9)


def test_just_inside_the_branch_cut():
    below = math.nextafter(-math.pi, 0.0)
    assert wrap_angle(below) == below
    assert wrap_angle(math.nextafter(math.pi, 4.0)) < -3.14


_EDGES = [math.nextafter(math.pi, 0.0), math.nextafter(-math.pi, 0.0), math.pi, -math.pi,
          math.nextafter(math.pi, 4.0), math.nextafter(-math.pi, -4.0), 3 * math.pi, -7.5, 0.0,
          -0.0]


def test_inside_the_open_interval_an_angle_is_its_own_wrap_bit_for_bit():
    # what the estimator's hot loops rely on when they call wrap_angle only outside (-pi, pi)
    rnd = random.Random(2)
    inside = [v for v in _EDGES if -math.pi < v < math.pi] + [
        rnd.uniform(-math.pi, math.pi) for _ in range(10000)] + [
        rnd.uniform(-1e-3, 1e-3) for _ in range(1000)] + [5e-324, -5e-324, 1e-300]
    assert all(-math.pi < v < math.pi for v in inside)
    assert [wrap_angle(v).hex() for v in inside] == [v.hex() for v in inside]


def test_nan_stays_nan_and_an_infinite_angle_is_refused():
    assert math.isnan(wrap_angle(math.nan))
    for a in (math.inf, -math.inf):
        with pytest.raises(ValueError):
            wrap_angle(a)
