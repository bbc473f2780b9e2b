"""PID heading and surge control with the paper's tracking strategy (IV-B, C).

Heading: T = clamp(kp psi_e + ki int(psi_e) + kd (-r), +-torque_max) [N m]
(derivative on the measurement: d psi_e / dt ~ -r for a slow target).
Surge, on e = Z_e - l_d [m]:

    MODE_HOLD   no valid target estimate:  F = T = 0
    MODE_COAST  Z_e <= l_d:                F = 0, surge integral reset to 0
    MODE_PURSUE Z_e >  l_d:                F = clamp(kp e + ki int(e) + kd de/dt, 0, force_max) [N]

de/dt is the backward difference of e over the step (0 on the first step).
The paper keeps l_l < Z_e <= l_m; l_l and l_m are carried as parameters.
"""

from typing import NamedTuple

from components import validation
from components.guidance import pure_pursuit

MODE_HOLD = 0
MODE_COAST = 1
MODE_PURSUE = 2


class PID:
    """Clamped PID: u = clamp(kp e + ki I + kd d, output_min, output_max).

    The caller supplies the derivative d.  ``advance`` integrates I += e dt
    unless the unclamped output is saturated and e pushes further into the
    saturation (conditional-integration anti-windup).
    """

    def __init__(self, kp, ki, kd, output_min, output_max):
        self.kp = validation.non_negative("kp", kp)
        self.ki = validation.non_negative("ki", ki)
        self.kd = validation.non_negative("kd", kd)
        self.output_min = validation.real("output_min", output_min)
        self.output_max = validation.greater_than(
            "output_max", output_max, self.output_min, "output_min")
        self.integral = 0.0

    def reset(self):
        """Zero the integral."""
        self.integral = 0.0

    def _unclamped(self, error, derivative):
        return self.kp * error + self.ki * self.integral + self.kd * derivative

    def output(self, error, derivative):
        """Clamped output for these inputs; the state is not changed."""
        u = self._unclamped(error, derivative)
        return min(max(u, self.output_min), self.output_max)

    def advance(self, error, derivative, dt):
        """Integrate over dt [s] > 0 (with anti-windup), then ``output``."""
        validation.time_step("dt", dt)
        u = self._unclamped(error, derivative)
        if not ((u > self.output_max and error > 0.0)
                or (u < self.output_min and error < 0.0)):
            self.integral += error * dt
        return self.output(error, derivative)

    def get_state(self):
        """JSON-serialisable state."""
        return {"integral": float(self.integral)}

    def set_state(self, state):
        """Restore a state from ``get_state``."""
        self.integral = float(state["integral"])


class Command(NamedTuple):
    """Force F [N], torque T [N m], Z_e [m], psi_d, psi_e [rad], mode."""
    force: float
    torque: float
    distance: float
    psi_d: float
    psi_e: float
    mode: int


_HOLD = Command(0.0, 0.0, 0.0, 0.0, 0.0, MODE_HOLD)


class TrackingController:
    """Pure-pursuit guidance, PID heading and surge, paper tracking strategy.

    In MODE_HOLD all Command fields are 0 and no integrator moves; the surge
    derivative restarts (0) when tracking resumes.
    """

    def __init__(self, limit_distance=20.0, desired_distance=40.0,
                 sonar_range=60.0, heading_kp=400.0, heading_ki=0.0,
                 heading_kd=200.0, torque_max=200.0, surge_kp=60.0,
                 surge_ki=0.5, surge_kd=0.0, force_max=500.0):
        self.limit_distance = validation.positive("limit_distance",
                                                  limit_distance)
        self.desired_distance = validation.greater_than(
            "desired_distance", desired_distance, self.limit_distance,
            "limit_distance")
        self.sonar_range = validation.greater_than(
            "sonar_range", sonar_range, self.desired_distance,
            "desired_distance")
        self.torque_max = validation.positive("torque_max", torque_max)
        self.force_max = validation.positive("force_max", force_max)
        self.heading = PID(validation.non_negative("heading_kp", heading_kp),
                           validation.non_negative("heading_ki", heading_ki),
                           validation.non_negative("heading_kd", heading_kd),
                           -self.torque_max, self.torque_max)
        self.surge = PID(validation.non_negative("surge_kp", surge_kp),
                         validation.non_negative("surge_ki", surge_ki),
                         validation.non_negative("surge_kd", surge_kd),
                         0.0, self.force_max)
        self.reset()

    def reset(self):
        """Zero both integrators and forget the previous surge error."""
        self.heading.reset()
        self.surge.reset()
        self._prev_error = 0.0
        self._has_prev = False

    def command(self, target_x, target_y, target_valid, x, y, psi, r):
        """The command for these inputs without changing any state.

        No step is given, so the surge derivative term is taken as 0.
        """
        if not target_valid:
            return _HOLD
        g = pure_pursuit(x, y, psi, target_x, target_y)
        torque = self.heading.output(g.psi_e, -r)
        if g.distance <= self.desired_distance:
            return Command(0.0, torque, g.distance, g.psi_d, g.psi_e, MODE_COAST)
        force = self.surge.output(g.distance - self.desired_distance, 0.0)
        return Command(force, torque, g.distance, g.psi_d, g.psi_e, MODE_PURSUE)

    def update(self, dt, target_x, target_y, target_valid, x, y, psi, r):
        """Advance the integrators by dt [s] > 0 at these inputs; the command."""
        validation.time_step("dt", dt)
        if not target_valid:
            self._has_prev = False
            return _HOLD
        g = pure_pursuit(x, y, psi, target_x, target_y)
        torque = self.heading.advance(g.psi_e, -r, dt)
        error = g.distance - self.desired_distance
        de = (error - self._prev_error) / dt if self._has_prev else 0.0
        self._prev_error = error
        self._has_prev = True
        if g.distance <= self.desired_distance:
            self.surge.reset()
            return Command(0.0, torque, g.distance, g.psi_d, g.psi_e, MODE_COAST)
        force = self.surge.advance(error, de, dt)
        return Command(force, torque, g.distance, g.psi_d, g.psi_e, MODE_PURSUE)

    def get_state(self):
        """JSON-serialisable state."""
        return {"heading": self.heading.get_state(),
                "surge": self.surge.get_state(),
                "prev_error": float(self._prev_error),
                "has_prev": bool(self._has_prev)}

    def set_state(self, state):
        """Restore a state from ``get_state``."""
        self.heading.set_state(state["heading"])
        self.surge.set_state(state["surge"])
        self._prev_error = float(state["prev_error"])
        self._has_prev = bool(state["has_prev"])
