"""Compliance check of one FMU (ours or anyone's): ``auvtrack check FMU [--role ROLE]``.

Checks, in order (docs/compliance.md explains each):

* ``model description``: the archive holds an FMI 2.0 co-simulation modelDescription.xml and
  the binary for this platform (the other checks need both);
* ``fmpy validation``: ``fmpy.validation.validate_fmu``;
* ``FMI 2.0 XSD``: modelDescription.xml against FMPy's copy of the FMI 2.0 schema;
* ``units``: a unit is defined in UnitDefinitions; a Real without a unit is a warning (FMI
  2.0 does not require units), a failure with a role (the contract does);
* ``simulation``, ``FMU state``, ``reset``, ``two instances``, ``logging off``: the FMU run
  in a child process (``auvtrack.fmu_probe``), since a stranger's FMU can crash the process
  that loads it; ``exit``: that process unloads the FMU's library and exits normally;
* ``C host``: the FMU run by the C host (``auvtrack.c_host``), empty environment, to the
  end of ``main``;
* ``contract ROLE`` (with a role): the role's inputs and outputs of ``fmus/contract.py`` --
  names, causalities, types and units -- so the FMU can replace ours in that role.
"""
from __future__ import annotations

import difflib
import json
import signal
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import fmpy
from lxml import etree

from auvtrack import c_host
from auvtrack.fmu_probe import CHECKS, STATUS, default_step
from fmus.contract import ROLES

PASS, FAIL, SKIP = "pass", "fail", "skip"
XSD = Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
DYNAMIC = tuple(CHECKS)  # reported by the child process, in this order
EXIT = "exit"
C_HOST = "C host"
PLATFORM = "linux64"


class CheckError(Exception):
    """The FMU cannot be checked at all (a user error: missing file, not an FMU archive)."""


@dataclass
class Result:
    """One check: its name, pass/fail/skip and why."""
    name: str
    status: str
    detail: str


@dataclass
class Report:
    fmu: str
    role: str | None
    results: list[Result] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(r.status != FAIL for r in self.results)

    def to_dict(self) -> dict:
        return {"fmu": self.fmu, "role": self.role, "passed": self.passed,
                "checks": [asdict(r) for r in self.results]}

    def format(self) -> str:
        width = max(len(r.name) for r in self.results)
        lines = [f"{r.status.upper():4}  {r.name:<{width}}  {r.detail}" for r in self.results]
        counts = {s: sum(r.status == s for r in self.results) for s in (PASS, FAIL, SKIP)}
        lines.append(f"{self.fmu}: {'PASS' if self.passed else 'FAIL'} ({counts[PASS]} passed, "
                     f"{counts[FAIL]} failed, {counts[SKIP]} skipped)")
        return "\n".join(lines)


def _listing(items, limit: int = 8) -> str:
    items = list(items)
    more = f" and {len(items) - limit} more" if len(items) > limit else ""
    return "; ".join(items[:limit]) + more


def read_model_description_xml(path: Path) -> bytes:
    if not path.is_file():
        raise CheckError(f"{path}: no such file")
    try:
        with zipfile.ZipFile(path) as zf:
            return zf.read("modelDescription.xml")
    except zipfile.BadZipFile:
        raise CheckError(f"{path}: not an FMU (not a zip archive)") from None
    except KeyError:
        raise CheckError(f"{path}: not an FMU (no modelDescription.xml in the archive)") from None


def check_model_description(path: Path):
    """(Result, model description or None)."""
    name = "model description"
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as e:  # noqa: BLE001 - anything fmpy cannot read is reported
        return Result(name, FAIL, f"cannot be read: {e}"), None
    if md.fmiVersion != "2.0":
        return Result(name, FAIL, f"fmiVersion is {md.fmiVersion!r}, not '2.0'"), None
    if md.coSimulation is None:
        return Result(name, FAIL, "no <CoSimulation> element: not a co-simulation FMU"), None
    identifier = md.coSimulation.modelIdentifier
    binary = f"binaries/{PLATFORM}/{identifier}.so"
    with zipfile.ZipFile(path) as zf:
        if binary not in zf.namelist():
            return Result(name, FAIL, f"no {binary} in the archive"), None
    return Result(name, PASS, f"FMI 2.0 co-simulation, model {md.modelName}, "
                  f"{len(md.modelVariables)} variables, {binary}"), md


def check_fmpy_validation(path: Path) -> Result:
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(path))
    if problems:
        return Result("fmpy validation", FAIL, f"{len(problems)} problem(s): "
                      f"{_listing(problems, 5)}")
    return Result("fmpy validation", PASS, "no problems")


