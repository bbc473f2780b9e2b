"""The Model Exchange checks of ``auvtrack.check.fmu_probe`` (``--interface me``): each runs the FMU
from t = 0 to the default experiment's stop time (``auvtrack.check.fmu_instance.MeExperiment``)
with ``MeRun`` and reads, at every output point, the outputs, the continuous states, the
derivatives and the event indicators:

* ``simulation``: every call OK, every value finite, and the outputs agree with
  ``fmpy.simulate_fmu`` on the same FMU (CVode, same tolerance and output points);
* ``FMU state``: the state got at half time and set again restores those values bit for
  bit, and the run from there repeats exactly (also serialized and deserialized);
* ``reset``: the run after fmi2Reset repeats the first exactly;
* ``two instances``: two instances run in turn, each identical to one alone;
* ``logging off``: a run with loggingOn=false, every call OK.
"""
from __future__ import annotations

import numpy as np

from auvtrack.check.fmu_instance import Probe, ProbeFailure, chatter, differ, ensure_ok
from auvtrack.check.me_run import MeRun

# with fmpy.simulate_fmu, a Real output's max |difference| / max(1, max |value|) is at most
# AGREEMENT times CVode's relative tolerance (the same calls give the same values; more
# than the solver's error is the FMU's doing)
AGREEMENT = 100


def started(p: Probe, name: str, logging_on: bool = True) -> MeRun:
    context = "" if name == "probe" else f"{name}: "
    return MeRun(p, p.started(name, logging_on, context), context)


def against_fmpy(p: Probe, rows: list[dict]) -> str:
    """The outputs against ``fmpy.simulate_fmu`` (CVode, the same tolerance and output
    points): ``ProbeFailure`` when they differ by more than AGREEMENT x rtol (Reals) or at
    all (Integers, Booleans)."""
    from fmpy import simulate_fmu
    kinds = {v.name: v.type for v in p.md.modelVariables}
    names = [n for n in p.outputs if kinds[n] not in ("String", "Binary")]
    if not names:
        return "; no output to compare with fmpy.simulate_fmu"
    options = dict(validate=False, fmi_type="ModelExchange", solver="CVode", start_time=0.0,
                   stop_time=p.me.stop, relative_tolerance=p.me.rtol,
                   output_interval=p.me.interval,
                   output=sorted({array_of(n)[0] for n in names}), record_events=False,
                   debug_logging=True)   # loggingOn=true, as in our run
    try:
        if p.only_once_per_process:   # fmpy's instance in a process of its own
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor
            with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
                ref = pool.submit(simulate_fmu, p.unzipped, **options).result()
        else:
            ref = simulate_fmu(p.unzipped, **options)
    except Exception as e:  # noqa: BLE001 - fmpy's own run of the FMU failed
        raise ProbeFailure(f"fmpy.simulate_fmu of the same FMU failed: {e}",
                           "agreement") from None
    column = {n: reference_column(ref, n) for n in names}
    names = [n for n in names if column[n] is not None]
    close = 1e-9 * p.me.interval
    pairs = [(row, ref[j]) for row in rows
             for j in np.flatnonzero(np.abs(ref["time"] - row["time"]) <= close)[:1]]
    if not pairs:
        return "; no output point in common with fmpy.simulate_fmu"
    worst, problems, limit = 0.0, [], AGREEMENT * p.me.rtol
    for name in names:
        ours = np.array([float(row[name]) for row, _ in pairs])
        theirs = np.array([float(column[name](other)) for _, other in pairs])
        if kinds[name] == "Real":
            deviation = np.abs(ours - theirs).max() / max(1.0, np.abs(theirs).max())
            worst = max(worst, deviation)
            if not deviation <= limit:
                problems.append(f"{name} by {deviation:.3g}")
        elif (ours != theirs).any():
            problems.append(f"{name} at {int((ours != theirs).sum())} point(s)")
    if problems:
        raise ProbeFailure(f"differs from fmpy.simulate_fmu of the same FMU (CVode, rtol "
                           f"{p.me.rtol:g}, {len(pairs)} points; relative to max(1, |value|), "
                           f"at most {limit:g}): {', '.join(problems)}", "agreement")
    return f"; agrees with fmpy.simulate_fmu at {len(pairs)} points (max. deviation {worst:.1g})"


def array_of(name: str) -> tuple[str, tuple[int, ...] | None]:
    """(the variable, the 1-based element indices) of a scalar view name: ``v[2,1]`` ->
    ("v", (2, 1)); a scalar's -> (name, None)."""
    base, bracket, rest = name.partition("[")
    if not bracket or not rest.endswith("]"):
        return name, None
    try:
        return base, tuple(int(i) for i in rest[:-1].split(","))
    except ValueError:
        return name, None


def reference_column(ref, name: str):
    """A function reading ``name`` from a row of fmpy's result (an FMI 3.0 array element
    from the array's field), None when fmpy did not record it."""
    if name in ref.dtype.names:
        return lambda row: row[name]
    base, index = array_of(name)
    if index is None or base not in ref.dtype.names:
        return None
    at = tuple(i - 1 for i in index)
    return lambda row: row[base][at]


