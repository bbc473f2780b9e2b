"""Run an SSP with OSP libcosim (``libcosimpy``), unchanged, in a child process.

``simulate_libcosim`` reads the SSP with the master's own reader (``master.output.describe``: the
connector columns in SSD order and the time grid, with the same checks as ``simulate``),
then runs ``auvtrack.engines.libcosim_worker`` in a fresh process, which loads the SSP in
libcosim (``CosimExecution.from_ssp_file``: libcosim's own SSP reader, parameter bindings
and step size), steps it with a last-value observer and streams the rows through the
master's recorder: the same ``results.csv`` / ``.parquet`` layout as ``simulate``.

Rows: libcosim initializes inside its first step and has no observation of the state after
initialization, so there is no row at the start time. The row at t_k (k >= 1) holds the
values after the step that ends at t_k, as ours does; times are libcosim's clock, integer
nanoseconds, like ours.
"""
from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Callable

from auvtrack.engines import EngineError
from master import SimulationResult
from master.workers import children
from master.output.describe import describe_ssp
from master.output.recorder import FORMATS

ROOT = Path(__file__).resolve().parent.parent.parent
WORKER = (sys.executable, "-m", "auvtrack.engines.libcosim_worker")


def available() -> bool:
    return importlib.util.find_spec("libcosimpy") is not None


def simulate_libcosim(ssp_path: str | Path, out_dir: str | Path, *,
                      stop_time: float | None = None, step_size: float | None = None,
                      parameters: dict[str, str] | None = None, record_every: int = 1,
                      results_format: str = "csv", log_level: str = "WARNING",
                      progress: Callable[[int], object] | None = None) -> SimulationResult:
    """Run ``ssp_path`` in libcosim and write ``out_dir/results.csv`` (see the module doc).

    ``stop_time`` defaults to the SSD's DefaultExperiment (libcosim itself ignores it);
    ``step_size`` to the SSD's OSP FixedStepAlgorithm (which libcosim reads itself).
    ``parameters`` ("Component.variable" -> text) become libcosim initial values, after the
    SSD's bindings. Errors raise ``EngineError`` (one line), also when libcosim crashes the
    child process; results of a failed run are kept as ``results.incomplete.<ext>``."""
    if not available():
        raise EngineError("--engine libcosim needs the package libcosimpy "
                          "(pip install 'auvtrack[libcosim]')")
    request = worker_request(ssp_path, out_dir, stop_time=stop_time, step_size=step_size,
                             parameters=parameters, record_every=record_every,
                             results_format=results_format, log_level=log_level)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    before = set(out.glob(".results-*.tmp"))
    bar = progress(request["steps"]) if progress is not None else None
    # the worker's temporary folder is ours, removed whatever it ends with: libcosim
    # extracts the FMUs into libcosim_<uuid> there, which a crashed worker leaves behind
    with tempfile.TemporaryFile(mode="w+", prefix="libcosim-log-") as log, \
            tempfile.TemporaryDirectory(prefix="auvtrack-libcosim-") as scratch:
        proc = subprocess.Popen(WORKER, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=log, text=True,
                                env=dict(worker_environment(), TMPDIR=scratch))
        reports, done = [], 0
        try:
            proc.stdin.write(json.dumps(request))
            proc.stdin.close()
            for line in proc.stdout:
                if line.startswith("progress "):
                    k = int(line.split()[1])
                    if bar is not None:
                        bar.update(k - done)
                    done = k
                else:
                    reports.append(line.rstrip("\n"))
            code = children.wait(proc)
        except KeyboardInterrupt:
            _stop(proc)
            raise
        finally:
            if bar is not None:
                bar.close()
            if children.running(proc):
                _stop(proc)
        log.seek(0)
        log_text = log.read()
    for left in set(out.glob(".results-*.tmp")) - before:   # a crashed worker's partial file
        left.unlink(missing_ok=True)
    return _result(code, reports, log_text)


