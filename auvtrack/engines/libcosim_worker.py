"""The libcosim run itself, in its own process (``python -m auvtrack.engines.libcosim_worker``).

libcosim can abort the process that runs it (an Enumeration connector, a missing step size:
docs/known-issues.md, /work/shared/DESIGN.md), and pythonfmu 0.7.0 FMUs can abort a process
at exit; so the run lives here and the caller (``auvtrack.engines.libcosim``) only reads
what this process reports.

Protocol: the request is one JSON object on stdin (see ``libcosim.simulate_libcosim``).
This process moves its own stdout (libcosim and the FMUs print there) to stderr and writes
its reports, one per line, to the original stdout: ``progress K`` (K steps done), then one
``result {json}`` or ``error {json message}``. Exit status 0 (result), 1 (error), 130
(interrupted); a crash is a signal. The process ends normally (``SystemExit``: Python's
finalization, the C exit handlers, the FMUs' unload-time finalizers), so a crash of an FMU
at exit shows in the exit status (docs/known-issues.md) and the caller reports it.
"""
from __future__ import annotations

import json
import os
import sys
import time

_TYPES = {0: "Real", 1: "Integer", 2: "String", 3: "Boolean"}
_CAUSALITIES = {0: "input", 1: "parameter", 2: "output", 3: "calculatedParameter", 4: "local",
                5: "independent"}
_SETTABLE = ("input", "parameter")


class WorkerError(Exception):
    pass


def _parse(text: str, var_type: str):
    from master.run.parameters import parse_value
    try:
        return parse_value(text, var_type)
    except ValueError as e:
        raise WorkerError(str(e)) from None


