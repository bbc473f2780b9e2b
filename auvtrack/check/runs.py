"""The checks of ``auvtrack check`` that run the FMU in processes of their own, through one
interface (``cs`` or ``me``): the dynamic checks and ``exit`` in the child process
``python -m auvtrack.check.fmu_probe`` (a stranger's FMU can crash the process that loads it), and
``C host``: one instance in the C host (``auvtrack.check.c_host``), empty environment, to the end
of ``main``. Each result's name ends with ``suffix`` (" (ME)" and so on).
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from auvtrack.check import c_host
from auvtrack.check.fmu_instance import STATUS, me_experiment
from auvtrack.check.fmu_probe import CHECKS
from auvtrack.check.other_versions import PREFIX
from auvtrack.check.report import FAIL, PASS, SKIP, Result

DYNAMIC = tuple(CHECKS)  # reported by the child process, in this order
EXIT = "exit"
C_HOST = "C host"


def _signal(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


def _tail(text: str, default: str = "no output") -> str:
    return (text.strip().splitlines() or [default])[-1]


def _exit_result(code: int | None, stage: str | None, stderr: str, timeout: float,
                 name: str = EXIT) -> Result:
    """``exit``: the child process, all checks reported, closed the library and exited."""
    if code == 0 and stage == "exit":
        return Result(name, PASS, "the check process closed the FMU's library (dlclose) and "
                      "exited normally")
    where = {"unload": "when the FMU's library was closed (dlclose)",
             "exit": "at exit"}.get(stage or "", "after the checks")
    if code is None:
        return Result(name, FAIL, f"the check process hangs {where} (no end within "
                      f"{timeout:g} s)")
    if code < 0:
        said = f": {_tail(stderr)}" if stderr.strip() else ""
        return Result(name, FAIL, f"the FMU crashed the process {where} ({_signal(code)})"
                      f"{said}")
    return Result(name, FAIL, f"the check process ended {where} with status {code}: "
                  f"{_tail(stderr)}")


def run_probe(path: Path, steps: int, timeout: float, interface: str = "cs",
              suffix: str = "") -> tuple[list[Result], int | None]:
    """The dynamic checks and ``exit``, in a child process; a crash or a hang fails the check
    it hit. Also the steps the co-simulation took (fewer when the FMU asked to terminate)."""
    # the FMU is extracted into a folder of this process's: removed whatever ends the child
    # (a crash, the timeout, or this command interrupted: the child is killed and waited for)
    with tempfile.TemporaryDirectory(prefix="auvtrack_probe_") as work:
        cmd = [sys.executable, "-m", "auvtrack.check.fmu_probe", str(path), "--steps",
               str(steps), "--interface", interface, "--work", work]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
            stdout, stderr, code = proc.stdout, proc.stderr, proc.returncode
        except subprocess.TimeoutExpired as e:
            stdout = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
            stderr, code = "", None
    results, stage, taken = [], None, None
    for line in stdout.splitlines():
        try:
            item = json.loads(line)
            if "stage" in item:
                stage = item["stage"]
                continue
            results.append(Result(item["check"] + suffix, item["status"], item["detail"]))
            taken = item.get("steps", taken)
        except (ValueError, KeyError, TypeError, AttributeError):
            continue  # the FMU printed something itself
    reported = len(results)
    if reported == len(DYNAMIC):
        return [*results, _exit_result(code, stage, stderr, timeout, EXIT + suffix)], taken
    for i, name in enumerate([*DYNAMIC[reported:], EXIT], start=reported):
        if i > reported:
            why = f"not run: the check process ended during '{DYNAMIC[reported]}{suffix}'"
        elif code is None:
            why = f"no answer within {timeout:g} s (the FMU hangs?)"
        elif code < 0:
            why = f"the FMU crashed the process ({_signal(code)})"
        else:
            why = f"the check process ended with status {code}: {_tail(stderr)}"
        results.append(Result(name + suffix, FAIL, why))
    return results, taken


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
        return f"the FMU crashed the C host {where} ({_signal(proc.returncode)}){said}"
    failed = next((line.split()[1:] for line in lines if line.startswith("FAIL ")), None)
    if proc.returncode == 2 and failed:
        logged = f"; it logged: {err[-1]}" if err else ""
        if len(failed) == 4 and failed[2] == "status" and failed[3].isdigit():
            code = int(failed[3])
            name = STATUS[code] if code < len(STATUS) else str(code)
            return f"{failed[1]} returned {prefix}{name} (status {code}){logged}"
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
