"""Run an FMU (anyone's) through the FMI 2.0 co-simulation calls and report what happens.

Used by ``auvtrack check`` in a child process, because loading a stranger's FMU can crash
the process, while it runs or when it unloads or exits::

    python -m auvtrack.fmu_probe FMU [--steps N] [--step-size H]

prints one JSON object per line: one per dynamic check (``simulation``, ``FMU state``,
``reset``, ``two instances``, ``logging off``) as soon as it is done, ``{"check", "status"
(pass/fail/skip), "detail"}``, ``simulation`` with ``"steps"`` (those taken before the FMU
asked to terminate, else N); then ``{"stage": "unload"}`` right before the FMU's library is
closed (one handle is held from the start, so the library stays loaded between checks) and
``{"stage": "exit"}`` before ``main`` returns and the process exits normally (no
``os._exit``). A crash leaves no line: the parent (``auvtrack.compliance``) reports it.

``Instance`` (one ``fmpy.fmi2.FMU2Slave`` with the statuses and log messages of its calls)
is also what the tests use to drive FMUs.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import math
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract, freeLibrary, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Terminated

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


class InstantiateError(Exception):
    """fmi2Instantiate returned NULL; the message holds what the FMU logged."""


def value_type(variable) -> str:
    """The FMI 2.0 get/set function family of a variable: Enumerations are Integers."""
    return "Integer" if variable.type == "Enumeration" else variable.type


class Instance:
    """An FMU instance whose calls return their status instead of raising."""

    def __init__(self, unzipped: str, model_description, name: str = "probe",
                 logging_on: bool = True):
        self.md = model_description
        self.name = name
        self.vr = {v.name: v.valueReference for v in model_description.modelVariables}
        self.variables = {v.name: v for v in model_description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.fatal = self.freed = False
        self.terminated_at: float | None = None  # when the FMU asked to terminate
        self.callbacks = callbacks_for(self)
        self.fmu = FMU2Slave(guid=model_description.guid, unzipDirectory=unzipped,
                             modelIdentifier=model_description.coSimulation.modelIdentifier,
                             instanceName=name)
        try:
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        except Exception:
            self.fmu.freeLibrary()
            logged = "; ".join(m for _, m in self.messages)
            raise InstantiateError(f"fmi2Instantiate (loggingOn={str(logging_on).lower()}) "
                                   "returned NULL" + (f": {logged}" if logged else "")) from None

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
        self.fatal |= status == FATAL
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
        kind = value_type(self.variables[name])
        return self.call(f"set{kind}", [self.vr[name]], [value])

    def get(self, names) -> dict:
        """Current values by name (raises FMICallException on a failed get)."""
        values = {}
        for name in names:
            kind = value_type(self.variables[name])
            values[name] = getattr(self.fmu, f"get{kind}")([self.vr[name]])[0]
        return values

    def asks_to_terminate(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated): after an fmi2Discard of fmi2DoStep, the FMU
        asks the master to end the simulation."""
        try:
            return self.fmu.getBooleanStatus(fmi2Terminated)
        except FMICallException:
            return False

    def free(self) -> None:
        """fmi2FreeInstance (fmpy also closes its handle of the library)."""
        self.freed = True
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


def default_step(md) -> float:
    """The default experiment's step size, 0.1 s without one."""
    experiment = md.defaultExperiment
    return float(experiment.stepSize) if experiment and experiment.stepSize else 0.1


class Probe:
    """One FMU under test: its folder, model description, steps and step size. Every
    instance a check creates is freed when the check ends (after fmi2Fatal none is: FMI 2.0
    allows no further call)."""

    def __init__(self, unzipped: str, md, steps: int, h: float):
        self.unzipped, self.md, self.n, self.h = unzipped, md, steps, h
        self.outputs = outputs_of(md)
        self.live: list[Instance] = []
        self.steps_taken: int | None = None  # by the simulation check

    def started(self, name: str, logging_on: bool = True, context: str = "") -> Instance:
        """A new instance after initialization."""
        inst = Instance(self.unzipped, self.md, name, logging_on)
        self.live.append(inst)
        _ok(inst.initialize(), context)
        return inst

    def finish(self, inst: Instance) -> None:
        """fmi2Terminate (it must succeed), fmi2FreeInstance."""
        _ok(inst.call("terminate"))
        inst.free()

    def release(self) -> None:
        for inst in self.live:
            if not (inst.freed or inst.fatal):
                inst.free()
        self.live = []


