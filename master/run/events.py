"""Scenario events: time-triggered changes of tunable parameters or unconnected inputs.

An events file is TOML::

    [[event]]
    time = 600.0
    set = { "Plant.load" = 1.2, "Source.frequency" = 0.5 }

or CSV with the header ``time,variable,value`` (one change per row). Each
time must be a communication point t_k with 0 <= k < steps. At t_k the
master sets the values after the exchange of t_k, exchanges again and then
records the row of t_k: the step from t_k is the first to use them. Only
variables the FMU lets change between steps qualify: parameters declared
``variability="tunable"`` and inputs that no connection feeds.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from fmpy.model_description import ModelVariable

from master.errors import MasterError
from master.fmi.model import FmuModel
from master.run.experiment import Experiment
from master.run.parameters import integer_range, parse_value
from master.ssp.flatten import SystemStructure
from master.tomlio import read_toml


@dataclass(frozen=True)
class Event:
    """Set ``variable`` of component ``index`` to ``value`` at communication point ``k``."""

    k: int
    index: int
    variable: ModelVariable
    value: object
    origin: str


def load_events(path: str | Path, system: SystemStructure, models: list[FmuModel],
                experiment: Experiment, connected: set[tuple[int, str]]) -> dict[int, list[Event]]:
    """The events of ``path`` by communication point, checked against the system."""
    path = Path(path)
    display = str(path)
    if path.is_dir():
        raise MasterError(f"{display}: is a folder, not an events file (.toml or .csv)")
    if not path.is_file():
        raise MasterError(f"no such file: {display}")
    raw = _read_toml(path, display) if path.suffix.lower() == ".toml" else _read_csv(path, display)
    names = [c.name for c in system.components]
    events: dict[int, list[Event]] = {}
    for origin, time, key, value in raw:
        where = f"{origin}: '{key}'"
        matches = [n for n in names if key.startswith(n + ".")]
        if not matches:
            raise MasterError(f"{where}: no component '{key.split('.', 1)[0]}'")
        comp = max(matches, key=len)
        i = names.index(comp)
        var = models[i].variables.get(key[len(comp) + 1:])
        if var is None:
            raise MasterError(f"{where}: component '{comp}' has no variable '{key[len(comp) + 1:]}'")
        _check_changeable(var, (i, var.name) in connected, where)
        try:
            typed = parse_value(str(value).lower() if isinstance(value, bool) else str(value), var.type,
                                integer_range(models[i], var))
        except ValueError as e:
            raise MasterError(f"{where}: {e}") from None
        k = _communication_point(time, experiment, origin)
        events.setdefault(k, []).append(Event(k, i, var, typed, origin))
    return events


def _check_changeable(var: ModelVariable, connected: bool, where: str) -> None:
    if var.causality == "parameter":
        if var.variability != "tunable":
            raise MasterError(f"{where}: is not tunable (variability '{var.variability}'): the FMU "
                              "does not allow changing it during the simulation")
        return
    if var.causality == "input":
        if connected:
            raise MasterError(f"{where}: is a connected input (its connection sets it at every step)")
        return
    raise MasterError(f"{where}: causality '{var.causality}': only tunable parameters and "
                      "unconnected inputs can be changed by events")


def _communication_point(time, experiment: Experiment, origin: str) -> int:
    try:
        t = float(time)
    except (TypeError, ValueError):
        raise MasterError(f"{origin}: time {time!r} is not a number") from None
    if not math.isfinite(t):
        raise MasterError(f"{origin}: time {t!r} is not a finite number")
    ratio = (t - experiment.start_time) / experiment.step_size
    k = round(ratio)
    if abs(ratio - k) > 1e-6:
        raise MasterError(f"{origin}: time {t!r} is not a communication point (start "
                          f"{experiment.start_time!r} + k * {experiment.step_size!r})")
    if not 0 <= k < experiment.steps:
        raise MasterError(f"{origin}: time {t!r} is outside the run [{experiment.start_time!r}, "
                          f"{experiment.stop_time!r})")
    return k


def _read_toml(path: Path, display: str):
    doc = read_toml(path, display)
    unknown = set(doc) - {"event"}
    if unknown or not isinstance(doc.get("event", []), list):
        raise MasterError(f"{display}: expected only [[event]] tables (found {', '.join(sorted(unknown)) or 'event'})")
    rows = []
    for n, event in enumerate(doc.get("event", []), 1):
        origin = f"{display}: event {n}"
        if not isinstance(event, dict) or set(event) != {"time", "set"} or not isinstance(event["set"], dict):
            raise MasterError(f"{origin}: expected the keys time and set (a table of "
                              "\"Component.variable\" = value)")
        if isinstance(event["time"], bool) or not isinstance(event["time"], (int, float)):
            raise MasterError(f"{origin}: time {event['time']!r} is not a number")
        rows.extend((origin, event["time"], key, value) for key, value in event["set"].items())
    return rows


def _read_csv(path: Path, display: str):
    try:
        # utf-8-sig: a byte-order mark (a spreadsheet's "CSV UTF-8") is not part of the header
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None or [h.strip() for h in header] != ["time", "variable", "value"]:
                raise MasterError(f"{display}:1: expected the header time,variable,value")
            rows = []
            for line, row in enumerate(reader, 2):
                if not row:
                    continue
                if len(row) != 3:
                    raise MasterError(f"{display}:{line}: expected 3 fields, found {len(row)}")
                rows.append((f"{display}:{line}", row[0].strip(), row[1].strip(), row[2].strip()))
            return rows
    except UnicodeDecodeError as e:
        raise MasterError(f"{display}: not UTF-8 text: {e}") from None
    except OSError as e:  # unreadable (permissions)
        raise MasterError(f"{display}: cannot read: {e.strerror or e}") from None


def apply(execution, events: list[Event]) -> None:
    """Set the values of ``events`` (at their communication point)."""
    for e in events:
        execution.set(e.index, e.variable, e.value, when=f"applying the event of {e.origin}")
