import math

import pytest

from components.guidance import Guidance, pure_pursuit


def test_pure_pursuit():
    g = pure_pursuit(1.0, 2.0, 0.25, 4.0, 6.0)
    assert isinstance(g, Guidance)
    assert g.distance == pytest.approx(5.0)
    assert g.psi_d == pytest.approx(math.atan2(4.0, 3.0))
    assert g.psi_e == pytest.approx(math.atan2(4.0, 3.0) - 0.25)


def test_heading_error_wrapped():
    # Target just behind-left of a vehicle heading nearly -pi.
    g = pure_pursuit(0.0, 0.0, -3.0, -10.0, -1.0)
    assert -math.pi < g.psi_e <= math.pi
    assert g.psi_e == pytest.approx(math.atan2(-1.0, -10.0) + 3.0)
    g = pure_pursuit(0.0, 0.0, 20 * math.pi + 0.1, 10.0, 0.0)  # unwrapped psi
    assert g.psi_e == pytest.approx(-0.1)