def check_xsd(xml: bytes) -> Result:
    schema = etree.XMLSchema(etree.parse(str(XSD)))
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    try:
        doc = etree.fromstring(xml, parser)
    except etree.XMLSyntaxError as e:
        return Result("FMI 2.0 XSD", FAIL, f"not well-formed XML: {e}")
    if schema.validate(doc):
        return Result("FMI 2.0 XSD", PASS, "modelDescription.xml is valid")
    errors = [f"line {e.line}: {e.message}" for e in schema.error_log]
    return Result("FMI 2.0 XSD", FAIL, f"{len(errors)} error(s): {_listing(errors, 3)}")


def check_units(md, required: bool = False) -> Result:
    """Units in UnitDefinitions; a Real without one fails only when ``required`` (a role)."""
    defined = {u.name for u in md.unitDefinitions}
    reals = [v for v in md.modelVariables if v.type == "Real"]
    unit = {v.name: v.unit or getattr(v.declaredType, "unit", None) for v in reals}
    missing = [name for name, u in unit.items() if not u]
    undefined = sorted({f"{name} ({u})" for name, u in unit.items() if u and u not in defined})
    without = f"{len(missing)} Real variable(s) without a unit: {_listing(missing)}"
    problems = [f"unit(s) not in UnitDefinitions: {_listing(undefined)}"] if undefined else []
    warning = []
    if missing and required:
        problems.append(f"{without} (the contract requires units)")
    elif missing:
        warning.append(f"warning: {without} (FMI 2.0 does not require units; --role does)")
    if problems or warning:
        return Result("units", FAIL if problems else PASS, "; ".join(problems + warning))
    return Result("units", PASS, f"all {len(reals)} Real variables have units defined in "
                  "UnitDefinitions")


def check_contract(md, role_name: str) -> Result:
    """The role's inputs and outputs, as ``fmus/contract.py`` declares them."""
    role = ROLES[role_name]
    name = f"contract {role_name}"
    variables = {v.name: v for v in md.modelVariables}
    problems = []
    for want in role.inputs + role.outputs:
        got = variables.get(want.name)
        if got is None:
            spare = [v.name for v in md.modelVariables  # not a contract name itself
                     if v.causality == want.causality and v.name not in role.variables]
            near = ([n for n in spare if n.lower().startswith(want.name.lower())]
                    or difflib.get_close_matches(want.name, spare, n=1, cutoff=0.5))
            hint = f" (is '{near[0]}' meant?)" if near else ""
            problems.append(f"missing {want.causality} '{want.name}' [{want.type}"
                            f"{', ' + want.unit if want.unit else ''}]{hint}")
            continue
        if got.causality != want.causality:
            problems.append(f"'{want.name}' is {got.causality}, must be {want.causality}")
        if got.type != want.type:
            problems.append(f"'{want.name}' is {got.type}, must be {want.type}")
        elif want.unit and (got.unit or "") != want.unit:
            problems.append(f"'{want.name}' has unit '{got.unit or ''}', must be '{want.unit}'")
    counts = f"{len(role.inputs)} inputs, {len(role.outputs)} outputs"
    if problems:
        return Result(name, FAIL, f"{len(problems)} problem(s) against fmus/contract.py "
                      f"({counts}): {_listing(problems, 12)}")
    return Result(name, PASS, f"{counts} match fmus/contract.py (names, causalities, types, "
                  "units)")


