"""``simulate``: run an SSP system with a fixed-step co-simulation algorithm."""

from __future__ import annotations

import logging
import math
import time as _time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from master import arguments, scratch
from master.errors import Interrupted, MasterError, uninterrupted
from master.fmi.me import solvers_for
from master.fmi.model import ModelCache
from master.output.recorder import Observer, Recorder, import_sink_modules
from master.output.results import read_results
from master.run import events as _events
from master.run.algorithm import make_algorithm
from master.run.coupling import couple
from master.run.execution import Execution, SimulationEnded
from master.run.experiment import Experiment, resolve_experiment
from master.run.parameters import (binding_values, effective_parameters, named_set_values,
                                   override_values)
from master.run.selection import select_columns
from master.run.wiring import wire
from master.ssp.flatten import flatten
from master.ssp.package import open_source
from master.ssp.ssd import load_ssd
from master.workers.remote import RemoteFmu, usable_cores
from master.workers.remote import available as remote_available

_LOG = logging.getLogger("master")


@dataclass(frozen=True)
class SimulationResult:
    """What a finished run produced. ``columns`` are the result's columns, ``time`` first."""

    results_path: Path | None    # None: the run had no out_dir, its rows are in ``data``
    steps: int
    start_time: float
    stop_time: float
    step_size: float
    wall_time_s: float
    components: list[str]
    columns: list[str]
    parameters: dict[str, object] = field(default_factory=dict)  # see effective_parameters
    algorithm: str = "jacobi"
    order: list[str] = field(default_factory=list)  # the order FMUs step in (Gauss-Seidel)
    warnings: list[str] = field(default_factory=list)
    retried_steps: int = 0  # macro steps redone in sub-steps after a discard
    rows: int = 0
    parallel: list[str] = field(default_factory=list)  # components run in worker processes
    ended: str | None = None  # why the run ended before stop_time (an FMU asked to), if it did
    end_time: float | None = None  # the time of the last row, when the run ended early
    data: dict | None = None  # column -> numpy array, when the run had no out_dir


