"""Test slave with FMU state: x' = u by explicit Euler; a step longer than
max_step is refused (fmi2Discard) with a log message. Built with
canGetAndSetFMUstate (pythonfmu saves the registered variables)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class MasterTestStepper(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.max_step = 1e300
        self.u = 0.0
        self.x = 0.0
        self.steps = 0
        self.register_variable(Real("max_step", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if step_size > self.max_step:
            self.log(f"step size {step_size:g} exceeds max_step {self.max_step:g}", Fmi2Status.discard)
            return False
        self.x = self.x + self.u * step_size
        self.steps += 1
        return True
