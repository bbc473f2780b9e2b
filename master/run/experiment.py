"""The fixed-step time grid of a run: t_k = start + k h, k = 0 .. steps, kept in whole
nanoseconds as OSP libcosim keeps it: t_k = (start_ns + k h_ns) / 1e9, and the FMUs step
from t_k by t_{k+1} - t_k. So the time column reads 0.3, not 0.30000000000000004, and our
master and libcosim hand the FMUs the same doStep arguments (docs/interop.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from master.errors import MasterError
from master.ssp.ssd import DefaultExperiment


@dataclass(frozen=True)
class Experiment:
    start_time: float
    stop_time: float
    step_size: float
    steps: int
    start_ns: int
    step_ns: int

    def time_ns(self, k: int) -> int:
        """Communication point k [ns]."""
        return self.start_ns + k * self.step_ns

    def time(self, k: int) -> float:
        """Communication point k [s], without accumulated rounding."""
        return (self.start_ns + k * self.step_ns) / 1e9

    @property
    def end_time(self) -> float:
        """The last communication point (equals stop_time up to rounding)."""
        return self.time(self.steps)


def resolve_experiment(default: DefaultExperiment, start_time: float | None,
                       stop_time: float | None, step_size: float | None) -> Experiment:
    """Arguments win over the SSD's DefaultExperiment (and its OSP step size)."""
    start = _number("start time", start_time if start_time is not None else
                    (default.start_time if default.start_time is not None else 0.0))
    stop = stop_time if stop_time is not None else default.stop_time
    if stop is None:
        raise MasterError("no stop time known: the SSD has no DefaultExperiment stopTime "
                          "and none was given")
    stop = _number("stop time", stop)
    h = step_size if step_size is not None else default.step_size
    if h is None:
        raise MasterError("no step size known: the SSD's DefaultExperiment has no "
                          "osp:FixedStepAlgorithm baseStepSize annotation and none was given")
    h = _number("step size", h)
    if not h > 0:
        raise MasterError(f"step size must be > 0 (got {h!r})")
    if not stop > start:
        raise MasterError(f"stop time must be greater than start time (start {start!r}, stop {stop!r})")
    for what, x in (("start time", start), ("stop time", stop), ("step size", h)):
        if not math.isfinite(x * 1e9):  # finite, but not as a number of nanoseconds
            raise MasterError(f"{what} {x!r} s is too large: the master keeps time in integer "
                              "nanoseconds")
    step_ns, start_ns = round(h * 1e9), round(start * 1e9)
    if step_ns < 1 or abs(h * 1e9 - step_ns) > 1e-3:
        raise MasterError(f"step size must be whole nanoseconds, at least 1 ns (got {h!r} s): "
                          "the master keeps time in integer nanoseconds")
    ratio = (stop - start) / h
    steps = round(ratio)
    span_ns = round(stop * 1e9) - start_ns
    if steps < 1 or abs(ratio - steps) > 1e-9 * ratio or abs(span_ns - steps * step_ns) > 1:
        raise MasterError(f"the interval from {start!r} to {stop!r} is not a whole number of "
                          f"steps of {h!r} ({ratio!r} steps)")
    return Experiment(start, stop, h, steps, start_ns, step_ns)


def _number(what: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise MasterError(f"{what} must be a number (got {value!r})") from None
    if not math.isfinite(x):
        raise MasterError(f"{what} must be finite (got {x!r})")
    return x
