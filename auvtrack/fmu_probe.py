"""Run an FMU (anyone's) through the FMI 2.0 co-simulation calls and report what happens.

Used by ``auvtrack check`` in a child process, because loading a stranger's FMU can crash
the process (and pythonfmu 0.7.0 FMUs can abort it at exit, docs/known-issues.md)::

    python -m auvtrack.fmu_probe FMU [--steps N] [--step-size H]

prints one JSON object per line, one per dynamic check (``simulation``, ``FMU state``,
``reset``), each as soon as it is done: ``{"check", "status" (pass/fail/skip), "detail"}``.
A check that crashes the process leaves no line: the parent reports it.

``Instance`` (one ``fmpy.fmi2.FMU2Slave`` with the statuses and log messages of its calls)
is also what the tests use to drive FMUs.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, field

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from master.callbacks import callbacks_for

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
OK, WARNING, DISCARD, ERROR, FATAL = range(5)


@dataclass
class Call:
    """One FMI call: its status and the messages it logged."""
    function: str
    status: int
    messages: list[tuple[int, str]] = field(default_factory=list)

    def __str__(self) -> str:
        text = "; ".join(m for _, m in self.messages)
        return f"{self.function} returned fmi2{STATUS[self.status]}" + (f": {text}" if text
                                                                          else "")


class Instance:
    """An FMU instance whose calls return their status instead of raising."""

    def __init__(self, unzipped: str, model_description, name: str = "probe",
                 logging_on: bool = True):
        self.md = model_description
        self.vr = {v.name: v.valueReference for v in model_description.modelVariables}
        self.variables = {v.name: v for v in model_description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.callbacks = callbacks_for(self)
        self.fmu = FMU2Slave(guid=model_description.guid, unzipDirectory=unzipped,
                             modelIdentifier=model_description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def add(self, instance_name, status: int, message) -> None:
        """Log sink (``master.callbacks``): keep every message of this instance."""
        self.messages.append((status, message.decode("utf-8", "replace") if message else ""))

    def call(self, function: str, *args) -> Call:
        """``FMU2Slave.<function>(*args)``; the status and new log messages."""
        start = len(self.messages)
        status, self.result = OK, None
        try:
            self.result = getattr(self.fmu, function)(*args)
        except FMICallException as e:
            status = e.status
        return Call(function, status, self.messages[start:])

    def initialize(self, start_time: float = 0.0, values: dict | None = None) -> Call:
        """setupExperiment, start values, enter and exit initialization mode."""
        for call in (self.call("setupExperiment", None, start_time),
                     *(self.set(name, value) for name, value in (values or {}).items()),
                     self.call("enterInitializationMode"),
                     self.call("exitInitializationMode")):
            if call.status > WARNING:
                return call
        return call

    def set(self, name: str, value) -> Call:
        kind = self.variables[name].type
        return self.call(f"set{kind}", [self.vr[name]], [value])

    def get(self, names) -> dict:
        """Current values by name (raises FMICallException on a failed get)."""
        values = {}
        for name in names:
            kind = self.variables[name].type
            values[name] = getattr(self.fmu, f"get{kind}")([self.vr[name]])[0]
        return values

    def free(self) -> None:
        self.fmu.freeInstance()


def open_fmu(path: str):
    """(model description, unzip folder) of an FMU file."""
    return read_model_description(path), extract(path)


def outputs_of(md) -> list[str]:
    return [v.name for v in md.modelVariables if v.causality == "output"]


class ProbeFailure(Exception):
    """The check fails; the message says why."""


def _ok(call: Call, context: str = "") -> Call:
    if call.status > WARNING:
        raise ProbeFailure(f"{context}{call}")
    return call


def _started(unzipped, md) -> tuple[Instance, list[str]]:
    """A new instance after initialization, and the FMU's output names."""
    inst = Instance(unzipped, md)
    _ok(inst.initialize())
    return inst, outputs_of(md)


