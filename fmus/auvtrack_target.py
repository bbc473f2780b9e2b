"""Target FMU: the target's circular motion, eq. (21), as an FMI 2.0 co-simulation slave."""
from components.target import CircularTarget
from fmus.contract import par
from fmus.slave import ComponentSlave, defaults_of

_D = defaults_of(CircularTarget)


class Target(ComponentSlave):
    """x = center_x + radius sin(angular_rate t + phase), y = center_y + radius cos(...)."""

    role = "target"
    parameters = (
        par("center_x", "m", "circle centre, inertial x", _D["center_x"]),
        par("center_y", "m", "circle centre, inertial y", _D["center_y"]),
        par("radius", "m", "circle radius (>= 0)", _D["radius"]),
        par("angular_rate", "rad/s", "angular rate w on the circle (pi/720: one lap in 1440 s;"
            " tunable: the position stays continuous)", _D["angular_rate"], tunable=True),
        par("phase", "rad", "phase at t = 0", _D["phase"]),
    )

    def build(self):
        self.model = CircularTarget(**self.parameter_values())

    def refresh(self):
        self._show(self.start_time)

    def tune(self, names):
        self.model.retune(self.angular_rate, at_time=self.time)

    def step(self, t, h):
        self.publish(self.model.state(t + h))

    def _show(self, t):
        self.publish(self.model.state(t))
