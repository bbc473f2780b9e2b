"""Co-simulation algorithms: how the FMUs of an Execution advance together.

An algorithm has two operations: ``initialize`` (bring every FMU through
initialization mode with consistent connected values) and ``step`` (advance
all FMUs from communication point k to k + 1, leaving the exchanged values of
k + 1 in ``execution.values``). Observers such as recorders are not its
business: the simulation loop calls them after each operation.
"""

from __future__ import annotations

from typing import Protocol

from master.errors import MasterError
from master.execution import Execution
from master.experiment import Experiment


class Algorithm(Protocol):
    def initialize(self, execution: Execution, experiment: Experiment) -> None: ...

    def step(self, k: int) -> None: ...


def initialize_system(execution: Execution, max_rounds: int = 50) -> None:
    """Initialization mode with connected values propagated until they settle,
    then one more exchange of the post-initialization values."""
    execution.enter_initialization()
    execution.propagate(max_rounds)
    execution.exit_initialization()
    execution.read()
    execution.write()


class Jacobi:
    """Fixed-step Jacobi: every FMU steps on the inputs of t_k, then all exchange."""

    def __init__(self, max_init_rounds: int = 50):
        self.max_init_rounds = max_init_rounds

    def initialize(self, execution: Execution, experiment: Experiment) -> None:
        self._execution, self._experiment = execution, experiment
        initialize_system(execution, self.max_init_rounds)
        execution.time = experiment.start_time

    def step(self, k: int) -> None:
        ex, exp = self._execution, self._experiment
        ex.do_step(exp.time(k), exp.step_size)
        ex.time = exp.time(k + 1)
        ex.read()
        ex.write()


ALGORITHMS = {"jacobi": Jacobi}


def make_algorithm(name: str) -> Algorithm:
    try:
        return ALGORITHMS[name]()
    except KeyError:
        raise MasterError(f"unknown algorithm {name!r}; supported: {', '.join(ALGORITHMS)}") from None