def run_steps(inst: Instance, outputs: list[str], start: float, h: float, n: int,
              context: str = "") -> list[dict]:
    """n steps from ``start``: the output values after each step. A step that returns
    fmi2Discard with fmi2Terminated set ends the run early (``inst.terminated_at``)."""
    rows = []
    for k in range(n):
        call = inst.call("doStep", start + k * h, h)
        if call.status == DISCARD and inst.asks_to_terminate():
            inst.terminated_at = start + k * h
            break
        _ok(call, f"{context}step {k + 1}: ")
        rows.append(inst.get(outputs))
    return rows


def _differ(outputs, first: list[dict], again: list[dict]) -> list[str]:
    if len(first) != len(again):
        return [f"the number of steps ({len(first)}, then {len(again)})"]
    return [name for name in outputs if any(a[name] != b[name] for a, b in zip(first, again))]


def _stop(inst: Instance, rows: list[dict], prefix: str = "; ") -> str:
    """Where the FMU asked to terminate, if it did, after ``rows``."""
    if inst.terminated_at is None:
        return ""
    return (f"{prefix}the FMU asked to terminate in step {len(rows) + 1} (from t = "
            f"{inst.terminated_at:g} s: fmi2Discard, fmi2Terminated)")


def smoke(p: Probe) -> tuple[str, str]:
    """Instantiate, initialize, n steps, terminate, free; all outputs finite."""
    inst = p.started("probe")
    rows = run_steps(inst, p.outputs, 0.0, p.h, p.n)
    p.steps_taken = len(rows)
    p.finish(inst)
    bad = sorted({name for row in rows for name, v in row.items()
                  if isinstance(v, float) and not math.isfinite(v)})
    if bad:
        return "fail", f"non-finite outputs: {', '.join(bad)}"
    return "pass", (f"{len(rows)} steps of {p.h:g} s, {len(p.outputs)} outputs, all finite"
                    + _stop(inst, rows))


def state_round_trip(p: Probe) -> tuple[str, str]:
    """get state at t1, n steps, set it back, n steps again -> identical outputs; the same
    through serialize/deserialize (when declared)."""
    cs = p.md.coSimulation
    if not cs.canGetAndSetFMUstate:
        return "skip", "canGetAndSetFMUstate is not declared"
    inst = p.started("probe")
    before = run_steps(inst, p.outputs, 0.0, p.h, p.n)
    t1 = p.n * p.h
    if inst.terminated_at is not None:
        return "skip", f"{_stop(inst, before, '')}, before t = {t1:g} s where the state is taken"
    saved = _ok(inst.call("getFMUstate")) and inst.result
    first = run_steps(inst, p.outputs, t1, p.h, p.n)
    checks = [("get/set", saved)]
    if cs.canSerializeFMUstate:
        _ok(inst.call("serializeFMUstate", saved))
        _ok(inst.call("deSerializeFMUstate", inst.result))
        checks.append(("serialize/deserialize", inst.result))
    for label, state in checks:
        _ok(inst.call("setFMUstate", state), f"{label}: ")
        inst.terminated_at = None
        diff = _differ(p.outputs, first, run_steps(inst, p.outputs, t1, p.h, p.n,
                                                   f"{label}: "))
        if diff:
            return "fail", (f"{label}: after restoring the state of t = {t1:g} s, "
                            f"{', '.join(diff)} differ from the first run")
    inst.call("terminate")
    return "pass", (f"{' and '.join(label for label, _ in checks)} reproduce {len(first)} "
                    f"steps exactly{_stop(inst, first)}")


def reset(p: Probe) -> tuple[str, str]:
    """n steps, fmi2Reset, initialize again, n steps -> identical outputs."""
    inst = p.started("probe")
    first = run_steps(inst, p.outputs, 0.0, p.h, p.n)
    _ok(inst.call("reset"))
    _ok(inst.initialize(), "after reset: ")
    inst.terminated_at = None
    again = run_steps(inst, p.outputs, 0.0, p.h, p.n, "after reset: ")
    diff = _differ(p.outputs, first, again)
    inst.call("terminate")
    if diff:
        return "fail", f"the run after fmi2Reset differs in {', '.join(diff)}{_stop(inst, again)}"
    return "pass", f"the run after fmi2Reset repeats {len(first)} steps exactly"


