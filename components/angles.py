"""Angle wrapping: the one place angles are mapped to (-pi, pi] [rad]."""

import math

_TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap an angle ``a`` [rad] into (-pi, pi].

    ``math.remainder`` is exact and gives a - 2 pi k in [-pi, pi]; the single
    point -pi is mapped to +pi. So an ``a`` inside (-pi, pi) is its own wrap, bit for bit:
    a hot loop may test ``-pi < a < pi`` and call this only outside (NaN, which fails the
    test, stays NaN; an infinite ``a`` raises ``ValueError``).
    """
    w = math.remainder(a, _TWO_PI)
    return math.pi if w == -math.pi else w
