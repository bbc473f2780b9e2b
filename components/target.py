"""Target motion on a circle, eq. (21) of the paper, generalised.

    theta(t) = w t + phase
    x  = cx + R sin(theta),      y  = cy + R cos(theta)          [m]
    vx = R w cos(theta),         vy = -R w sin(theta)            [m/s]
    heading = atan2(vy, vx) [rad], speed = |R w| [m/s]

The paper's target is cx = 300 m, cy = 200 m, R = 100 m, w = pi/720 rad/s
(one lap in 1440 s), phase = 0.  A positive ``w`` runs clockwise.
"""

import math
from typing import NamedTuple

from components import validation
from components.angles import wrap_angle


class TargetState(NamedTuple):
    """Target position [m], velocity [m/s], heading [rad] and speed [m/s]."""
    x: float
    y: float
    vx: float
    vy: float
    heading: float
    speed: float


class CircularTarget:
    """A target moving on a circle at constant angular rate (stateless)."""

    def __init__(self, center_x=300.0, center_y=200.0, radius=100.0,
                 angular_rate=math.pi / 720, phase=0.0):
        self.center_x = validation.real("center_x", center_x)
        self.center_y = validation.real("center_y", center_y)
        self.radius = validation.non_negative("radius", radius)
        self.angular_rate = validation.real("angular_rate", angular_rate)
        self.phase = validation.real("phase", phase)

    def state(self, t):
        """Return the ``TargetState`` at time ``t`` [s]."""
        theta = self.angular_rate * t + self.phase
        s = math.sin(theta)
        c = math.cos(theta)
        rw = self.radius * self.angular_rate
        vx = rw * c
        vy = -rw * s
        return TargetState(self.center_x + self.radius * s,
                           self.center_y + self.radius * c,
                           vx, vy, wrap_angle(math.atan2(vy, vx)), abs(rw))
