"""The checks of ``auvtrack check`` that run the FMU in processes of their own, through one
interface (``cs`` or ``me``): the dynamic checks and ``exit`` in the child process
``python -m auvtrack.check.fmu_probe`` (a stranger's FMU can crash the process that loads it), and
``C host``: one instance in the C host (``auvtrack.check.c_host``), empty environment, to the end
of ``main``. Each result's name ends with ``suffix`` (" (ME)" and so on).
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from auvtrack.check import c_host, child, crash
from auvtrack.check.child import signal_name
from auvtrack.check.confirm import confirmed
from auvtrack.check.fmu_instance import STATUS, STATUSES, VERSION_OF_PREFIX, me_experiment
from auvtrack.check.fmu_probe import CHECKS
from auvtrack.check.other_versions import PREFIX
from auvtrack.check.report import FAIL, PASS, SKIP, Result, finding
from auvtrack.check.rules import severity_of

DYNAMIC = tuple(CHECKS)  # reported by the child process, in this order
EXIT = "exit"
C_HOST = "C host"


def _tail(text: str, default: str = "no output") -> str:
    return (text.strip().splitlines() or [default])[-1]


def _exit_result(code: int | None, stage: str | None, stderr: str, timeout: float,
                 name: str = EXIT, version: str | None = None) -> Result:
    """``exit``: the child process, all checks reported, closed the library and exited."""
    if code == 0 and stage == "exit":
        return Result(name, PASS, "the check process closed the FMU's library (dlclose) and "
                      "exited normally")
    severity, rule = severity_of("exit", version)
    where = {"unload": "when the FMU's library was closed (dlclose)",
             "exit": "at exit"}.get(stage or "", "after the checks")
    if code is None:
        return finding(name, f"the check process hangs {where} (no end within {timeout:g} s)",
                       severity, rule)
    if code < 0:
        said = f": {_tail(stderr)}" if stderr.strip() else ""
        return finding(name, f"the FMU crashed the process {where} ({signal_name(code)})"
                       f"{said}", severity, rule)
    return finding(name, f"the check process ended {where} with status {code}: "
                   f"{_tail(stderr)}", severity, rule)


def _probe_child(path: Path, steps: int, timeout: float, interface: str,
                 only: str | None = None, only_once: bool = False):
    """One check process (``only``: running that check alone): (its items, the last stage
    it reported, its exit status or None after a timeout, its stderr)."""
    # the FMU is extracted into a folder of this process's: removed whatever ends the child
    # (a crash, the timeout, or this command interrupted: its process group is killed)
    with tempfile.TemporaryDirectory(prefix="auvtrack_probe_") as work:
        cmd = [sys.executable, "-m", "auvtrack.check.fmu_probe", str(path), "--steps",
               str(steps), "--interface", interface, "--work", work]
        cmd += ["--only", only] if only else []
        cmd += ["--only-once"] if only_once else []
        stdout, stderr, code = child.run(cmd, timeout)
    items, stage = [], None
    for line in stdout.splitlines():
        try:
            item = json.loads(line)
            if "stage" in item:
                stage = item["stage"]
            elif {"check", "status", "detail"} <= set(item):
                items.append(item)
        except (ValueError, TypeError):
            continue  # the FMU printed something itself
    return items, stage, code, stderr


def run_probe(path: Path, steps: int, timeout: float, interface: str = "cs",
              suffix: str = "", version: str | None = None, only_once: bool = False,
              confirm: bool = True) -> tuple[list[Result], int | None]:
    """The dynamic checks and ``exit``, in a child process (with ``only_once``, the FMU
    declaring canBeInstantiatedOnlyOncePerProcess: one process per check); a crash or a
    hang fails the check it hit. A failed ``FMU state``, ``reset`` or ``two instances`` is
    confirmed (``auvtrack.check.confirm``). Also the steps the co-simulation took (fewer
    when the FMU asked to terminate)."""
    results, taken = [], None
    if only_once:
        runs = [_probe_child(path, steps, timeout, interface, name, True) for name in DYNAMIC]
        for name, (items, _, code, stderr) in zip(DYNAMIC, runs):
            mine = [item for item in items if item["check"] == name][:1]
            results += ([_result(mine[0], suffix, version)] if mine else
                        _unfinished(DYNAMIC.index(name), code, stderr, timeout, suffix,
                                    version)[:1])
            taken = mine[0].get("steps", taken) if mine else taken
        done = [(code, stage, stderr) for items, stage, code, stderr in runs if items]
    else:
        items, stage, code, stderr = _probe_child(path, steps, timeout, interface)
        results = [_result(item, suffix, version) for item in items]
        taken = next((item["steps"] for item in items if "steps" in item), None)
        if len(results) < len(DYNAMIC):   # the process ended during a check
            results += _unfinished(len(results), code, stderr, timeout, suffix, version)
        done = [(code, stage, stderr)]
    if len(results) == len(DYNAMIC) and not done:
        results.append(Result(EXIT + suffix, SKIP, "not run: every check process crashed"))
    elif len(results) == len(DYNAMIC):
        code, stage, stderr = next((d for d in done if not (d[0] == 0 and d[1] == "exit")),
                                   done[0])
        results.append(_exit_result(code, stage, stderr, timeout, EXIT + suffix, version))
    if confirm:
        results = [confirmed(r, path, r.name[:len(r.name) - len(suffix)], interface, steps,
                             timeout, version or "2.0") for r in results]
    return results, taken


def _result(item: dict, suffix: str, version: str | None) -> Result:
    """A check's result from the child's line, with the severity and rule of its kind."""
    result = Result(item["check"] + suffix, item["status"], item["detail"])
    if result.status == FAIL:
        severity, rule = severity_of(item.get("kind") or "call", version)
        result = finding(result.name, result.detail, severity, rule)
    return result


def _unfinished(reported: int, code: int | None, stderr: str, timeout: float, suffix: str,
                version: str | None) -> list[Result]:
    """The check the process ended in (a crash names the FMI call; a hang or a crash is an
    error: every FMI function returns a status) and those not run (skipped)."""
    if code is None:
        why = f"no answer within {timeout:g} s (the FMU hangs?)"
    elif code < 0:
        why = f"the FMU crashed the process ({signal_name(code)}){crash.where(stderr, version)}"
    else:
        why = f"the check process ended with status {code}: {_tail(stderr)}"
    names = [*DYNAMIC[reported:], EXIT]
    later = f"not run: the check process ended during '{names[0]}{suffix}'"
    return [finding(names[0] + suffix, why, *severity_of("crash", version)),
            *(Result(name + suffix, SKIP, later) for name in names[1:])]


# the C host's last calls, by FMI version and interface
ENDS = {("1.0", "cs"): ("fmiTerminateSlave", "fmiFreeSlaveInstance"),
        ("1.0", "me"): ("fmiTerminate", "fmiFreeModelInstance")}


def _ends(version: str, interface: str) -> str:
    """'fmi2Terminate, fmi2FreeInstance' and the like of the version."""
    prefix = PREFIX[version]
    return ", ".join(ENDS.get((version, interface),
                              (f"{prefix}Terminate", f"{prefix}FreeInstance")))


def _host_failure(proc: subprocess.CompletedProcess, prefix: str = "fmi2",
                  ends: str = "fmi2Terminate, fmi2FreeInstance") -> str:
    """Why the C host failed, from its exit status, its FAIL line and its stderr (log lines
    are "[instance] ...", anything else is the C library's or the FMU's own)."""
    lines = proc.stdout.splitlines()
    err = proc.stderr.strip().splitlines()
    if proc.returncode < 0:
        where = (f"after the steps (in {ends}, dlclose or at exit)"
                 if any(" t=" in line for line in lines) else "during the run")
        said = next((f": {line}" for line in reversed(err) if not line.startswith("[")), "")
        return f"the FMU crashed the C host {where} ({signal_name(proc.returncode)}){said}"
    failed = next((line.split()[1:] for line in lines if line.startswith("FAIL ")), None)
    if proc.returncode == 2 and failed:
        logged = f"; it logged: {err[-1]}" if err else ""
        if len(failed) == 4 and failed[2] == "status" and failed[3].lstrip("-").isdigit():
            code = int(failed[3])
            if code not in STATUSES[VERSION_OF_PREFIX.get(prefix, "2.0")]:
                return f"{failed[1]} returned {code}, which is not an {prefix}Status{logged}"
            return f"{failed[1]} returned {prefix}{STATUS[code]} (status {code}){logged}"
        return " ".join(failed[1:]) + logged
    return f"the C host ended with status {proc.returncode}: {_tail(proc.stderr)}"


def _reached(stdout: str) -> float | None:
    """The time the C host's instance reached ('<instance> t=<time>')."""
    for line in stdout.splitlines():
        name, _, value = line.partition(" t=")
        if value and " " not in name:
            return float(value)
    return None


