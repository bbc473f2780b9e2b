"""A loaded system: the SSP extracted and its FMUs instantiated once, then run many times.

``simulate`` loads, instantiates, runs and frees everything for one run. A campaign of
many short runs of the same system would spend most of its time on that start-up
(extraction, loading the binaries, instantiation; a pythonfmu FMU imports its Python code).
A ``Session`` pays it once::

    with Session("system.ssp", record=["Plant.*"]) as session:
        for seed in range(1, 11):
            result = session.run({"Sensor.seed": seed}, stop_time=60.0)
            result.columns["Plant.x"]              # numpy arrays, "time" first

Between runs every FMU is reset with ``fmi2Reset`` (back to its instantiated state with
its defaults) and set up again, so each run starts from the same state as a fresh
instance: the SSD's parameter bindings, the named parameter sets, then ``parameters``.
A run goes through the same code as ``simulate``: ``master.simulation.run_steps``
(initialization, the algorithms, events, recording), only the results stay in memory
(``TableRecorder``) instead of a file.

Failures: a run that fails raises ``MasterError`` (one line, as ``simulate``); the
instances are reset before the next run (FMI 2.0 allows ``fmi2Reset`` after fmi2Error).
After ``fmi2Fatal`` (or a failed reset) the session is no longer ``usable``: ``run``
refuses, and the caller opens a new session (``close`` leaves the fatal instances
allocated, as ``simulate`` does). A session is not thread-safe: one run at a time.
"""

from __future__ import annotations

import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from master import arguments
from master.errors import MasterError
from master.fmi.me import solvers_for
from master.fmi.model import ModelCache
from master.run import events as _events
from master.run.algorithm import make_algorithm
from master.run.coupling import couple
from master.run.execution import Execution
from master.run.experiment import Experiment, resolve_experiment
from master.run.parameters import (binding_values, effective_parameters, named_set_values,
                                   override_values)
from master.run.selection import select_columns
from master.run.slave import FmuLog, Slave
from master.run.wiring import Column, wire
from master.simulation import _check_options, _multiples, given_values, run_steps
from master.ssp.flatten import flatten
from master.ssp.package import open_source
from master.ssp.ssd import load_ssd

_DTYPE = {"Real": np.float64, "Integer": np.int64, "Enumeration": np.int64, "UInt64": np.int64,
          "Boolean": np.bool_}


class TableRecorder:
    """An observer that keeps the recorded rows in memory (``table`` gives the columns)."""

    def __init__(self, columns: tuple[Column, ...]):
        self.columns = columns
        self._slots = [c.slot for c in columns]
        self._time: list[float] = []
        self._rows: list[list] = []

    @property
    def rows(self) -> int:
        return len(self._time)

    def observe(self, time: float, values: list) -> None:
        self._time.append(time)
        self._rows.append([values[i] for i in self._slots])

    def table(self) -> dict[str, np.ndarray]:
        """``{"time": ..., "Component.variable": ...}``: float64, int64 (uint64 for FMI 3.0
        UInt64s) or bool arrays (Strings as Python strings)."""
        result = {"time": np.asarray(self._time, dtype=np.float64)}
        for j, c in enumerate(self.columns):
            cells = [row[j] for row in self._rows]
            if c.type in ("String", "Binary"):
                result[c.name] = np.asarray(
                    [v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v) for v in cells],
                    dtype=object)
            else:
                result[c.name] = np.asarray(cells, dtype=_DTYPE[c.type])
                if c.type == "UInt64":  # the bits of the signed 64-bit ints, unsigned
                    result[c.name] = result[c.name].view(np.uint64)
        return result


@dataclass(frozen=True)
class RunResult:
    """What one run of a session produced."""

    columns: dict[str, np.ndarray]  # "time" first; empty when an observer was given
    steps: int
    rows: int
    start_time: float
    stop_time: float
    step_size: float
    wall_time_s: float
    parameters: dict[str, object] = field(default_factory=dict)  # see effective_parameters
    algorithm: str = "jacobi"
    retried_steps: int = 0
    ended: str | None = None  # an FMU asked to end the run early: who and when


class _SessionLog(FmuLog):
    """The FMU log of a session, emptied before each run so that a failure is never
    described by a message of an earlier run."""

    def clear(self) -> None:
        self._messages.clear()


