"""``simulate``: run an SSP system with a fixed-step co-simulation algorithm."""

from __future__ import annotations

import tempfile
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from master.algorithm import make_algorithm
from master.execution import Execution
from master.experiment import resolve_experiment
from master.model import ModelCache
from master.package import open_source
from master.parameters import binding_values, effective_parameters, override_values
from master.recorder import CsvRecorder
from master.ssd import load_ssd
from master.wiring import wire


@dataclass(frozen=True)
class SimulationResult:
    """What a finished run produced. ``columns`` are the CSV header, ``time`` first."""

    results_path: Path
    steps: int
    start_time: float
    stop_time: float
    step_size: float
    wall_time_s: float
    components: list[str]
    columns: list[str]
    parameters: dict[str, object]   # "Component.variable" -> value used (see effective_parameters)


def simulate(ssp_path: str | Path, out_dir: str | Path, *,
             start_time: float | None = None, stop_time: float | None = None,
             step_size: float | None = None, parameters: dict[str, str] | None = None,
             algorithm: str = "jacobi", progress: Callable[[int], object] | None = None,
             ) -> SimulationResult:
    """Simulate the system of ``ssp_path`` (a .ssp, a .ssd or a folder holding
    SystemStructure.ssd) and write ``out_dir/results.csv``.

    Times default to the SSD's DefaultExperiment, the step size to its OSP
    ``FixedStepAlgorithm baseStepSize``. ``parameters`` maps
    ``"Component.variable"`` to text, applied after the SSD's bindings.
    ``progress(total_steps)`` may return a bar with ``update(n)`` and ``close()``.
    User errors raise ``MasterError``; FMUs are freed and temporary files
    removed in every case. A run that gets as far as recording replaces an
    older ``results.csv``; if it then fails, no ``results.csv`` is left.
    """
    began = _time.perf_counter()
    algo = make_algorithm(algorithm)
    with tempfile.TemporaryDirectory(prefix="master-", ignore_cleanup_errors=True) as tmp:
        work = Path(tmp)
        source = open_source(ssp_path, work)
        system = load_ssd(source)
        experiment = resolve_experiment(system.experiment, start_time, stop_time, step_size)
        cache = ModelCache(work / "fmus")
        models = [cache.load(c.path, source.display(c.path)) for c in system.components]
        wiring = wire(system, models)
        start_values = (binding_values(system, models)
                        + override_values(parameters or {}, system, models))
        names = [c.name for c in system.components]
        execution = Execution.create(names, models, wiring)
        recorder = bar = None
        try:
            execution.instantiate(experiment.start_time,
                                  max(experiment.stop_time, experiment.end_time))
            execution.set_start_values(start_values)
            recorder = CsvRecorder(Path(out_dir), wiring.columns)
            observers = [recorder]
            algo.initialize(execution, experiment)
            for o in observers:
                o.observe(experiment.time(0), execution.values)
            bar = progress(experiment.steps) if progress is not None else None
            for k in range(experiment.steps):
                algo.step(k)
                t = experiment.time(k + 1)
                for o in observers:
                    o.observe(t, execution.values)
                if bar is not None:
                    bar.update(1)
            results_path = recorder.commit()
            recorder = None
        finally:
            if bar is not None:
                bar.close()
            if recorder is not None:
                recorder.discard()
            execution.close()
    return SimulationResult(
        results_path=results_path, steps=experiment.steps, start_time=experiment.start_time,
        stop_time=experiment.stop_time, step_size=experiment.step_size,
        wall_time_s=_time.perf_counter() - began, components=names,
        columns=["time", *(c.name for c in wiring.columns)],
        parameters=effective_parameters(names, models, start_values))
