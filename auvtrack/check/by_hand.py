"""A second, independent way of making the calls of the checks ``FMU state``, ``reset`` and
``two instances``: fmpy's own classes (``FMU1Slave``, ``FMU2Slave``, ``FMU3Slave``,
``FMU1Model``, ``FMU2Model``, ``FMU3Model``) driven by hand, step by step, in a fresh process
that runs nothing else; not the check's ``Instance``, the master's adapters, its callbacks or
CVode. ``auvtrack.check.confirm`` runs it when one of those checks fails::

    python -m auvtrack.check.by_hand FMU --check "FMU state"|reset|"two instances"
        [--interface cs|me] [--steps N] [--step-size H] --work DIR

prints one line ``BY_HAND {"failed": true|false, "detail": ...}`` (fmpy's own logger may
print the FMU's messages before it); a crash prints nothing of the kind (faulthandler names
the call on stderr, ``auvtrack.check.crash``).

Co-simulation: N steps of H, as the check. Model Exchange: forward Euler steps of the
check's output interval (at most ``ME_STEPS``), the event iteration at a time event, a
state event (an event indicator changes sign) or a step event, as FMI 2.0 §3.2.3 allows. The
values compared are every output (Float/Int/Boolean; FMI 3.0 arrays whole) and, for Model
Exchange, the continuous states and derivatives, exactly.
"""
from __future__ import annotations

import argparse
import faulthandler
import json
import math
import os
import sys
from ctypes import c_double

import fmpy
from fmpy.fmi1 import FMICallException, FMU1Model, FMU1Slave
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

from auvtrack.check.fmu_instance import default_step, differ, me_experiment, strict_statuses
from master.fmi.fmi1 import read_statuses

CLASSES = {("1.0", "cs"): FMU1Slave, ("2.0", "cs"): FMU2Slave, ("3.0", "cs"): FMU3Slave,
           ("1.0", "me"): FMU1Model, ("2.0", "me"): FMU2Model, ("3.0", "me"): FMU3Model}
ME_STEPS = 200       # forward Euler steps of a Model Exchange run, at most
EVENT_CALLS = 100    # calls of an event iteration, at most
MARK = "BY_HAND "
# the FMI 3.0 getters of each type (Enumerations are Int64)
GET3 = {"Float64": "getFloat64", "Float32": "getFloat32", "Int8": "getInt8",
        "UInt8": "getUInt8", "Int16": "getInt16", "UInt16": "getUInt16", "Int32": "getInt32",
        "UInt32": "getUInt32", "Int64": "getInt64", "UInt64": "getUInt64",
        "Enumeration": "getInt64", "Boolean": "getBoolean"}
GET = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger",
       "Boolean": "getBoolean"}


class Stopped(Exception):
    """The FMU asked to terminate (not a failure: the runs compared end there)."""


def class_name(version: str, interface: str) -> str:
    return CLASSES[version, interface].__name__


def _count(variable) -> int | None:
    """Values of an FMI 3.0 variable (1 for a scalar, None: an array of variable size)."""
    n = 1
    for d in getattr(variable, "dimensions", None) or []:
        if d.start is None:
            return None
        n *= int(d.start)
    return n