def simulate(ssp_path: str | Path, out_dir: str | Path | None = None, *,
             start_time: float | None = None, stop_time: float | None = None,
             step_size: float | None = None, parameters: dict[str, str] | None = None,
             parameter_sets: list[str] = (), algorithm: str = "jacobi",
             step_multiples: dict[str, int] | None = None, events: str | Path | None = None,
             record: list[str] = (), record_every: int = 1, results_format: str = "csv",
             real_time: float | None = None, rollback: bool = False,
             parallel: Sequence[str] | None = None, fmu_stop_time: str = "given",
             solvers: Sequence[str] = (), fmu_timeout: float | None = None,
             progress: Callable[[int], object] | None = None,
             warn: Callable[[str], object] | None = None) -> SimulationResult:
    """Simulate the system of ``ssp_path`` (a .ssp, a .ssd or a folder holding
    SystemStructure.ssd) and write ``out_dir/results.csv`` (or ``.parquet``); without
    ``out_dir``, nothing is written and the result's ``data`` holds the columns.

    Times default to the SSD's DefaultExperiment, the step size to its OSP
    ``FixedStepAlgorithm baseStepSize``. Start values, later ones winning: the
    SSD's parameter bindings, the ``parameter_sets`` named (.ssv files of the
    SSP), then ``parameters`` (``"Component.variable"`` -> text).
    ``step_multiples`` maps component names to N (step every N macro steps).
    ``events`` is a TOML or CSV file of timed changes (``master.run.events``).
    ``record`` holds globs of ``Component.variable`` names (default: the SSD's
    connectors), recorded every ``record_every`` steps and at the end.
    ``real_time`` paces the run at that many times the wall clock.
    ``parallel`` names components whose FMUs run each in a worker process of its own,
    stepping in parallel with the others (``master.workers.remote``; the results are the same);
    None (default): those the SSD annotates so (``OwnProcess``), when their steps overlap
    the master's (Jacobi without rollback or step multiples) and this machine has a core
    for the master and each of them, else none; ``()``: none.
    ``solvers``: ``COMP=METHOD[:rtol=R,max-step=S]`` for Model Exchange components
    (``master.fmi.me``; after the SSD's ``Solver`` annotations; default CVode, rtol 1e-6).
    ``fmu_stop_time``: "given" (default, as FMI intends) passes the stop time to
    ``fmi2SetupExperiment``; "none" passes none (stopTimeDefined false), for FMUs that
    misuse it (some jump to their stop-time state; libcosim never passes it).
    ``fmu_timeout``: seconds each FMI call of an FMU in a worker process may take (None: no
    limit); a call that takes longer is named in the error, its worker is killed and the
    rows so far are kept. (An FMU in the master's process cannot be stopped inside a call.)
    ``progress(total_steps)`` may return a bar with ``update(n)`` and ``close()``;
    ``warn(message)`` receives warnings (default: the ``master`` logger).

    User errors raise ``MasterError`` (one line); FMUs are freed and temporary
    files removed in every case. When a run fails (or is interrupted) after
    recording began, the rows so far are kept as ``results.incomplete.<ext>``
    and the message says so; ``results.<ext>`` is only ever a complete run. An FMU that
    asks to end the simulation (fmi2Discard, then fmi2Terminated) ends it cleanly:
    ``results.<ext>`` holds the rows up to then, ``SimulationResult.ended`` says who and when.
    """
    began = _time.perf_counter()
    warn = warn or _LOG.warning
    ssp_path = arguments.path(ssp_path, "ssp_path")
    out_dir = arguments.path(out_dir, "out_dir", optional=True)
    parameters = arguments.mapping(parameters, "parameters")
    parameter_sets = arguments.names(parameter_sets, "parameter_sets")
    step_multiples = arguments.mapping(step_multiples, "step_multiples", keys="component")
    events = arguments.path(events, "events", optional=True)
    record = arguments.names(record, "record")
    parallel = arguments.names(parallel, "parallel") if parallel is not None else None
    solvers = arguments.names(solvers, "solvers")
    options = _check_options(record_every, real_time)
    if fmu_timeout is not None and not (isinstance(fmu_timeout, (int, float))
                                        and math.isfinite(fmu_timeout) and fmu_timeout > 0):
        raise MasterError(f"--fmu-timeout must be a finite number of seconds > 0 "
                          f"(got {fmu_timeout!r})")
    if fmu_stop_time not in ("given", "none"):
        raise MasterError(f"--fmu-stop-time must be 'given' or 'none' (got {fmu_stop_time!r})")
    outcome: dict = {}  # "complete": what to say of a complete run interrupted while cleaning up
    with _work_folder(outcome) as tmp:
        work = Path(tmp)
        source = open_source(ssp_path, work)
        system = flatten(load_ssd(source))
        experiment = resolve_experiment(system.experiment, start_time, stop_time, step_size)
        names = [c.name for c in system.components]
        algo = make_algorithm(algorithm, multiples=_multiples(step_multiples or {}, names),
                              rollback=rollback)
        remote = remote_components(parallel, system.components,
                                   overlap=algo.name == "jacobi" and not rollback and algo.uniform)
        spin = usable_cores() > len(remote)
        # worker processes start now: they import fmpy while the FMUs are extracted here
        # the annotated ones (not those named) may fall back to this process on a busy machine
        workers = {name: RemoteFmu(name, spin=spin, label=str(work), fallback=parallel is None,
                                   timeout=fmu_timeout)
                   for name in sorted(remote)}
        if fmu_timeout is not None and not remote:
            warn("--fmu-timeout applies to FMUs in worker processes (--parallel); "
                 "no component runs in one")
        try:
            cache = ModelCache(work / "fmus")
            models = [cache.load(c.path, source.display(c.path), c.implementation) for c in system.components]
            start_values = (binding_values(system, models)
                            + named_set_values(list(parameter_sets), source, system, models)
                            + override_values(parameters or {}, system, models))
            links, warnings = couple(system, models, given_values(start_values))
            wiring = wire(system, models, links)
            connected = {(link.target, link.target_var.name) for link in links}
            timed = (_events.load_events(events, system, models, experiment, connected)
                     if events is not None else {})
            columns, extra = select_columns(list(record), system, models, wiring)
            execution = Execution.create(names, models, wiring, remote=remote, spin=spin,
                                         workers=workers,
                                         solvers=solvers_for(system.components, models, solvers))
        except BaseException:
            for worker in workers.values():
                worker.close()
            raise
        for w in warnings:
            warn(w)
        recorder = None
        done = False
        try:
            stop = max(experiment.stop_time, experiment.end_time)
            if remote:  # the workers load their FMUs meanwhile: instantiate waits for them
                import_sink_modules(results_format)
            execution.instantiate(experiment.start_time, stop if fmu_stop_time == "given" else None)
            execution.set_start_values(start_values)
            target = Path(out_dir) if out_dir is not None else work / "results"
            recorder = Recorder(target, columns, results_format)
            ended = run_steps(execution, algo, experiment, models, recorder,
                              extra_ops=execution.compile_reads(extra), timed=timed,
                              record_every=options["record_every"],
                              real_time=options["real_time"], progress=progress)
            end_time = recorder.last_time if ended is not None else None
            failure = execution.close()  # fmi2Terminate, fmi2FreeInstance: failures count
            if failure is not None:
                raise failure
            results_path = recorder.commit()
            rows, done = recorder.rows, True
            if out_dir is not None:
                outcome["complete"] = (f"the run was complete, results in {results_path}; "
                                       "interrupted while it cleaned up")
            data = None
            if out_dir is None:
                text = [c.name for c in columns if c.type in ("String", "Binary")]
                data, results_path = read_results(results_path, text), None
        except MasterError as e:
            # the rows so far are kept in the output folder (none given: in a temporary
            # folder that is removed, so nothing is kept or named)
            last = recorder.last_time if recorder is not None else None
            kept = recorder.keep_incomplete() if recorder is not None and out_dir else None
            if kept is None:
                raise
            recorder = None
            raise MasterError(f"{e} (results up to t={last!r} kept in {kept})") from None
        except KeyboardInterrupt:
            kept = recorder.keep_incomplete() if recorder is not None and out_dir else None
            if kept is None:
                raise
            last, recorder = recorder.last_time, None
            raise Interrupted(f"results up to t={last!r} kept in {kept}") from None
        finally:
            if recorder is not None and not done:
                recorder.discard()
            # nothing left to do after a complete run
            _cleanup(lambda: execution.close(hurry=True), outcome)
    order = [names[i] for i in getattr(algo, "order", range(len(names)))]
    return SimulationResult(
        results_path=results_path, steps=ended.k if ended else experiment.steps, start_time=experiment.start_time,
        stop_time=experiment.stop_time, step_size=experiment.step_size,
        wall_time_s=_time.perf_counter() - began, components=names,
        columns=["time", *(c.name for c in columns)],
        parameters=effective_parameters(names, models, start_values), algorithm=algo.name, order=order,
        warnings=warnings, retried_steps=algo.retries, rows=rows,
        parallel=[s.name for s in execution.slaves if s.remote], data=data,
        ended=str(ended) if ended else None, end_time=end_time)