class Session:
    """``ssp_path`` (a .ssp, a .ssd or a folder) loaded and instantiated once.

    ``record``: globs of ``Component.variable`` (default: the SSD's connectors), the
    columns of every run (``columns``). ``warnings`` are the loader's warnings.
    ``scratch``: the folder in which the session makes its temporary folder (default: the
    system's temporary folder), e.g. one that its caller removes however the process ends.
    """

    def __init__(self, ssp_path: str | Path, *, record: list[str] = (),
                 scratch: str | Path | None = None):
        ssp_path = arguments.path(ssp_path, "ssp_path")
        record = arguments.names(record, "record")
        scratch = arguments.path(scratch, "scratch", optional=True)
        self._tmp = tempfile.TemporaryDirectory(prefix="master-session-", dir=scratch,
                                                ignore_cleanup_errors=True)
        self._execution: Execution | None = None
        self.usable = False
        try:
            work = Path(self._tmp.name)
            self.source = open_source(ssp_path, work)
            self.system = flatten(load_ssd(self.source))
            cache = ModelCache(work / "fmus")
            self.models = [cache.load(c.path, self.source.display(c.path), c.implementation)
                           for c in self.system.components]
            self._bindings = binding_values(self.system, self.models)
            links, self.warnings = couple(self.system, self.models, given_values(self._bindings))
            self.wiring = wire_system = wire(self.system, self.models, links)
            self.names = [c.name for c in self.system.components]
            self._connected = {(link.target, link.target_var.name) for link in links}
            self.columns, extra = select_columns(list(record), self.system, self.models, wire_system)
            self._log = _SessionLog()
            self._execution = Execution([Slave(n, m, self._log) for n, m in zip(self.names, self.models)],
                                        wire_system)
            for s, solver in zip(self._execution.slaves, map(
                    solvers_for(self.system.components, self.models).get, self.names)):
                s.solver = solver
            default = self.system.experiment
            start = default.start_time if default.start_time is not None else 0.0
            self._setup = (start, default.stop_time)
            self._execution.instantiate(*self._setup)
            self._extra_ops = self._execution.compile_reads(extra)
        except BaseException:
            self.close()
            raise
        self.usable = True
        self._dirty = False  # the instances have run (or failed) since they were set up
        self.runs = 0

    @property
    def column_names(self) -> list[str]:
        return ["time", *(c.name for c in self.columns)]

    # --- runs -------------------------------------------------------------------------

    def run(self, parameters: dict[str, object] | None = None, *, start_time: float | None = None,
            stop_time: float | None = None, step_size: float | None = None,
            parameter_sets: list[str] = (), algorithm: str = "jacobi",
            step_multiples: dict[str, int] | None = None, rollback: bool = False,
            events: str | Path | None = None, record_every: int = 1, observer=None,
            progress: Callable[[int], object] | None = None) -> RunResult:
        """One run from freshly reset instances; arguments as for ``master.simulate``
        (``parameters`` values may be numbers or text). The recorded columns are returned
        in ``RunResult.columns`` unless ``observer`` (anything with ``observe(time,
        values)``, slots as in ``columns``) is given. A failure raises ``MasterError``."""
        if self._execution is None:
            raise MasterError("the session is closed")
        if not self.usable:
            raise MasterError("the session is unusable after an FMU failed fatally; open a new one")
        began = _time.perf_counter()
        parameters = arguments.mapping(parameters, "parameters")
        parameter_sets = arguments.names(parameter_sets, "parameter_sets")
        step_multiples = arguments.mapping(step_multiples, "step_multiples", keys="component")
        events = arguments.path(events, "events", optional=True)
        options = _check_options(record_every, None)
        experiment = resolve_experiment(self.system.experiment, start_time, stop_time, step_size)
        start_values = (self._bindings
                        + named_set_values(list(parameter_sets), self.source, self.system, self.models)
                        + override_values({k: str(v) for k, v in (parameters or {}).items()},
                                          self.system, self.models))
        algo = make_algorithm(algorithm, multiples=_multiples(step_multiples or {}, self.names),
                              rollback=rollback)
        timed = (_events.load_events(events, self.system, self.models, experiment, self._connected)
                 if events is not None else {})
        table = TableRecorder(self.columns) if observer is None else None
        ex = self._execution
        try:
            self._prepare(experiment)
            self._dirty = True
            ex.set_start_values(start_values)
            ended = run_steps(ex, algo, experiment, self.models,
                              table if observer is None else observer, extra_ops=self._extra_ops,
                              timed=timed, record_every=options["record_every"], progress=progress)
            for s in ex.slaves:  # a complete run ends as one: fmi2Terminate
                s.call("fmi2Terminate", s.fmu.terminate, when=s.when())
                s.state = "terminated"
        finally:
            ex.free_states()
            if any(s.status == "fatal" for s in ex.slaves):
                self.usable = False
        self.runs += 1
        return RunResult(
            columns=table.table() if table is not None else {}, steps=experiment.steps,
            rows=table.rows if table is not None else 0, start_time=experiment.start_time,
            stop_time=experiment.stop_time, step_size=experiment.step_size,
            wall_time_s=_time.perf_counter() - began,
            parameters=effective_parameters(self.names, self.models, start_values),
            algorithm=algo.name, retried_steps=algo.retries, ended=str(ended) if ended else None)

    def warm_up(self, step_size: float | None = None) -> bool:
        """One run of one macro step (``step_size``, default the SSD's) with the SSD's
        values, neither counted in ``runs`` nor returned: what a system's first run pays
        once (modules its FMUs or the master import on first use, first calls) is paid now,
        e.g. while a caller waits for other work anyway. The next run resets the instances
        as after any run. True when it ran; a failure is ignored (the next run meets it
        again and reports it; after fmi2Fatal the session is not ``usable``)."""
        before = self.runs
        try:
            default = self.system.experiment
            start = default.start_time if default.start_time is not None else 0.0
            h = step_size if step_size is not None else default.step_size
            if h is None:
                return False
            self.run(start_time=start, stop_time=start + h, step_size=h)
        except MasterError:
            return False
        finally:
            self.runs = before
        return True

    def _prepare(self, experiment: Experiment) -> None:
        """Reset and set up every instance, unless they are untouched and set up for
        this experiment's times already."""
        ex = self._execution
        setup = (experiment.start_time, max(experiment.stop_time, experiment.end_time))
        self._log.clear()
        ex.time = None
        for s in ex.slaves:
            s.time = experiment.start_time
        if not self._dirty and setup == self._setup:
            return
        try:
            for s in ex.slaves:
                s.call("fmi2Reset", s.fmu.reset)
                s.state, s.status = "instantiated", "ok"
                s.call("fmi2SetupExperiment", s.fmu.setupExperiment, None, *setup)
        except MasterError:
            self.usable = False
            raise
        self._setup, self._dirty = setup, False

    # --- life cycle ---------------------------------------------------------------------

    def close(self) -> None:
        """Free every instance and remove the extracted files (never raises)."""
        execution, self._execution = self._execution, None
        self.usable = False
        if execution is not None:
            execution.close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
