"""Fixed-step co-simulation algorithms: how the FMUs of an Execution advance together.

An algorithm has two operations: ``initialize`` (bring every FMU through
initialization mode with consistent connected values, ``master.run.initialization``)
and ``step(k)`` (advance all FMUs from communication point k to k + 1, leaving
the exchanged values of k + 1 in ``execution.values`` once ``execution.fill()`` ran:
every output as the FMU gave it, every connected input as its source's value
converted). Observers
such as recorders are not its business.

* ``Jacobi``: every FMU steps on the values exchanged at t_k, then all exchange.
* ``GaussSeidel``: the FMUs step one after the other in ``order``; each first
  receives the outputs that FMUs earlier in the order produced in this macro
  step. The order is the topological order of the data flow between
  components; the components of a cycle keep their SSD order.

Step multiples: a component with multiple N steps every N macro steps, at
k = 0, N, 2N, ..., over N h (shorter at the end), from the inputs of that
moment; its outputs are published when the master's time has reached its own.

An FMU that discards a step and then reports ``fmi2Terminated`` ends the run:
``SimulationEnded``. When its ``fmi2LastSuccessfulTime`` is the step's end t_{k+1} (on the
nanosecond grid) and every FMU steps every macro step (no step multiples, no sub-steps),
the other FMUs complete their steps and the values of t_{k+1} are exchanged (without
setting the ended FMU's inputs): the run's last row is then t_{k+1}, as fmpy records a
last row at the FMU's last successful time; otherwise (the FMU stopped inside the step,
another FMU discarded too, or it cannot say) the rows up to the step's start stand. Rollback: when an FMU
discards a step otherwise and every FMU can get and set its FMU state, the macro step
is restored and retried in 2, 4, ... sub-steps (each FMU's interval divided equally,
exchanging after each sub-step), at most ``max_halvings`` times; otherwise the run
stops.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from master.errors import MasterError
from master.fmi.model import FmuModel
from master.run.execution import FMI2_ENDED, Execution, SimulationEnded, StepDiscarded
from master.run.experiment import Experiment
from master.run.initialization import initialize
from master.run.ordering import Graph
from master.run.wiring import write_groups


@dataclass(frozen=True)
class Schedule:
    """Which component steps when: ``multiples[i]`` for component i."""

    multiples: tuple[int, ...]
    steps: int

    def due(self, k: int) -> list[tuple[int, int]]:
        """(component, macro steps it covers) of those starting a step at k."""
        return [(i, min(n, self.steps - k)) for i, n in enumerate(self.multiples) if k % n == 0]

    def published(self, k: int) -> list[int]:
        """Components whose outputs are current again at k + 1."""
        return [i for i, n in enumerate(self.multiples) if (k + 1) % n == 0 or k + 1 == self.steps]


class _FixedStep:
    """What both algorithms share: the schedule, initialization and rollback."""

    name = ""

    def __init__(self, multiples: dict[int, int] | None = None, rollback: bool = False,
                 max_halvings: int = 3, max_init_iterations: int = 100):
        self._multiples = multiples or {}
        self.rollback_requested = rollback
        self.max_halvings = max_halvings
        self.max_init_iterations = max_init_iterations
        self.retries = 0  # macro steps that needed sub-steps
        self._quiet = lambda k: False

    @cached_property
    def uniform(self) -> bool:
        """Whether every component steps every macro step (no step multiples)."""
        return all(m == 1 for m in self._multiples.values())

    def initialize(self, execution: Execution, experiment: Experiment, models: list[FmuModel]) -> None:
        self.ex, self.exp = execution, experiment
        n = len(execution.slaves)
        self.schedule = Schedule(tuple(self._multiples.get(i, 1) for i in range(n)), experiment.steps)
        self.stateless = [s.name for s, m in zip(execution.slaves, models)
                          if not m.can_get_state]
        self.rollback = self.rollback_requested and not self.stateless
        self.workers = any(s.remote for s in execution.slaves)
        self.prepare(models)
        initialize(execution, models, self.max_init_iterations)
        execution.time = experiment.start_time

    def prepare(self, models: list[FmuModel]) -> None:
        """Algorithm-specific set-up before initialization."""

    def step(self, k: int) -> None:
        ex = self.ex
        if self.rollback:
            ex.save_states()
        try:
            self.advance(k, 1)
        except StepDiscarded as e:
            self._ended(k, e, whole=True)
            if not self.rollback:
                why = (f"(no rollback: {', '.join(self.stateless)} cannot get and set "
                       "FMU state)") if self.rollback_requested else "(rollback is off)"
                raise MasterError(f"{e.error} {why}") from None
            self._retry(k, e)
        ex.time = self.exp.time(k + 1)

    def _retry(self, k: int, first: StepDiscarded) -> None:
        last = first
        for halvings in range(1, self.max_halvings + 1):
            self.ex.restore_states()
            try:
                self.advance(k, 2 ** halvings)
                self.retries += 1
                return
            except StepDiscarded as e:
                self._ended(k, e)
                last = e
        raise MasterError(f"{last.error} (still discarded after rollback with "
                          f"{2 ** self.max_halvings} sub-steps)")

    def _ended(self, k: int, discarded: StepDiscarded, whole: bool = False) -> None:
        """Raise ``SimulationEnded`` when the FMU that discarded macro step k (``whole``: in
        one step, not in sub-steps) asks to end: at t_{k+1} when it and every other FMU
        got there (see the module), else at t_k."""
        index = discarded.index
        if not self.ex.terminated(index):
            return
        slave = self.ex.slaves[index]
        how = slave.termination() or FMI2_ENDED
        if whole and self._ends_at_step_end(k, index):
            raise SimulationEnded(slave.name, self.exp.time(k + 1), k + 1, how,
                                  exchanged=True) from None
        raise SimulationEnded(slave.name, self.exp.time(k), k, how) from None

    def _ends_at_step_end(self, k: int, index: int) -> bool:
        """Whether component ``index``, which ended the run in macro step k, reached
        t_{k+1} and every other FMU completed its step there (or also ended it there); if
        so the values of t_{k+1} are exchanged (``Execution.settle``)."""
        if not self.uniform or not self._reached(k, index):
            return False
        ended = {index}
        while True:
            try:
                self.finish(k, index)
                break
            except StepDiscarded as e:
                if not (self.ex.terminated(e.index) and self._reached(k, e.index)):
                    return False
                index = e.index
                ended.add(index)
        self.ex.settle(ended)
        return True

    def _reached(self, k: int, index: int) -> bool:
        """Whether component ``index``'s fmi2LastSuccessfulTime is t_{k+1} (on the
        master's nanosecond grid)."""
        last = self.ex.last_successful_time(index)
        return last is not None and round(last * 1e9) == self.exp.time_ns(k + 1)

    def finish(self, k: int, index: int) -> None:
        """Complete macro step k (in one step) for the FMUs that had not stepped when
        component ``index`` discarded its step (a discard raises ``StepDiscarded``; the
        step is then completed from the FMU that discarded)."""
        raise NotImplementedError

    def advance(self, k: int, m: int) -> None:
        """Macro step k in ``m`` equal sub-steps."""
        raise NotImplementedError

    def start_next(self, k: int) -> None:
        """Called when macro step k's inputs are set and only the master's own work (the
        recording, the progress bar) comes before ``step(k)``: an algorithm may let FMUs in
        worker processes begin step k now."""

    def start_early(self, quiet) -> None:
        """``quiet(k)``: True when nothing but the exchange touches the FMUs between macro
        steps k - 1 and k (no event, no extra read of a worker's FMU), so that workers may
        begin step k inside the exchange."""
        self._quiet = quiet

    def _sub(self, k: int, n: int, m: int, j: int) -> tuple[float, float]:
        """Sub-step j of m of the interval from t_k over n macro steps: (start, step) [s]."""
        t0, span = self.exp.time_ns(k), n * self.exp.step_ns
        a, b = (t0 + j * span / m) / 1e9, (t0 + (j + 1) * span / m) / 1e9
        return a, b - a


