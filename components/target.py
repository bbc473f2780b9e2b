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
    """A target moving on a circle at a constant angular rate, which ``retune`` can change."""

    def __init__(self, center_x=300.0, center_y=200.0, radius=100.0,
                 angular_rate=math.pi / 720, phase=0.0):
        self.center_x = validation.real("center_x", center_x)
        self.center_y = validation.real("center_y", center_y)
        self.radius = validation.non_negative("radius", radius)
        self.angular_rate = validation.real("angular_rate", angular_rate)
        self.phase = validation.real("phase", phase)

    def retune(self, angular_rate, at_time):
        """Change the angular rate to ``angular_rate`` [rad/s] from ``at_time`` [s] on,
        continuously: the phase becomes phase + (w_old - w_new) at_time, so theta(at_time)
        and the position do not jump."""
        new = validation.real("angular_rate", angular_rate)
        self.phase += (self.angular_rate - new) * validation.real("at_time", at_time)
        self.angular_rate = new

    def get_state(self):
        """JSON-serialisable state: the (possibly retuned) angular rate and phase."""
        return {"angular_rate": self.angular_rate, "phase": self.phase}

    def set_state(self, state):
        """Restore a state from ``get_state``."""
        self.angular_rate = validation.real("angular_rate", state["angular_rate"])
        self.phase = validation.real("phase", state["phase"])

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
