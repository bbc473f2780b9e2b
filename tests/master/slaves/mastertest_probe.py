"""Test slave: echoes Real, Integer and Boolean inputs to outputs (read-time feedthrough)."""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real


class MasterTestProbe(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.ri = 0.0
        self.ii = 0
        self.bi = False
        self.register_variable(Real("ri", causality=Fmi2Causality.input))
        self.register_variable(Integer("ii", causality=Fmi2Causality.input))
        self.register_variable(Boolean("bi", causality=Fmi2Causality.input))
        self.register_variable(Real("ro", causality=Fmi2Causality.output, getter=lambda: self.ri))
        self.register_variable(Integer("io", causality=Fmi2Causality.output, getter=lambda: self.ii))
        self.register_variable(Boolean("bo", causality=Fmi2Causality.output, getter=lambda: self.bi))

    def do_step(self, current_time, step_size):
        return True