def run_steps(inst: Instance, outputs: list[str], start: float, h: float, n: int,
              context: str = "") -> list[dict]:
    """n steps from ``start``: the output values after each step."""
    rows = []
    for k in range(n):
        _ok(inst.call("doStep", start + k * h, h), f"{context}step {k + 1}: ")
        rows.append(inst.get(outputs))
    return rows


def _differ(outputs, first: list[dict], again: list[dict]) -> list[str]:
    return [name for name in outputs if any(a[name] != b[name] for a, b in zip(first, again))]


def smoke(unzipped, md, n, h) -> tuple[str, str]:
    """Instantiate, initialize, n steps, terminate, free; all outputs finite."""
    inst, outputs = _started(unzipped, md)
    rows = run_steps(inst, outputs, 0.0, h, n)
    _ok(inst.call("terminate"))
    inst.free()
    bad = sorted({name for row in rows for name, v in row.items()
                  if isinstance(v, float) and not math.isfinite(v)})
    if bad:
        return "fail", f"non-finite outputs: {', '.join(bad)}"
    return "pass", f"{n} steps of {h:g} s, {len(outputs)} outputs, all finite"


def state_round_trip(unzipped, md, n, h) -> tuple[str, str]:
    """get state at t1, n steps, set it back, n steps again -> identical outputs; the same
    through serialize/deserialize (when declared)."""
    cs = md.coSimulation
    if not cs.canGetAndSetFMUstate:
        return "skip", "canGetAndSetFMUstate is not declared"
    inst, outputs = _started(unzipped, md)
    run_steps(inst, outputs, 0.0, h, n)
    t1 = n * h
    saved = _ok(inst.call("getFMUstate")) and inst.result
    first = run_steps(inst, outputs, t1, h, n)
    checks = [("get/set", saved)]
    if cs.canSerializeFMUstate:
        _ok(inst.call("serializeFMUstate", saved))
        _ok(inst.call("deSerializeFMUstate", inst.result))
        checks.append(("serialize/deserialize", inst.result))
    for label, state in checks:
        _ok(inst.call("setFMUstate", state), f"{label}: ")
        diff = _differ(outputs, first, run_steps(inst, outputs, t1, h, n, f"{label}: "))
        if diff:
            return "fail", (f"{label}: after restoring the state of t = {t1:g} s, "
                            f"{', '.join(diff)} differ from the first run")
    inst.call("terminate")
    inst.free()
    return "pass", f"{' and '.join(label for label, _ in checks)} reproduce {n} steps exactly"


def reset(unzipped, md, n, h) -> tuple[str, str]:
    """n steps, fmi2Reset, initialize again, n steps -> identical outputs."""
    inst, outputs = _started(unzipped, md)
    first = run_steps(inst, outputs, 0.0, h, n)
    _ok(inst.call("reset"))
    _ok(inst.initialize(), "after reset: ")
    diff = _differ(outputs, first, run_steps(inst, outputs, 0.0, h, n, "after reset: "))
    inst.call("terminate")
    inst.free()
    if diff:
        return "fail", f"the run after fmi2Reset differs in {', '.join(diff)}"
    return "pass", f"the run after fmi2Reset repeats {n} steps exactly"


CHECKS = {"simulation": smoke, "FMU state": state_round_trip, "reset": reset}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m auvtrack.fmu_probe")
    parser.add_argument("fmu")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--step-size", type=float, default=None)
    args = parser.parse_args(argv)
    md, unzipped = open_fmu(args.fmu)
    h = args.step_size
    if h is None:
        h = (md.defaultExperiment.stepSize if md.defaultExperiment
             and md.defaultExperiment.stepSize else None) or 0.1
    for name, check in CHECKS.items():
        try:
            status, detail = check(unzipped, md, args.steps, float(h))
        except ProbeFailure as e:
            status, detail = "fail", str(e)
        except Exception as e:  # noqa: BLE001 - reported, then the next check
            status, detail = "fail", f"{type(e).__name__}: {e}"
        print(json.dumps({"check": name, "status": status, "detail": detail}), flush=True)


if __name__ == "__main__":
    main()
    sys.stdout.flush()
    os._exit(0)  # skip the C exit handlers (pythonfmu 0.7.0's unload finalizer)
