"""Test slave: x' = u by explicit Euler over each step; x = x0 from initialization on.

fail_at: raise in do_step from that time on (an exception: fmi2Error, named in the log);
discard_at: log a discard and refuse the step from that time on (fmi2Discard; our FMI
binary returns the worst status logged, so a message of status error would make it
fmi2Error).
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class MasterTestIntegrator(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x0 = 0.0
        self.fail_at = math.inf
        self.discard_at = math.inf
        self.u = 0.0
        self.x = 0.0
        for name in ("x0", "fail_at", "discard_at"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def enter_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at:
            raise RuntimeError(f"integrator blew up at t={current_time}")
        if current_time >= self.discard_at:
            self.log(f"integrator refuses the step at t={current_time}", Fmi2Status.discard)
            return False
        self.x = self.x + self.u * step_size
        return True
