"""Benchmark slave: one stage of a chain, y(t + h) = u(t) + h (no direct feedthrough)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class BenchStage(Fmi2Slave):

    author = "auvtrack benchmarks"
    description = "one stage of the benchmark chain"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = self.u + step_size
        return True