class Jacobi(_FixedStep):
    """Fixed-step Jacobi: every FMU steps on the inputs of t_k, then all exchange."""

    name = "jacobi"

    def start_next(self, k: int) -> None:
        # only a plain step begins with every FMU stepping on the inputs already set
        if self.uniform and not self.rollback and k < self.exp.steps:
            t = self.exp.time(k)
            self.ex.post_remote(t, self.exp.time(k + 1) - t)

    def finish(self, k: int, index: int) -> None:
        self.ex.finish_step_all(index, *self._sub(k, 1, 1, 0))  # advance's uniform step

    def advance(self, k: int, m: int) -> None:
        ex = self.ex
        if self.uniform and m == 1:  # the common case, without bookkeeping
            t = self.exp.time(k)
            t1 = self.exp.time(k + 1)
            if self.workers and not self.rollback and k + 1 < self.exp.steps and self._quiet(k + 1):
                ex.step_all_and_post(t, t1 - t, t1, self.exp.time(k + 2) - t1)
            else:
                ex.exchange(t, t1 - t)
            return
        due = self.schedule.due(k)
        for j in range(m):
            for i, n in due:
                ex.step(i, *self._sub(k, n, m, j))
            last = j == m - 1
            for i in (self.schedule.published(k) if last else [i for i, n in due if n == 1]):
                ex.read(ex.read_ops(i))
            ex.write()