def simulation(p: Probe) -> tuple[str, str]:
    """A run, every value finite, terminate, free; the outputs as fmpy.simulate_fmu's."""
    run = started(p, "probe")
    run.advance(p.n)
    p.finish(run.inst)
    counts = f"{run.nx} state(s), {run.nz} event indicator(s), {len(p.outputs)} output(s)"
    return "pass", (f"{run.described()}: every call OK; {counts} finite{run.stopped()}"
                    + against_fmpy(p, run.rows))


def state_round_trip(p: Probe) -> tuple[str, str]:
    """The state got at the middle output point and set again (also serialized) restores
    the values of then bit for bit, and the run from there repeats exactly."""
    if not p.declares("canGetAndSetFMUstate"):
        return "skip", p.no_state()
    run = started(p, "probe")
    run.advance(p.n // 2)
    t1 = run.t
    if run.inst.terminated_at is not None:
        return "skip", f"{run.stopped('')}, before t = {p.me.time(p.n // 2):g} s"
    inst, before, mark = run.inst, run.rows[-1], run.mark()
    saved = ensure_ok(inst.call("getFMUstate")) and inst.result
    run.restart()
    first = run.advance(p.n)
    checks = [("get/set", saved)]
    if p.declares("canSerializeFMUstate"):
        ensure_ok(inst.call("serializeFMUstate", saved))
        ensure_ok(inst.call("deSerializeFMUstate", inst.result))
        checks.append(("serialize/deserialize", inst.result))
    inst.states = [state for _, state in checks]   # freed before the instance is
    for label, state in checks:
        ensure_ok(inst.call("setFMUstate", state), f"{label}: ")
        diff = differ(run.keys, [before], [run.row()])
        if diff:
            return "fail", (f"{label}: after setting the state of t = {t1:g} s, "
                            f"{', '.join(diff)} differ from those of then")
        run.restore(mark)
        diff = differ(run.keys, first, run.advance(p.n))
        if diff:
            return "fail", (f"{label}: the run from the state of t = {t1:g} s differs from "
                            f"the first in {', '.join(diff)}")
    inst.free_states()
    inst.call("terminate")
    return "pass", (f"{' and '.join(label for label, _ in checks)} restore the values of "
                    f"t = {t1:g} s bit for bit, and the run from there repeats {len(first)} "
                    f"output points exactly{run.stopped()}")


def reset(p: Probe) -> tuple[str, str]:
    """A run, fmi2Reset, initialization, a run again: identical (FMI 1.0 Model Exchange
    has no reset)."""
    if p.version == "1.0":
        return "skip", "FMI 1.0 Model Exchange has no reset function"
    first = started(p, "probe")
    first.advance(p.n)
    inst = first.inst
    ensure_ok(inst.call("reset"))
    ensure_ok(inst.initialize(), "after reset: ")
    inst.terminated_at = None
    again = MeRun(p, inst, "after reset: ")
    again.advance(p.n)
    diff = differ(first.keys, first.rows, again.rows)
    inst.call("terminate")
    if diff:
        return "fail", (f"the run after {p.reset_name} differs in {', '.join(diff)}"
                        f"{again.stopped()}")
    return "pass", f"the run after {p.reset_name} repeats {len(first.rows)} output points exactly"


def two_instances(p: Probe) -> tuple[str, str]:
    """One instance alone; then two run in turn, point by point, each identical to it; the
    first freed before the second's last point. Not where the FMU declares
    canBeInstantiatedOnlyOncePerProcess."""
    if p.only_once():
        return p.only_once()
    alone = started(p, "alone")
    alone.advance(p.n)
    p.finish(alone.inst)
    pair = [started(p, name) for name in ("instance1", "instance2")]
    last = p.n - 1
    for k in range(1, last + 1):
        for run in pair:
            run.advance(k)
    for run in pair:
        diff = differ(alone.keys, alone.rows[:last + 1], run.rows)
        if diff:
            return "fail", (f"2 instances run in turn: {run.inst.name} differs from an "
                            f"instance alone in {', '.join(diff)}")
    p.finish(pair[0].inst)
    diff = differ(alone.keys, alone.rows[last + 1:], pair[1].advance(p.n))
    if diff:
        return "fail", ("after freeing instance1, the last point of instance2 differs from "
                        f"an instance alone in {', '.join(diff)}")
    p.finish(pair[1].inst)
    return "pass", (f"2 instances run in turn: each identical to an instance alone over "
                    f"{len(alone.rows)} output points, the last after freeing the first")


def logging_off(p: Probe) -> tuple[str, str]:
    """A run with loggingOn=false: every call OK (other messages than errors: a warning)."""
    run = started(p, "logging_off", logging_on=False)
    run.advance(p.n)
    p.finish(run.inst)
    said = chatter(run.inst)
    if said:
        return "fail", (f"{run.described()} with loggingOn=false, every call OK, but "
                        f"{said}"), "chatter"
    return "pass", f"{run.described()} with loggingOn=false, every call OK"


CHECKS = {"simulation": simulation, "FMU state": state_round_trip, "reset": reset,
          "two instances": two_instances, "logging off": logging_off}
