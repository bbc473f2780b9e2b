"""Pure-pursuit guidance (paper section IV-A).

    Z_e   = hypot(tx - x, ty - y)          distance to the target [m]
    psi_d = atan2(ty - y, tx - x)          desired heading [rad]
    psi_e = wrap(psi_d - psi)              heading error in (-pi, pi] [rad]
"""

import math
from typing import NamedTuple

from components.angles import wrap_angle


class Guidance(NamedTuple):
    """Distance Z_e [m], desired heading psi_d [rad], heading error psi_e [rad]."""
    distance: float
    psi_d: float
    psi_e: float


def pure_pursuit(x, y, psi, target_x, target_y):
    """Guidance from the vehicle pose (x, y [m], psi [rad]) to the target [m]."""
    dx = target_x - x
    dy = target_y - y
    psi_d = math.atan2(dy, dx)
    return Guidance(math.hypot(dx, dy), psi_d, wrap_angle(psi_d - psi))
