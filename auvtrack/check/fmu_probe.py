"""Run an FMU (anyone's) through the calls of one interface and report what happens (FMI 2.0's
calls; FMI 1.0 and 3.0 through ``auvtrack.check.other_versions``, the same sequence).

Used by ``auvtrack check`` in a child process, because loading a stranger's FMU can crash
the process, while it runs or when it unloads or exits::

    python -m auvtrack.check.fmu_probe FMU [--interface cs|me] [--steps N] [--step-size H]

prints one JSON object per line: one per dynamic check (``simulation``, ``FMU state``,
``reset``, ``two instances``, ``logging off``) as soon as it is done, ``{"check", "status"
(pass/fail/skip), "detail"}``, ``simulation`` with ``"steps"`` (those taken before the FMU
asked to terminate, else N); then ``{"stage": "unload"}`` right before the FMU's library is
closed (one handle is held from the start, so the library stays loaded between checks) and
``{"stage": "exit"}`` before ``main`` returns and the process exits normally (no
``os._exit``). A crash leaves no line: the parent (``auvtrack.check.compliance``) reports it.

The co-simulation checks (``cs``, the default: N steps of H) are here, the Model Exchange
ones (``me``: to the default experiment's stop time) in ``auvtrack.check.probe_me``.
``Instance`` (``auvtrack.check.fmu_instance``) is also what the tests use to drive FMUs.
"""
from __future__ import annotations

import argparse
import contextlib
import ctypes
import faulthandler
import json
import math
import sys
import tempfile
from pathlib import Path

from fmpy import extract, freeLibrary, read_model_description
from fmpy.fmi1 import FMICallException

from master.errors import MasterError

from auvtrack.check import other_versions, probe_me
from auvtrack.check.fmu_instance import (  # noqa: F401 - Instance & co. are used from here too
    DISCARD, ERROR, OK, STATUS, Instance, InstantiateError, Probe, ProbeFailure, binary_of,
    chatter, default_step, differ, ensure_ok, interface_of, me_experiment, open_fmu, outputs_of)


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
        ensure_ok(call, f"{context}step {k + 1}: ")
        rows.append(inst.get(outputs))
    return rows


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
        return "fail", f"non-finite outputs: {', '.join(bad)}", "non-finite"
    return "pass", (f"{len(rows)} steps of {p.h:g} s, {len(p.outputs)} outputs, all finite"
                    + _stop(inst, rows))


def state_round_trip(p: Probe) -> tuple[str, str]:
    """get state at t1, n steps, set it back, n steps again -> identical outputs; the same
    through serialize/deserialize (when declared)."""
    if not p.declares("canGetAndSetFMUstate"):
        return "skip", p.no_state()
    inst = p.started("probe")
    before = run_steps(inst, p.outputs, 0.0, p.h, p.n)
    t1 = p.n * p.h
    if inst.terminated_at is not None:
        return "skip", f"{_stop(inst, before, '')}, before t = {t1:g} s where the state is taken"
    saved = ensure_ok(inst.call("getFMUstate")) and inst.result
    first = run_steps(inst, p.outputs, t1, p.h, p.n)
    checks = [("get/set", saved)]
    if p.declares("canSerializeFMUstate"):
        ensure_ok(inst.call("serializeFMUstate", saved))
        ensure_ok(inst.call("deSerializeFMUstate", inst.result))
        checks.append(("serialize/deserialize", inst.result))
    inst.states = [state for _, state in checks]   # freed before the instance is
    for label, state in checks:
        ensure_ok(inst.call("setFMUstate", state), f"{label}: ")
        inst.terminated_at = None
        diff = differ(p.outputs, first, run_steps(inst, p.outputs, t1, p.h, p.n,
                                                   f"{label}: "))
        if diff:
            return "fail", (f"{label}: after restoring the state of t = {t1:g} s, "
                            f"{', '.join(diff)} differ from the first run")
    inst.free_states()
    inst.call("terminate")
    return "pass", (f"{' and '.join(label for label, _ in checks)} reproduce {len(first)} "
                    f"steps exactly{_stop(inst, first)}")


def reset(p: Probe) -> tuple[str, str]:
    """n steps, fmi2Reset, initialize again, n steps -> identical outputs (FMI 1.0
    co-simulation: fmiTerminateSlave before fmiResetSlave, as FMI 1.0 CS 3.3 asks)."""
    inst = p.started("probe")
    first = run_steps(inst, p.outputs, 0.0, p.h, p.n)
    p.before_reset(inst)
    ensure_ok(inst.call("reset"))
    ensure_ok(inst.initialize(), "after reset: ")
    inst.terminated_at = None
    again = run_steps(inst, p.outputs, 0.0, p.h, p.n, "after reset: ")
    diff = differ(p.outputs, first, again)
    inst.call("terminate")
    if diff:
        return "fail", (f"the run after {p.reset_name} differs in {', '.join(diff)}"
                        f"{_stop(inst, again)}")
    return "pass", f"the run after {p.reset_name} repeats {len(first)} steps exactly"


