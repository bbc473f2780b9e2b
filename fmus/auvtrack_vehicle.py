"""Vehicle FMU: INFANTE 3-DOF dynamics in a constant current, eqs. (1)-(8), integrated by RK4."""
from components.vehicle import InfanteCoefficients
from components.vehicle import Vehicle as VehicleModel
from fmus.contract import par
from fmus.slave import ComponentSlave, defaults_of

_C = defaults_of(InfanteCoefficients)
_D = defaults_of(VehicleModel)


class Vehicle(ComponentSlave):
    """State (x, y, psi, u_r, v_r, r); inputs F [N], T [N.m] held over each step."""

    role = "vehicle"
    readers = {"_forces": ("F", "T")}
    coefficients = (
        par("m11", "kg", "surge inertia incl. added mass", _C["m11"]),
        par("m22", "kg", "sway inertia incl. added mass", _C["m22"]),
        par("m33", "kg.m2", "yaw inertia incl. added mass", _C["m33"]),
        par("X_u", "kg/s", "linear surge damping (subtracted)", _C["X_u"]),
        par("X_uu", "kg/m", "quadratic surge damping X_u|u| (subtracted)", _C["X_uu"]),
        par("Y_v", "kg/s", "linear sway damping (subtracted)", _C["Y_v"]),
        par("Y_vv", "kg/m", "quadratic sway damping Y_v|v| (subtracted)", _C["Y_vv"]),
        par("N_r", "kg.m2/s", "linear yaw damping (subtracted)", _C["N_r"]),
        par("N_rr", "kg.m2", "quadratic yaw damping N_r|r| (subtracted)", _C["N_rr"]),
    )
    parameters = coefficients + (
        par("current_speed", "m/s", "U_c: speed of the current (tunable: changes act from "
            "the next step)", _D["current_speed"], tunable=True),
        par("current_direction", "rad", "psi_c: direction the current flows to (tunable)",
            _D["current_direction"], tunable=True),
        par("x0", "m", "initial position, inertial x", _D["x0"]),
        par("y0", "m", "initial position, inertial y", _D["y0"]),
        par("psi0", "rad", "initial heading", _D["psi0"]),
        par("u_r0", "m/s", "initial surge velocity relative to the water", _D["u_r0"]),
        par("v_r0", "m/s", "initial sway velocity relative to the water", _D["v_r0"]),
        par("r0", "rad/s", "initial yaw rate", _D["r0"]),
        par("internal_step", "s", "largest RK4 step; each macro step h uses ceil(h/internal_step)"
            " equal substeps", _D["internal_step"]),
    )

    def build(self):
        values = self.parameter_values()
        coefficients = InfanteCoefficients(**{p.name: values.pop(p.name)
                                              for p in self.coefficients})
        self.model = VehicleModel(coefficients, **values)

    def tune(self, names):
        self.model.set_current(self.current_speed, self.current_direction)

    def refresh(self):
        self.publish(self.model.outputs())

    def step(self, t, h):
        model = self.model
        model.step(h, *self._forces())
        self.publish(model.outputs())
