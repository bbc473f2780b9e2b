"""Sonar FMU: noisy range/bearing pings of the target, gated at max_range, sampled periodically."""
from components.sonar import Sonar as SonarModel
from fmus.contract import INTEGER, par
from fmus.slave import ComponentSlave, defaults_of

_D = defaults_of(SonarModel)


class Sonar(ComponentSlave):
    """A ping due in [t, t+h) is taken in doStep(t, h) from the inputs at t and held."""

    role = "sonar"
    readers = {"_geometry": ("auv_x", "auv_y", "auv_psi", "target_x", "target_y")}
    parameters = (
        par("sigma_range", "m", "standard deviation of the range noise", _D["sigma_range"]),
        par("sigma_bearing", "rad", "standard deviation of the bearing noise",
            _D["sigma_bearing"]),
        par("max_range", "m", "l_m: pings beyond this range are invalid", _D["max_range"]),
        par("sample_period", "s", "time between pings (at most one ping per macro step)",
            _D["sample_period"]),
        par("seed", "", "seed of the noise generator (PCG64)", _D["seed"], type=INTEGER),
    )

    def build(self):
        self.model = SonarModel(**self.parameter_values())
        self.model.reset(self.start_time)

    def refresh(self):
        self._show(self.model.preview(self.start_time, *self._geometry()))

    def finish_initialization(self):
        self._show(self.model.ping(self.start_time, *self._geometry()))

    def step(self, t, h):
        model = self.model
        if model.due(t, h):
            self._show(model.ping(t, *self._geometry()))

    def _show(self, ping):
        self.publish((ping.range, ping.bearing, ping.valid, ping.count, ping.time,
                      ping.sensor_x, ping.sensor_y, ping.sensor_psi))