@contextmanager
def _work_folder(outcome: dict):
    """The run's temporary folder (extracted SSP, FMUs, results of a run without an output
    folder), removed to the end though a KeyboardInterrupt comes meanwhile."""
    tmp = scratch.make("master-")
    try:
        yield tmp
    finally:
        _cleanup(lambda: scratch.remove(tmp), outcome)


def _cleanup(action, outcome: dict) -> None:
    """``action()`` to its end (``master.errors.uninterrupted``); an interrupt that came
    meanwhile, after the run completed, says so (``outcome["complete"]``)."""
    try:
        uninterrupted(action)
    except KeyboardInterrupt:
        if outcome.get("complete"):
            raise Interrupted(outcome["complete"]) from None
        raise


def given_values(start_values) -> set[tuple[int, str]]:
    """``(component index, variable name)`` of the variables given a start value."""
    return {(v.index, v.variable.name) for v in start_values}


def run_steps(execution: Execution, algo, experiment: Experiment, models: list, recorder: Observer,
              *, extra_ops=(), timed: dict | None = None, record_every: int = 1,
              real_time: float | None = None, progress: Callable[[int], object] | None = None
              ) -> SimulationEnded | None:
    """The master's one stepping loop (``simulate`` and ``master.session.Session.run``).

    ``execution`` is instantiated and its start values are set. ``algo`` initializes it,
    then steps it from the start to the stop of ``experiment``, applying the ``timed``
    events; ``recorder.observe(t, values)`` gets the row after initialization, every
    ``record_every``-th one and the last (``extra_ops``: reads of recorded variables that
    are not exchanged). ``progress`` and ``real_time`` as for ``simulate``. Returns the
    ``SimulationEnded`` of an FMU that asked to end the run early (the rows recorded so far
    stand), else None.
    """
    timed = timed or {}
    columns = getattr(recorder, "columns", None)  # None: an observer that may read any slot
    execution.watch(None if columns is None else [c.slot for c in columns])
    algo.initialize(execution, experiment, models)
    values = execution.values
    _at(execution, timed, 0)
    execution.read(extra_ops)
    recorder.observe(experiment.time(0), values)
    bar = progress(experiment.steps) if progress is not None else None
    try:
        pace = _Pacer(real_time, experiment.start_time) if real_time is not None else None
        every, steps, step = record_every, experiment.steps, algo.step
        # only a worker's FMU can begin its next step early (nothing to call without one)
        start_next = algo.start_next if algo.workers else None
        remote_extras = any(slave.remote for *_, slave, _kind in extra_ops)
        algo.start_early(lambda k: k not in timed and not (
            remote_extras and (k % every == 0 or k == steps)))
        for k in range(steps):
            step(k)
            if timed:
                _at(execution, timed, k + 1)
            if (k + 1) % every == 0 or k + 1 == steps:
                if extra_ops:
                    execution.read(extra_ops)
                if start_next is not None:
                    start_next(k + 1)
                execution.fill(watched=True)
                recorder.observe(experiment.time(k + 1), values)
            elif start_next is not None:
                start_next(k + 1)
            if bar is not None:
                bar.update(1)
            if pace is not None:
                pace(experiment.time(k + 1))
    except SimulationEnded as e:
        if e.exchanged:  # the values of the step's end, which every FMU reached: the last row
            execution.read(extra_ops)
            execution.fill()
            recorder.observe(experiment.time(e.k), values)
            if bar is not None:
                bar.update(1)
        return e
    finally:
        execution.fill()  # values as the last exchange left them (a session's next run)
        if bar is not None:
            bar.close()
    return None