def two_instances(p: Probe) -> tuple[str, str]:
    """An instance alone, n + 1 steps; then two instances stepped in turn, n steps: each
    identical to the one alone; the first freed, the second's next step still identical.
    Not where the FMU declares canBeInstantiatedOnlyOncePerProcess."""
    if p.only_once():
        return p.only_once()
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
        diff = differ(p.outputs, reference[:steps], rows[inst.name])
        if diff:
            return "fail", (f"{len(pair)} instances stepped in turn: {inst.name} differs from "
                            f"an instance alone in {', '.join(diff)}")
    p.finish(pair[0])
    tail = reference[steps:]
    if tail:
        diff = differ(p.outputs, tail, run_steps(pair[1], p.outputs, steps * p.h, p.h, 1,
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
    said = chatter(inst)
    if said:
        return "fail", f"{len(rows)} steps with loggingOn=false, every call OK, but {said}", \
            "chatter"
    return "pass", f"{len(rows)} steps with loggingOn=false, every call OK"


CHECKS = {"simulation": smoke, "FMU state": state_round_trip, "reset": reset,
          "two instances": two_instances, "logging off": logging_off}
# the kind of finding (auvtrack.check.rules) a failure of each check is, unless it says
KINDS = {"simulation": "call", "FMU state": "state", "reset": "reset",
         "two instances": "two instances", "logging off": "logging off"}
# the checks of each interface, by the same names
SUITES = {"cs": CHECKS, "me": probe_me.CHECKS}


def emit(item: dict) -> None:
    print(json.dumps(item), flush=True)


def hold_library(unzipped: str, md, interface: str = "cs"):
    """(one handle of the FMU's binary, so it stays loaded from check to check; None and
    why when it does not load: then every check says so)."""
    binary = Path(unzipped, binary_of(md, interface))
    try:
        return ctypes.CDLL(str(binary)), None
    except OSError as e:
        return None, ("the FMU's binary does not load here: "
                      f"{str(e).replace(str(unzipped) + '/', '')}")


def probe_for(unzipped: str, md, args, model=None) -> Probe:
    """Co-simulation: N steps of H; Model Exchange: the points of its experiment."""
    if args.interface == "me":
        experiment = me_experiment(md)
        return Probe(unzipped, md, experiment.points, experiment.interval, "me", model)
    return Probe(unzipped, md, args.steps, args.step_size or default_step(md), model=model)


def ruled_out_by_flags(probe: Probe, name: str) -> str | None:
    """Why the check ``name`` does not run on this FMU whatever happens (its flags), if so."""
    if name == "FMU state" and not probe.declares("canGetAndSetFMUstate"):
        return probe.no_state()
    if name == "two instances" and probe.only_once():
        return probe.only_once()[1]
    return None


def model_of(fmu: str, unzipped: str, md, interface: str):
    """(the master's model of an FMI 1.0 or 3.0 FMU, else None; why it cannot be run, else
    None): FMI 3.0 clocks are not checked."""
    if md.fmiVersion == "2.0":
        return None, None
    try:
        return other_versions.load(fmu, unzipped, interface), None
    except MasterError as e:
        return None, f"not checked: {str(e).split(': ', 1)[-1]}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m auvtrack.check.fmu_probe")
    parser.add_argument("fmu")
    parser.add_argument("--interface", choices=list(SUITES), default="cs")
    parser.add_argument("--steps", type=int, default=10, help="co-simulation only")
    parser.add_argument("--step-size", type=float, default=None)
    parser.add_argument("--work", help="an empty folder to extract the FMU into, which the "
                        "caller removes (default: a temporary folder of this process)")
    parser.add_argument("--only", action="append", choices=list(CHECKS),
                        help="run only this check (repeatable; default: every check)")
    parser.add_argument("--only-once", action="store_true",
                        help="the FMU can be instantiated only once per process: any other "
                        "instance (fmpy.simulate_fmu's) in a process of its own")
    args = parser.parse_args(argv)
    # a crash prints the Python stack, which names the FMI call (auvtrack.check.crash)
    faulthandler.enable()
    with contextlib.ExitStack() as stack:
        folder = args.work or stack.enter_context(
            tempfile.TemporaryDirectory(prefix="auvtrack_probe_"))
        md = read_model_description(args.fmu, validate=False)  # validation: its own check
        unzipped = extract(args.fmu, unzipdir=folder)
        library, unloadable = hold_library(unzipped, md, args.interface)
        model, refused = model_of(args.fmu, unzipped, md, args.interface)
        probe = probe_for(unzipped, md if model is None else model.description, args, model)
        probe.only_once_per_process = args.only_once
        for name, check in SUITES[args.interface].items():
            if args.only and name not in args.only:
                continue
            if refused:
                emit({"check": name, "status": "skip", "detail": refused, "steps": 0})
                continue
            if unloadable:   # unless the FMU's flags rule the check out anyway
                ruled_out = ruled_out_by_flags(probe, name)
                emit({"check": name, "status": "skip", "detail": ruled_out, "steps": 0}
                     if ruled_out else {"check": name, "status": "fail",
                                        "detail": unloadable, "kind": "load", "steps": 0})
                continue
            kind = KINDS[name]
            try:
                status, detail, *said = check(probe)
                kind = said[0] if said else kind
            except ProbeFailure as e:
                status, detail, kind = "fail", str(e), e.kind or kind
            except (InstantiateError, FMICallException) as e:   # a get that failed, too
                status, detail = "fail", str(e)
            except Exception as e:  # noqa: BLE001 - reported, then the next check
                status, detail, kind = "fail", f"{type(e).__name__}: {e}", "internal"
            finally:
                probe.release()
            extra = {"steps": probe.steps_taken} if name == "simulation" else {}
            extra.update({"kind": kind} if status == "fail" else {})
            emit({"check": name, "status": status, "detail": detail, **extra})
        faulthandler.disable()   # the C library's own last words, if any, at unload and exit
        emit({"stage": "unload"})
        if library is not None:
            freeLibrary(library._handle)
    emit({"stage": "exit"})
    return 0


if __name__ == "__main__":
    sys.exit(main())