class ByHand:
    """One instance, instantiated and initialized, driven with fmpy's class of its version
    and interface."""

    def __init__(self, unzipped: str, md, interface: str, name: str):
        self.md, self.version, self.interface = md, md.fmiVersion, interface
        element = md.coSimulation if interface == "cs" else md.modelExchange
        self.fmu = CLASSES[self.version, interface](
            guid=md.guid, unzipDirectory=unzipped, modelIdentifier=element.modelIdentifier,
            instanceName=name)
        self.outputs = [v for v in md.modelVariables if v.causality == "output"
                        and v.type in (GET3 if self.version == "3.0" else GET)
                        and _count(v) is not None]
        self.t, self.next_event, self.z = 0.0, math.inf, None
        self.stopped = False   # the FMU asked to terminate
        if self.version == "1.0" and interface == "cs":
            # fmpy 0.3.32 declares fmi1DoStep & co. as returning a string: a status other
            # than fmiOK would be read as a pointer (a crash); read them as int
            read_statuses(self.fmu)
        # a returned value that is no status of the version fails the call (fmpy lets
        # negative values pass as OK)
        strict_statuses(self.fmu, self.version)
        self.fmu.instantiate(loggingOn=True)
        self.initialize()

    # ---- life cycle -------------------------------------------------------------------

    def initialize(self) -> None:
        f, self.t = self.fmu, 0.0
        if self.version == "1.0" and self.interface == "cs":
            f.initialize(tStart=0.0)
        elif self.version == "1.0":
            f.setTime(0.0)
            self._events(f.initialize())
        elif self.version == "2.0":
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            f.exitInitializationMode()
        else:
            f.enterInitializationMode(startTime=0.0)
            f.exitInitializationMode()
        if self.interface == "me" and self.version != "1.0":
            self._events()
            f.enterContinuousTimeMode()
        if self.interface == "me":
            self.nx, self.nz = self._sizes()
            self.z = self._indicators()

    def reset(self) -> None:
        """Reset, then initialize again (FMI 1.0 co-simulation: terminated first)."""
        if self.version == "1.0":
            self.fmu.terminate()
        self.fmu.reset()
        self.initialize()

    def end(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()

    # ---- FMU state --------------------------------------------------------------------

    def get_state(self):
        return self.fmu.getFMUstate() if self.version == "2.0" else self.fmu.getFMUState()

    def set_state(self, state, t: float, next_event: float) -> None:
        if self.version == "2.0":
            self.fmu.setFMUstate(state)
        else:
            self.fmu.setFMUState(state)
        self.t, self.next_event, self.stopped = t, next_event, False
        if self.interface == "me":
            self.z = self._indicators()

    def free_state(self, state) -> None:
        if self.version == "2.0":
            self.fmu.freeFMUstate(state)
        else:
            self.fmu.freeFMUState(state)

    def round_trip(self, state):
        """The state serialized and deserialized (a new state)."""
        if self.version == "2.0":
            return self.fmu.deSerializeFMUstate(self.fmu.serializeFMUstate(state))
        return self.fmu.deserializeFMUState(self.fmu.serializeFMUState(state))

    # ---- values -----------------------------------------------------------------------

    def values(self) -> dict:
        row = {}
        for v in self.outputs:
            if self.version == "3.0":
                got = getattr(self.fmu, GET3[v.type])([v.valueReference], _count(v))
            else:
                got = getattr(self.fmu, GET[v.type])([v.valueReference])
            row[v.name] = list(got)
        if self.interface == "me":
            row["continuous states"] = self._read("getContinuousStates", self.nx)
            row["derivatives"] = self._read(self._derivatives, self.nx)
        return row

    # ---- stepping ---------------------------------------------------------------------

    def step(self, h: float) -> None:
        """One communication step (co-simulation) or forward Euler step (Model Exchange) of
        h; ``Stopped`` when the FMU asks to terminate."""
        if self.interface == "cs":
            self._do_step(h)
        else:
            self._euler(h)

    def _do_step(self, h: float) -> None:
        if self.version == "3.0":
            _, terminate, _, _ = self.fmu.doStep(self.t, h)
            if terminate:
                raise Stopped
        else:
            try:
                self.fmu.doStep(self.t, h)
            except FMICallException as e:
                if e.status == 2 and self._terminated():   # fmi2Discard, fmi2Terminated
                    raise Stopped from None
                raise
        self.t += h

    def _terminated(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated) (FMI 1.0 has no such status)."""
        if self.version == "1.0":
            return False
        try:
            return bool(self.fmu.getBooleanStatus(3))
        except FMICallException:
            return False

    @property
    def _derivatives(self) -> str:
        return "getContinuousStateDerivatives" if self.version == "3.0" else "getDerivatives"

    def _euler(self, h: float) -> None:
        h = min(h, self.next_event - self.t) if self.next_event > self.t else h
        x = self._read("getContinuousStates", self.nx)
        dx = self._read(self._derivatives, self.nx)
        self.t += h
        self.fmu.setTime(self.t)
        if self.nx:
            new = (c_double * self.nx)(*[a + h * b for a, b in zip(x, dx)])
            self.fmu.setContinuousStates(new, self.nx)
        done = self.fmu.completedIntegratorStep()
        step_event, terminate = (done, False) if self.version == "1.0" else done[:2]
        if terminate:
            raise Stopped
        z = self._indicators()
        state_event = any((a > 0) != (b > 0) for a, b in zip(self.z, z))
        self.z = z
        if state_event or step_event or self.t >= self.next_event - 1e-12:
            if self.version != "1.0":
                self.fmu.enterEventMode()
                self._events()
                self.fmu.enterContinuousTimeMode()
            else:
                self._events(None)
            self.z = self._indicators()

    def _events(self, info=None) -> None:
        """The event iteration: the next time event (``Stopped`` when asked to terminate)."""
        for _ in range(EVENT_CALLS):
            if self.version == "1.0":   # fmiInitialize's event info first, then fmiEventUpdate
                done, _, _, terminate, defined, next_time = info or self.fmu.eventUpdate()
                info = None
            else:
                update = (self.fmu.newDiscreteStates() if self.version == "2.0"
                          else self.fmu.updateDiscreteStates())
                needed, terminate, _, _, defined, next_time = update
                done = not needed
            if terminate:
                raise Stopped
            if done:
                self.next_event = next_time if defined else math.inf
                return
        raise RuntimeError(f"the event iteration does not end within {EVENT_CALLS} calls")

    def _sizes(self) -> tuple[int, int]:
        if self.version == "3.0":
            return (self.fmu.getNumberOfContinuousStates(),
                    self.fmu.getNumberOfEventIndicators())
        return self.md.numberOfContinuousStates, self.md.numberOfEventIndicators

    def _read(self, function: str, n: int) -> list:
        if n == 0:
            return []
        values = (c_double * n)()
        getattr(self.fmu, function)(values, n)
        return list(values)

    def _indicators(self) -> list:
        return self._read("getEventIndicators", self.nz)


def run(inst: ByHand, h: float, n: int) -> list[dict]:
    """Up to n steps: the values after each (fewer when the FMU asks to terminate: then
    ``inst.stopped``, and no further step until its state is set)."""
    rows = []
    for _ in range(n):
        if inst.stopped:
            break
        try:
            inst.step(h)
        except Stopped:
            inst.stopped = True
            break
        rows.append(inst.values())
    return rows


def differs(first: list[dict], again: list[dict]) -> str | None:
    if len(first) != len(again):
        return f"the number of steps ({len(first)}, then {len(again)})"
    return ", ".join(differ(list(first[0]) if first else [], first, again)) or None


def state(open_, h: float, n: int) -> tuple[bool, str]:
    """n steps, get the state, n steps, set it, n steps: identical; also serialized (Model
    Exchange, as the check: the state of the middle, n/2 steps, then n/2 steps)."""
    inst = open_("by_hand")
    n = n // 2 if inst.interface == "me" else n
    run(inst, h, n)
    if inst.stopped:
        inst.fmu.freeInstance()
        return False, f"the FMU asked to terminate at t = {inst.t:g} s, before the state " \
            "was to be got (the check skips that case)"
    t1, next_event, now = inst.t, inst.next_event, inst.values()
    saved = inst.get_state()
    first = run(inst, h, n)
    states = [("get/set", saved)]
    if getattr(inst.md.coSimulation if inst.interface == "cs" else inst.md.modelExchange,
               "canSerializeFMUstate", False):
        states.append(("serialize/deserialize", inst.round_trip(saved)))
    for label, each in states:
        inst.set_state(each, t1, next_event)
        diff = differ(list(now), [now], [inst.values()]) if inst.interface == "me" else []
        if diff:
            return True, f"{label}: right after setting the state of t = {t1:g} s, " \
                f"{', '.join(diff)} differ from those of then"
        diff = differs(first, run(inst, h, n))
        if diff:
            return True, f"{label}: after restoring the state of t = {t1:g} s, {diff} differ"
    for _, each in states:
        inst.free_state(each)
    inst.end()
    return False, f"get/set{' and serialize/deserialize' if len(states) > 1 else ''} " \
        f"reproduce {len(first)} steps exactly"


def reset(open_, h: float, n: int) -> tuple[bool, str]:
    """n steps, reset (and initialize), n steps: identical."""
    inst = open_("by_hand")
    first = run(inst, h, n)
    inst.reset()
    inst.stopped = False
    diff = differs(first, run(inst, h, n))
    inst.end()
    if diff:
        return True, f"the run after reset differs in {diff}"
    return False, f"the run after reset repeats {len(first)} steps exactly"


def two_instances(open_, h: float, n: int) -> tuple[bool, str]:
    """An instance alone, n steps; two stepped in turn: each identical to it."""
    alone = open_("alone")
    reference = run(alone, h, n)
    alone.end()
    pair = [open_("instance1"), open_("instance2")]
    rows = {0: [], 1: []}
    for _ in range(len(reference)):
        for i, inst in enumerate(pair):
            rows[i] += run(inst, h, 1)
    for i, inst in enumerate(pair):
        diff = differs(reference, rows[i])
        if diff:
            return True, f"2 instances stepped in turn: instance{i + 1} differs from an " \
                f"instance alone in {diff}"
    for inst in pair:
        inst.end()
    return False, f"2 instances stepped in turn: each identical to one alone over " \
        f"{len(reference)} steps"


CHECKS = {"FMU state": state, "reset": reset, "two instances": two_instances}


def verdict(fmu: str, check: str, interface: str, steps: int, step_size: float | None,
            work: str) -> tuple[bool, str]:
    """(whether ``check`` fails the by-hand way, what it saw), the FMU extracted into
    ``work`` (an empty folder the caller removes)."""
    md = fmpy.read_model_description(fmu, validate=False)
    unzipped = fmpy.extract(fmu, unzipdir=os.path.abspath(work))
    if interface == "me":
        experiment = me_experiment(md)
        h, n = experiment.interval, min(ME_STEPS, experiment.points)
    else:
        h, n = step_size or default_step(md), steps
    try:
        return CHECKS[check](lambda name: ByHand(unzipped, md, interface, name), h, n)
    except Exception as e:  # noqa: BLE001 - a failed call is a finding too
        return True, f"{type(e).__name__}: {e}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m auvtrack.check.by_hand")
    parser.add_argument("fmu")
    parser.add_argument("--check", choices=list(CHECKS), required=True)
    parser.add_argument("--interface", choices=["cs", "me"], default="cs")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--step-size", type=float, default=None)
    parser.add_argument("--work", required=True, help="an empty folder to extract the FMU "
                        "into, which the caller removes")
    args = parser.parse_args(argv)
    faulthandler.enable()
    failed, detail = verdict(args.fmu, args.check, args.interface, args.steps,
                             args.step_size, args.work)
    print(MARK + json.dumps({"failed": failed, "detail": detail}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
