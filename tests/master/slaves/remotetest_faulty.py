"""Test slave of ``tests/master/test_master_remote.py``, which builds it (the ``fmus``
fixture globs ``mastertest_*.py`` and skips it): x' = u by explicit Euler, and faults.

crash_at: end the process (os._exit(exit_code)) in do_step from that time on, like an FMU
crashing its host; crash_in_init: the same in fmi2ExitInitializationMode. Set these only
for an FMU in a worker process, never in the test process.
refuse_above: a u above it makes fmi2SetReal raise (fmi2Error, the exception named).
"""
import math
import os

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class RemoteTestFaulty(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.crash_at = math.inf
        self.crash_in_init = False
        self.exit_code = 70
        self.refuse_above = math.inf
        self._u = 0.0
        self.x = 0.0
        for name in ("crash_at", "refuse_above"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Boolean("crash_in_init", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Integer("exit_code", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input,
                                    getter=lambda: self._u, setter=self._set_u))
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def _set_u(self, value):
        if value > self.refuse_above:
            raise ValueError(f"u = {value!r} is above {self.refuse_above!r}")
        self._u = value

    def exit_initialization_mode(self):
        if self.crash_in_init:
            os._exit(self.exit_code)

    def do_step(self, current_time, step_size):
        if current_time >= self.crash_at:
            os._exit(self.exit_code)
        self.x = self.x + self._u * step_size
        return True