def two_instances(p: Probe) -> tuple[str, str]:
    """An instance alone, n + 1 steps; then two instances stepped in turn, n steps: each
    identical to the one alone; the first freed, the second's next step still identical."""
    alone = p.started("alone")
    reference = run_steps(alone, p.outputs, 0.0, p.h, p.n + 1)
    p.finish(alone)
    pair = [p.started(name, context=f"{name}: ") for name in ("instance1", "instance2")]
    steps = min(p.n, len(reference))
    rows = {inst.name: [] for inst in pair}
    for k in range(steps):
        for inst in pair:
            rows[inst.name] += run_steps(inst, p.outputs, k * p.h, p.h, 1, f"{inst.name}: ")
    for inst in pair:
        diff = _differ(p.outputs, reference[:steps], rows[inst.name])
        if diff:
            return "fail", (f"{len(pair)} instances stepped in turn: {inst.name} differs from "
                            f"an instance alone in {', '.join(diff)}")
    p.finish(pair[0])
    tail = reference[steps:]
    if tail:
        diff = _differ(p.outputs, tail, run_steps(pair[1], p.outputs, steps * p.h, p.h, 1,
                                                  "instance2: "))
        if diff:
            return "fail", ("after freeing instance1, the next step of instance2 differs from "
                            f"an instance alone in {', '.join(diff)}")
    p.finish(pair[1])
    return "pass", (f"2 instances stepped in turn: each identical to an instance alone over "
                    f"{steps} steps" + (", and the second one's next step after freeing the "
                                        "first" if tail else ""))


def logging_off(p: Probe) -> tuple[str, str]:
    """Instantiate with loggingOn=false, initialize, n steps, terminate: every call OK. A
    message other than an error logged meanwhile is a warning in the detail."""
    inst = p.started("logging_off", logging_on=False)
    rows = run_steps(inst, p.outputs, 0.0, p.h, p.n)
    p.finish(inst)
    detail = f"{len(rows)} steps with loggingOn=false, every call OK"
    chatter = [(status, m) for status, m in inst.messages if status < ERROR]
    if chatter:
        status, text = chatter[0]
        detail += (f"; warning: {len(chatter)} message(s) other than errors logged with "
                   f"logging off, e.g. fmi2{STATUS[status]} '{text}'")
    return "pass", detail


CHECKS = {"simulation": smoke, "FMU state": state_round_trip, "reset": reset,
          "two instances": two_instances, "logging off": logging_off}


def emit(item: dict) -> None:
    print(json.dumps(item), flush=True)


def hold_library(unzipped: str, md):
    """One handle of the FMU's binary, so it stays loaded from check to check (None when it
    does not load: the checks say why)."""
    binary = Path(unzipped, "binaries", "linux64", md.coSimulation.modelIdentifier + ".so")
    try:
        return ctypes.CDLL(str(binary))
    except OSError:
        return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m auvtrack.fmu_probe")
    parser.add_argument("fmu")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--step-size", type=float, default=None)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="auvtrack_probe_") as folder:
        md = read_model_description(args.fmu, validate=False)  # validation: its own check
        unzipped = extract(args.fmu, unzipdir=folder)
        library = hold_library(unzipped, md)
        probe = Probe(unzipped, md, args.steps, args.step_size or default_step(md))
        for name, check in CHECKS.items():
            try:
                status, detail = check(probe)
            except (ProbeFailure, InstantiateError) as e:
                status, detail = "fail", str(e)
            except Exception as e:  # noqa: BLE001 - reported, then the next check
                status, detail = "fail", f"{type(e).__name__}: {e}"
            finally:
                probe.release()
            extra = {"steps": probe.steps_taken} if check is smoke else {}
            emit({"check": name, "status": status, "detail": detail, **extra})
        emit({"stage": "unload"})
        if library is not None:
            freeLibrary(library._handle)
    emit({"stage": "exit"})
    return 0


if __name__ == "__main__":
    sys.exit(main())
