"""A damped oscillator x'' = -w^2 x - 2 z w x' (explicit Euler per step): a non-AUV FMU."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Oscillator(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.w, self.z, self.x, self.v = 1.0, 0.1, 1.0, 0.0
        self.register_variable(Real("w", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("z", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        a = -self.w ** 2 * self.x - 2.0 * self.z * self.w * self.v
        self.x, self.v = self.x + step_size * self.v, self.v + step_size * a
        return True