def _signal(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


def _tail(text: str, default: str = "no output") -> str:
    return (text.strip().splitlines() or [default])[-1]


def _exit_result(code: int | None, stage: str | None, stderr: str, timeout: float) -> Result:
    """``exit``: the child process, all checks reported, closed the library and exited."""
    if code == 0 and stage == "exit":
        return Result(EXIT, PASS, "the check process closed the FMU's library (dlclose) and "
                      "exited normally")
    where = {"unload": "when the FMU's library was closed (dlclose)",
             "exit": "at exit"}.get(stage or "", "after the checks")
    if code is None:
        return Result(EXIT, FAIL, f"the check process hangs {where} (no end within "
                      f"{timeout:g} s)")
    if code < 0:
        said = f": {_tail(stderr)}" if stderr.strip() else ""
        return Result(EXIT, FAIL, f"the FMU crashed the process {where} ({_signal(code)})"
                      f"{said}")
    return Result(EXIT, FAIL, f"the check process ended {where} with status {code}: "
                  f"{_tail(stderr)}")


def run_probe(path: Path, steps: int, timeout: float) -> tuple[list[Result], int | None]:
    """The dynamic checks and ``exit``, in a child process; a crash or a hang fails the check
    it hit. Also the steps the simulation took (fewer when the FMU asked to terminate)."""
    cmd = [sys.executable, "-m", "auvtrack.fmu_probe", str(path), "--steps", str(steps)]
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
            results.append(Result(item["check"], item["status"], item["detail"]))
            taken = item.get("steps", taken)
        except (ValueError, KeyError, TypeError):
            continue  # the FMU printed something itself
    reported = len(results)
    if reported == len(DYNAMIC):
        return [*results, _exit_result(code, stage, stderr, timeout)], taken
    for i, name in enumerate([*DYNAMIC[reported:], EXIT], start=reported):
        if i > reported:
            why = f"not run: the check process ended during '{DYNAMIC[reported]}'"
        elif code is None:
            why = f"no answer within {timeout:g} s (the FMU hangs?)"
        elif code < 0:
            why = f"the FMU crashed the process ({_signal(code)})"
        else:
            why = f"the check process ended with status {code}: {_tail(stderr)}"
        results.append(Result(name, FAIL, why))
    return results, taken


def _host_failure(proc: subprocess.CompletedProcess) -> str:
    """Why the C host failed, from its exit status, its FAIL line and its stderr (log lines
    are "[instance] ...", anything else is the C library's or the FMU's own)."""
    lines = proc.stdout.splitlines()
    err = proc.stderr.strip().splitlines()
    if proc.returncode < 0:
        where = ("after the steps (in fmi2Terminate, fmi2FreeInstance, dlclose or at exit)"
                 if any(" t=" in line for line in lines) else "during the run")
        said = next((f": {line}" for line in reversed(err) if not line.startswith("[")), "")
        return f"the FMU crashed the C host {where} ({_signal(proc.returncode)}){said}"
    failed = next((line.split()[1:] for line in lines if line.startswith("FAIL ")), None)
    if proc.returncode == 2 and failed:
        logged = f"; it logged: {err[-1]}" if err else ""
        if len(failed) == 4 and failed[2] == "status" and failed[3].isdigit():
            code = int(failed[3])
            name = STATUS[code] if code < len(STATUS) else str(code)
            return f"{failed[1]} returned fmi2{name} (status {code}){logged}"
        return " ".join(failed[1:]) + logged
    return f"the C host ended with status {proc.returncode}: {_tail(proc.stderr)}"


def check_c_host(path: Path, md, steps: int, h: float, timeout: float,
                 asked_to_stop: bool = False) -> Result:
    """One instance in the C host, empty environment: ``steps`` steps of ``h``, terminate,
    free, dlclose, return from main."""
    reals = [str(v.valueReference) for v in md.modelVariables
             if v.type == "Real" and v.causality == "output"]
    options = ["--steps", steps, "--step-size", repr(h)]
    options += ["--real", ",".join(reals)] if reals else []
    with tempfile.TemporaryDirectory(prefix="auvtrack_check_") as work:
        try:
            exe = c_host.compile_host(Path(work))
        except c_host.HostUnavailable as e:
            return Result(C_HOST, SKIP, str(e))
        folder = Path(work, "fmu")
        with zipfile.ZipFile(path) as zf:
            zf.extractall(folder)
        try:
            proc = c_host.run_host(exe, [folder], options, timeout)
        except subprocess.TimeoutExpired:
            return Result(C_HOST, FAIL, f"no answer within {timeout:g} s (the FMU hangs?)")
    if proc.returncode != 0:
        return Result(C_HOST, FAIL, _host_failure(proc).replace(f"{folder}/", ""))
    stop = " (as far as the check process got before the FMU asked to terminate)" \
        if asked_to_stop else ""
    return Result(C_HOST, PASS, f"{steps} steps of {h:g} s{stop}, fmi2Terminate, "
                  "fmi2FreeInstance, dlclose, main returned (empty environment)")


def check_fmu(path, role: str | None = None, steps: int = 10, timeout: float = 120.0) -> Report:
    """Run every check on the FMU at ``path``; ``CheckError`` if it is not an FMU at all."""
    path = Path(path)
    if role is not None and role not in ROLES:
        raise CheckError(f"unknown role '{role}' (one of {', '.join(ROLES)})")
    xml = read_model_description_xml(path)
    report = Report(str(path), role)
    result, md = check_model_description(path)
    report.results.append(result)
    if md is None:
        later = ["fmpy validation", "FMI 2.0 XSD", "units", *DYNAMIC, EXIT, C_HOST]
        later += [f"contract {role}"] if role else []
        report.results += [Result(n, SKIP, "needs a readable co-simulation model description "
                                  "and binary") for n in later]
        return report
    report.results += [check_fmpy_validation(path), check_xsd(xml),
                       check_units(md, required=role is not None)]
    dynamic, taken = run_probe(path, steps, timeout)
    report.results += dynamic
    report.results.append(check_c_host(path, md, steps if taken is None else taken,
                                       default_step(md), timeout,
                                       asked_to_stop=taken is not None and taken < steps))
    if role:
        report.results.append(check_contract(md, role))
    return report