def worker_request(ssp_path: str | Path, out_dir: str | Path, *, stop_time: float | None = None,
                   step_size: float | None = None, parameters: dict[str, str] | None = None,
                   record_every: int = 1, results_format: str = "csv",
                   log_level: str = "WARNING") -> dict:
    """The JSON request that ``WORKER`` reads on stdin (arguments as ``simulate_libcosim``)."""
    if results_format not in FORMATS:
        raise EngineError(f"unknown results format {results_format!r}; supported: {', '.join(FORMATS)}")
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise EngineError(f"--record-every must be an integer >= 1 (got {record_every!r})")
    description = describe_ssp(ssp_path, stop_time=stop_time, step_size=step_size)
    exp = description.experiment
    step_ns = round(exp.step_size * 1e9)
    if step_ns < 1 or abs(step_ns - exp.step_size * 1e9) > 1e-6 * step_ns:
        raise EngineError(f"libcosim steps in whole nanoseconds; step size {exp.step_size!r} s "
                          "is not one")
    return {
        "ssp": str(Path(ssp_path).resolve()), "out_dir": str(Path(out_dir).resolve()),
        "columns": description.columns, "steps": exp.steps, "step_ns": step_ns,
        "step_given": step_size is not None, "record_every": record_every,
        "format": results_format, "log_level": log_level,
        "parameters": [[_check_name(k, v, description.components), v]
                       for k, v in (parameters or {}).items()],
    }


def _check_name(key: str, text: str, components: tuple[str, ...]) -> str:
    comp = next((c for c in sorted(components, key=len, reverse=True)
                 if key.startswith(c + ".")), None)
    if comp is None:
        raise EngineError(f"--param '{key}={text}': no component "
                          f"'{key.partition('.')[0]}' (components: {', '.join(components)})")
    return key


def worker_environment() -> dict:
    """The worker's environment: ours, with the folder holding this auvtrack (a checkout or
    site-packages) first on PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def _stop(proc: subprocess.Popen) -> None:
    from auvtrack import interrupt

    stop = interrupt.received()
    if stop != signal.SIGINT:    # SIGTERM or SIGHUP may have come to this process alone
        proc.send_signal(stop)   # (the worker ignores a second one)
    if children.wait(proc, 10) is None:   # it got the same Ctrl-C and keeps its rows
        children.kill(proc)


def _result(code: int, reports: list[str], log_text: str) -> SimulationResult:
    for line in reports:
        kind, _, payload = line.partition(" ")
        if kind == "result" and code == 0:
            r = json.loads(payload)
            result = SimulationResult(
                results_path=Path(r["results_path"]), steps=r["steps"],
                start_time=r["start_time"], stop_time=r["stop_time"],
                step_size=r["step_size"], wall_time_s=r["wall_time_s"],
                components=r["components"], columns=r["columns"],
                parameters=r["parameters"], algorithm="libcosim (fixed step, Jacobi)",
                rows=r["rows"])
            object.__setattr__(result, "loop_time_s", r["loop_time_s"])
            return result
        if kind == "error":
            raise EngineError(json.loads(payload))
    if code == 130 or code == -signal.SIGINT:
        raise KeyboardInterrupt
    if code < 0:
        name = signal.Signals(-code).name
        if any(line.startswith("result ") for line in reports):
            raise EngineError(f"libcosim's process crashed at exit ({name}), after it reported "
                              f"its results{_last_log_line(log_text)}")
        raise EngineError(f"libcosim crashed its process ({name}){_last_log_line(log_text)}")
    raise EngineError(f"the libcosim process failed (exit status {code}){_last_log_line(log_text)}")


def _last_log_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    errors = [ln for ln in lines if "[error]" in ln or "[fatal]" in ln or "Error" in ln]
    last = (errors or lines or [""])[-1]
    return f"; last log line: {last[:300]}" if last else ""