class GaussSeidel(_FixedStep):
    """Fixed-step Gauss-Seidel in data-flow order (see the module docstring)."""

    name = "gauss-seidel"

    def prepare(self, models: list[FmuModel]) -> None:
        ex = self.ex
        inputs = ex.wiring.stepped
        self.order = step_order(len(ex.slaves), [(i.source_index, i.index) for i in inputs])
        position = {c: p for p, c in enumerate(self.order)}
        forward = [i for i in inputs if position[i.source_index] < position[i.index]]
        backward = [i for i in inputs if position[i.source_index] >= position[i.index]]
        self._forward = [ex.compile_writes(write_groups([i for i in forward if i.index == c]))
                         for c in range(len(ex.slaves))]
        self._backward = ex.compile_writes(write_groups(backward))

    def finish(self, k: int, index: int) -> None:
        ex = self.ex
        ex.read(ex.read_ops(index))  # its outputs at t_{k+1}, for the FMUs after it
        t, h = self._sub(k, 1, 1, 0)
        for c in self.order[self.order.index(index) + 1:]:
            ex.write(self._forward[c])
            ex.step(c, t, h)
            ex.read(ex.read_ops(c))

    def advance(self, k: int, m: int) -> None:
        ex = self.ex
        due = dict(self.schedule.due(k))
        published = set(self.schedule.published(k))
        for j in range(m):
            last = j == m - 1
            for c in self.order:
                if c in due:
                    ex.write(self._forward[c])
                    ex.step(c, *self._sub(k, due[c], m, j))
                if (c in published) if last else due.get(c) == 1:
                    ex.read(ex.read_ops(c))
            ex.write(self._backward)


def step_order(count: int, edges: list[tuple[int, int]]) -> list[int]:
    """Components 0..count-1 in topological order of the data flow ``edges``
    (source, target); the members of a cycle in ascending (SSD) order, ties by
    SSD order."""
    g = Graph(range(count))
    for a, b in edges:
        if a != b:
            g.add_edge(a, b)
    return [i for part in g.parts() for i in part]


ALGORITHMS = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel}


def make_algorithm(name: str, **options) -> _FixedStep:
    try:
        cls = ALGORITHMS[name]
    except KeyError:
        raise MasterError(f"unknown algorithm {name!r}; supported: {', '.join(ALGORITHMS)}") from None
    return cls(**options)
