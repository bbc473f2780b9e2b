"""Test slave: direct feedthrough y = k * u + b, computed whenever y is read."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class MasterTestGain(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 2.0
        self.b = 0.0
        self.u = 0.0
        for name in ("k", "b"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.k * self.u + self.b))

    def do_step(self, current_time, step_size):
        return True
