"""Test slave: constant outputs, computed already during initialization."""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class MasterTestSource(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.c = 1.0
        self.n0 = 3
        self.flag0 = True
        self.label = "src"
        self.y = 0.0
        self.n = 0
        self.flag = False
        self.steps = 0
        for name, cls in (("c", Real), ("n0", Integer), ("flag0", Boolean), ("label", String)):
            self.register_variable(cls(name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Integer("n", causality=Fmi2Causality.output))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.output))

    def _update(self):
        self.y = self.c
        self.n = self.n0 + self.steps
        self.flag = self.flag0

    def enter_initialization_mode(self):
        self._update()

    def exit_initialization_mode(self):
        self._update()

    def do_step(self, current_time, step_size):
        self.steps += 1
        self._update()
        return True
