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