def host_options(md, steps: int, h: float, interface: str = "cs") -> tuple[list, int, float]:
    """The C host's options for ``steps`` steps of ``h`` (co-simulation) or forward Euler to
    the experiment's stop time (Model Exchange), printing every Real output; with the steps
    and step size they give."""
    real = "Float64" if md.fmiVersion == "3.0" else "Real"   # FMI 3.0: scalars only
    reals = [str(v.valueReference) for v in md.modelVariables
             if v.type == real and v.causality == "output" and not getattr(v, "dimensions", None)]
    if interface == "me":
        experiment = me_experiment(md)
        h = experiment.step
        steps = max(1, round(experiment.stop / h))
    options = ["--model-exchange"] if interface == "me" else []
    options += ["--steps", steps, "--step-size", repr(h)]
    options += ["--real", ",".join(reals)] if reals else []
    return options, steps, h


def check_c_host(path: Path, md, steps: int, h: float, timeout: float,
                 asked_to_stop: bool = False, interface: str = "cs",
                 suffix: str = "") -> Result:
    """One instance in the C host, empty environment: ``steps`` steps of ``h``
    (co-simulation) or forward Euler to the experiment's stop time (Model Exchange),
    terminate, free, dlclose, return from main."""
    name = C_HOST + suffix
    options, steps, h = host_options(md, steps, h, interface)
    with tempfile.TemporaryDirectory(prefix="auvtrack_check_") as work:
        try:
            exe = c_host.compile_host(Path(work), version=md.fmiVersion)
        except c_host.HostUnavailable as e:
            return Result(name, SKIP, str(e))
        folder = Path(work, "fmu")
        with zipfile.ZipFile(path) as zf:
            zf.extractall(folder)
        try:
            proc = c_host.run_host(exe, [folder], options, timeout)
        except subprocess.TimeoutExpired:
            return Result(name, FAIL, f"no answer within {timeout:g} s (the FMU hangs?)")
    prefix = PREFIX[md.fmiVersion]
    ends = _ends(md.fmiVersion, interface)
    if proc.returncode != 0:
        return Result(name, FAIL, _host_failure(proc, prefix, ends).replace(f"{folder}/", ""))
    end = f"{ends}, dlclose, main returned (empty environment)"
    if interface == "me":
        t = _reached(proc.stdout)
        t = steps * h if t is None else t
        stop = " (the FMU asked to terminate)" if t < steps * h * (1 - 1e-9) else ""
        return Result(name, PASS, f"{round(t / h)} forward Euler steps of {h:g} s to t = "
                      f"{t:g} s{stop}, events handled, {end}")
    stop = " (as far as the check process got before the FMU asked to terminate)" \
        if asked_to_stop else ""
    return Result(name, PASS, f"{steps} steps of {h:g} s{stop}, {end}")