def _at(execution: Execution, timed: dict, k: int) -> None:
    """Apply the events of communication point k, then exchange once more."""
    if k in timed:
        execution.fill()
        _events.apply(execution, timed[k])
        execution.read()
        execution.write()


def remote_components(given: Sequence[str] | None, components, overlap: bool = True
                      ) -> frozenset[str]:
    """The components to run in worker processes (``simulate``'s ``parallel``): ``given``,
    checked against ``components``; when None the annotated ones, if their steps can
    overlap the master's (``overlap``: Jacobi without rollback or step multiples) and the
    cores suffice."""
    names = [c.name for c in components]
    if given is None:
        wanted = frozenset(c.name for c in components if c.own_process)
        why = (remote_available() or
               ("the steps would not overlap (Gauss-Seidel, rollback or step multiples)"
                if not overlap else None) or
               (f"{usable_cores()} usable CPU cores" if usable_cores() <= len(wanted) else None))
        if wanted and why:
            _LOG.info("running %s in the master's process: %s", ", ".join(sorted(wanted)), why)
            return frozenset()
        return wanted
    for name in given:
        if name not in names:
            raise MasterError(f"--parallel '{name}': no component '{name}' (components: "
                              f"{', '.join(names)})")
    if given and remote_available() is not None:
        raise MasterError(f"--parallel: {remote_available()}")
    return frozenset(given)


def _multiples(given: dict[str, int], names: list[str]) -> dict[int, int]:
    result = {}
    for name, n in given.items():
        if name not in names:
            raise MasterError(f"--step-multiple '{name}={n}': no component '{name}'")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise MasterError(f"--step-multiple '{name}={n}': the multiple must be an integer >= 1 "
                              f"(got {n!r})")
        result[names.index(name)] = n
    return result


def _check_options(record_every, real_time) -> dict:
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise MasterError(f"--record-every must be an integer >= 1 (got {record_every!r})")
    if real_time is not None and not (isinstance(real_time, (int, float)) and math.isfinite(real_time)
                                      and real_time > 0):
        raise MasterError(f"--real-time factor must be a finite number > 0 (got {real_time!r})")
    return {"record_every": record_every, "real_time": real_time}


class _Pacer:
    """Sleeps so that simulated time advances ``factor`` times as fast as the wall clock."""

    def __init__(self, factor: float, start: float):
        self.factor, self.start, self.wall0 = factor, start, _time.perf_counter()

    def __call__(self, t: float) -> None:
        delay = self.wall0 + (t - self.start) / self.factor - _time.perf_counter()
        if delay > 0:
            _time.sleep(delay)
