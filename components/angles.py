"""Angle wrapping: the one place angles are mapped to (-pi, pi] [rad]."""

import math

_TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap an angle ``a`` [rad] into (-pi, pi].

    ``math.remainder`` is exact and gives a - 2 pi k in [-pi, pi]; the single
    point -pi is mapped to +pi.
    """
    w = math.remainder(a, _TWO_PI)
    return math.pi if w == -math.pi else w
