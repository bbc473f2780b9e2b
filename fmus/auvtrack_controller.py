"""Controller FMU: pure-pursuit guidance, PID heading and surge control, tracking strategy."""
from components.controller import TrackingController
from fmus.contract import par
from fmus.slave import ComponentSlave, defaults_of

_D = defaults_of(TrackingController)


class Controller(ComponentSlave):
    """doStep(t, h): integrate the PID errors at the inputs of t over h; hold the command."""

    role = "controller"
    readers = {"_inputs": ("target_x", "target_y", "target_valid", "x", "y", "psi", "r")}
    parameters = (
        par("limit_distance", "m", "l_l: the AUV must stay farther than this",
            _D["limit_distance"]),
        par("desired_distance", "m", "l_d: F = 0 when Z_e <= l_d", _D["desired_distance"]),
        par("sonar_range", "m", "l_m: the sonar's range, to be kept above Z_e",
            _D["sonar_range"]),
        par("heading_kp", "N.m/rad", "heading PID proportional gain", _D["heading_kp"]),
        par("heading_ki", "N.m/(rad.s)", "heading PID integral gain", _D["heading_ki"]),
        par("heading_kd", "N.m.s/rad", "heading PID derivative gain (on -r)", _D["heading_kd"]),
        par("torque_max", "N.m", "|T| limit", _D["torque_max"]),
        par("surge_kp", "N/m", "surge PID proportional gain on Z_e - l_d", _D["surge_kp"]),
        par("surge_ki", "N/(m.s)", "surge PID integral gain", _D["surge_ki"]),
        par("surge_kd", "N.s/m", "surge PID derivative gain", _D["surge_kd"]),
        par("force_max", "N", "F limit (F >= 0)", _D["force_max"]),
    )

    def build(self):
        self.model = TrackingController(**self.parameter_values())

    def refresh(self):
        self._show(self.model.command(*self._inputs()))

    def step(self, t, h):
        self.publish(self.model.update(h, *self._inputs()))

    def _show(self, c):
        self.publish(c)  # Command(force, torque, distance, psi_d, psi_e, mode): F, T, ...