def run(request: dict, report) -> dict:
    from libcosimpy import CosimLogging
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    from master.output.recorder import Recorder
    from master.run.wiring import Column

    CosimLogging.log_output_level(CosimLogging.CosimLogLevel[request.get("log_level", "WARNING")])
    began = time.perf_counter()
    h_ns = request["step_ns"]
    try:
        if request["step_given"]:
            ex = CosimExecution.from_ssp_file(request["ssp"], step_size=h_ns)
        else:  # the SSD's own OSP FixedStepAlgorithm: the SSP exactly as it is
            ex = CosimExecution.from_ssp_file(request["ssp"])
    except AssertionError:
        raise WorkerError(f"libcosim cannot load the SSP: {get_last_error_message()}") from None
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)

    variables = {}   # "Comp.var" -> (slave index, reference, type, causality)
    for info in ex.slave_infos():
        comp = info.name.decode()
        for v in ex.slave_variables(info.index):
            variables[f"{comp}.{v.name.decode()}"] = (info.index, v.reference, _TYPES[v.type],
                                                      _CAUSALITIES.get(v.causality, "?"))
    for key, text in request["parameters"]:
        where = f"--param '{key}={text}'"
        if key not in variables:
            raise WorkerError(f"{where}: libcosim knows no variable '{key}'")
        index, ref, var_type, causality = variables[key]
        if causality not in _SETTABLE:
            raise WorkerError(f"{where}: '{key}' cannot be set (causality {causality})")
        value = _parse(text, var_type)
        setter = {"Real": ex.real_initial_value, "Integer": ex.integer_initial_value,
                  "Boolean": ex.boolean_initial_value, "String": ex.string_initial_value}[var_type]
        if not setter(index, ref, value):
            raise WorkerError(f"{where}: libcosim refused it: {get_last_error_message()}")

    missing = [c for c in request["columns"] if c not in variables]
    if missing:
        raise WorkerError(f"libcosim's system has no variable {missing[0]!r} that the SSD "
                          "declares as a connector")
    columns, groups = _plan(request["columns"], variables)
    getters = {"Real": observer.last_real_values, "Integer": observer.last_integer_values,
               "Boolean": observer.last_boolean_values, "String": observer.last_string_values}
    reads = [(getters[t], index, refs, slots) for (index, t), (refs, slots) in groups.items()]
    values = [None] * len(columns)

    def observe() -> None:
        for get, index, refs, slots in reads:
            for slot, v in zip(slots, get(index, refs)):
                values[slot] = v

    steps, every = request["steps"], request["record_every"]
    start_ns = ex.status().current_time
    # the folder's lock is held by the parent process (auvtrack run)
    recorder = Recorder(request["out_dir"], tuple(Column(n, i, t) for i, (n, t) in enumerate(columns)),
                        request["format"], lock=False)
    done = False
    loop_began = time.perf_counter()
    try:
        tick = max(1, steps // 200)
        for k in range(1, steps + 1):
            if not ex.step():
                raise WorkerError(f"libcosim: the step to t={_seconds(start_ns + k * h_ns)!r} "
                                  f"failed: {get_last_error_message()}")
            now = ex.status().current_time
            if k == 1 and now - start_ns != h_ns:
                raise WorkerError(f"libcosim stepped {(now - start_ns) * 1e-9!r} s, not the "
                                  f"{h_ns * 1e-9!r} s asked for")
            if k % every == 0 or k == steps:
                observe()
                recorder.observe(_seconds(now), values)
            if k % tick == 0 or k == steps:
                report(f"progress {k}")
        loop_s = time.perf_counter() - loop_began
        path = recorder.commit()
        done = True
    except (WorkerError, KeyboardInterrupt) as e:
        kept = recorder.keep_incomplete()
        done = True
        if isinstance(e, KeyboardInterrupt) or kept is None:
            raise
        raise WorkerError(f"{e} (results up to t={recorder.last_time!r} kept in {kept})") from None
    finally:
        if not done:
            recorder.discard()
    parameters = {}
    for (index, t), (refs, names) in _parameter_groups(variables).items():
        for name, v in zip(names, getters[t](index, refs)):
            parameters[name] = v.decode() if isinstance(v, bytes) else v
    return {"results_path": str(path), "rows": recorder.rows, "steps": steps,
            "start_time": _seconds(start_ns), "stop_time": _seconds(start_ns + steps * h_ns),
            "step_size": h_ns * 1e-9, "wall_time_s": time.perf_counter() - began,
            "loop_time_s": loop_s, "components": [i.name.decode() for i in ex.slave_infos()],
            "columns": ["time", *(n for n, _ in columns)], "parameters": parameters}


def _seconds(ns: int) -> float:
    """libcosim's clock counts integer nanoseconds."""
    return ns / 1e9


def _plan(names: list[str], variables: dict):
    columns, groups = [], {}
    for slot, name in enumerate(names):
        index, ref, var_type, _ = variables[name]
        columns.append((name, var_type))
        refs, slots = groups.setdefault((index, var_type), ([], []))
        refs.append(ref)
        slots.append(slot)
    return columns, groups


def _parameter_groups(variables: dict) -> dict:
    groups = {}
    for name, (index, ref, var_type, causality) in sorted(variables.items(), key=lambda kv: kv[1][:2]):
        if causality == "parameter":
            refs, names = groups.setdefault((index, var_type), ([], []))
            refs.append(ref)
            names.append(name)
    return groups


def main() -> int:
    from auvtrack import interrupt

    interrupt.install()                 # SIGTERM, SIGHUP: as Ctrl-C, the rows so far kept
    request = json.loads(sys.stdin.read())
    sys.stdout.flush()
    channel = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)                       # libcosim and the FMUs print to fd 1

    def report(line: str) -> None:
        channel.write(line + "\n")

    try:
        result = run(request, report)
    except WorkerError as e:
        report("error " + json.dumps(" ".join(str(e).split())))
        code = 1
    except KeyboardInterrupt:
        code = 130
    else:
        report("result " + json.dumps(result))
        code = 0
    channel.flush()
    return code


if __name__ == "__main__":
    sys.exit(main())
