"""`auvtrack check`: all checks pass on our FMUs; on FMUs that are not ours (one written in
C, one pythonfmu FMU with missing units and a wrong variable name, one that crashes) the
report says exactly what fails, with exit status 1; user mistakes give one line, no traceback.
The checks against hosts (two instances, logging off, exit, C host): test_check_hosts.py."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

import fmu_kit
from fmus.contract import ROLES

# A stranger's Vehicle: no units (pythonfmu's default), its force input named 'Force'.
WRONG_VEHICLE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class TheirVehicle(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("Force", "T"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input, start=0.0))
        for name in ("x", "y", "psi", "u", "v", "r", "u_r", "v_r"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.u_r += step_size * (self.Force - 70.0 * self.u_r) / 215.0
        self.u = self.u_r
        self.x += step_size * self.u
        return True
'''


CHECKS = ["model description", "fmpy validation", "XSD", "units", "simulation",
          "FMU state", "reset", "two instances", "logging off", "exit", "C host",
          "self-contained"]


def check(*args, env=None):
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "check", *map(str, args)],
                          capture_output=True, text=True, timeout=300, env=env)
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr
    return proc


def lines_by_check(stdout: str) -> dict[str, tuple[str, str]]:
    """'STATUS  name  detail [rule]' lines -> {name: (STATUS, detail)} (``rules_by_check``:
    the rules)."""
    return {name: (status, detail) for name, (status, detail, _) in
            rules_by_check(stdout).items()}


def rules_by_check(stdout: str) -> dict[str, tuple[str, str, str | None]]:
    """'STATUS  name  detail [rule]' lines -> {name: (STATUS, detail, rule or None)}: a FAIL
    or WARN line ends with its rule in brackets."""
    out = {}
    for line in stdout.splitlines()[:-1]:
        status, rest = line.split(None, 1)
        name, _, detail = rest.partition("  ")
        rule = None
        if status in ("FAIL", "WARN") and detail.endswith("]"):
            detail, _, rule = detail[:-1].rpartition(" [")
        out[name.strip()] = (status, detail.strip(), rule)
    return out


@pytest.fixture(scope="module")
def strangers(tmp_path_factory):
    work = tmp_path_factory.mktemp("strangers")
    return {"c": fmu_kit.build_c_fmu(work), "crash": fmu_kit.build_c_fmu(work, crash=True),
            "vehicle": fmu_kit.build_pythonfmu(WRONG_VEHICLE, "their_vehicle.py", work)}


@pytest.mark.parametrize("role", list(ROLES))
def test_our_fmus_pass_every_check_of_their_role(build_dir, role):
    fmu = build_dir / "fmus" / f"{ROLES[role].instance}.fmu"
    proc = check(fmu, "--role", role)
    assert proc.returncode == 0, proc.stdout
    checks = lines_by_check(proc.stdout)
    assert list(checks) == [*CHECKS, f"contract {role}"]
    assert {status for status, _ in checks.values()} == {"PASS"}
    assert proc.stdout.splitlines()[-1] == f"{fmu}: PASS (13 passed, 0 failed, 0 skipped)"


def test_json_report(build_dir):
    proc = check(build_dir / "fmus" / "Sonar.fmu", "--role", "vehicle", "--json")
    assert proc.returncode == 1
    report = json.loads(proc.stdout)
    assert report["passed"] is False and report["role"] == "vehicle"
    failed = [c for c in report["checks"] if c["status"] == "fail"]
    assert [c["name"] for c in failed] == ["contract vehicle"]
    assert "missing input 'F' [Real, N]" in failed[0]["detail"]
    assert (failed[0]["severity"], failed[0]["rule"]) == (
        "error", "the role's interface contract (fmus/contract.py, docs/interface.md)")
    assert all(c["severity"] is None and c["rule"] is None for c in report["checks"]
               if c["status"] == "pass")


def test_c_fmu_as_a_target_fails_exactly_the_contract(strangers):
    proc = check(strangers["c"], "--role", "target")
    assert proc.returncode == 1
    checks = lines_by_check(proc.stdout)
    assert checks["FMU state"] == ("SKIP", "canGetAndSetFMUstate is not declared")
    failed = {name: detail for name, (status, detail) in checks.items() if status == "FAIL"}
    assert list(failed) == ["contract target"]
    detail = failed["contract target"]
    for problem in ("missing output 'vx' [Real, m/s]", "missing output 'vy' [Real, m/s]",
                    "missing output 'speed' [Real, m/s]",
                    "'heading' has unit 'deg', must be 'rad'"):
        assert problem in detail, detail
    assert "'x'" not in detail and "'y'" not in detail
    assert proc.stdout.splitlines()[-1].endswith("FAIL (11 passed, 1 failed, 1 skipped)")


def test_pythonfmu_fmu_without_units_and_a_wrong_name(strangers):
    proc = check(strangers["vehicle"], "--role", "vehicle")
    assert proc.returncode == 1
    checks = lines_by_check(proc.stdout)
    status = {name: s for name, (s, _) in checks.items()}
    # which binary the FMU has is fmu_kit's choice: pythonfmu's own can abort at exit in
    # some runs (docs/known-issues.md) and does not load in a host that is not Python
    assert status.pop("exit") in {"PASS", "WARN"}
    assert checks["C host"] in {
        ("PASS", "10 steps of 0.1 s, fmi2Terminate, fmi2FreeInstance, dlclose, main returned "
                 "(empty environment)"),
        ("WARN", "dlopen: binaries/linux64/TheirVehicle.so: undefined symbol: _Py_NoneStruct")}
    del status["C host"]
    # a tool-coupled FMU: it needs this machine's Python (its binary loads the build's)
    assert status.pop("self-contained") in {"WARN", "SKIP"}
    assert status == {"model description": "PASS", "fmpy validation": "FAIL",
                      "XSD": "PASS", "units": "FAIL", "simulation": "PASS",
                      "FMU state": "SKIP", "reset": "PASS", "two instances": "PASS",
                      "logging off": "PASS", "contract vehicle": "FAIL"}
    assert "10 Real variable(s) without a unit: Force; T; x; y; psi; u; v; r and 2 more " \
        "(the contract requires units)" in checks["units"][1]
    contract = checks["contract vehicle"][1]
    assert "missing input 'F' [Real, N] (is 'Force' meant?)" in contract
    assert "'T' has unit '', must be 'N.m'" in contract
    assert "'x' has unit '', must be 'm'" in contract
    assert "InitialUnknowns" in checks["fmpy validation"][1] or \
        "dependencies" in checks["fmpy validation"][1], checks["fmpy validation"]


def test_a_crashing_fmu_fails_the_check_it_crashed_in(strangers):
    """... naming the FMI call it crashed in, an error (every FMI function returns a
    status); the later checks are not run; the C host's crash is a warning (a host's
    expectation) beside it."""
    proc = check(strangers["crash"])
    assert proc.returncode == 1
    checks = rules_by_check(proc.stdout)
    assert checks["simulation"] == ("FAIL", "the FMU crashed the process (SIGSEGV) in "
                                    "fmi2DoStep", "FMI 2.0 §2.1.3 Status Returned by "
                                    "Functions (every function returns an fmi2Status)")
    for later in ("FMU state", "reset", "two instances", "logging off", "exit"):
        assert checks[later] == ("SKIP", "not run: the check process ended during "
                                 "'simulation'", None)
    assert checks["C host"][:2] == ("WARN", "the FMU crashed the C host during the run "
                                            "(SIGSEGV)")
    checks = lines_by_check(proc.stdout)
    assert checks["self-contained"] == ("SKIP", "the FMU does not run in the C host even with "
                                        "this machine's Pythons visible (check 'C host')")
    assert checks["units"][0] == "PASS"


@pytest.mark.parametrize("make, words", [
    (lambda tmp: tmp / "missing.fmu", ["missing.fmu: no such file"]),
    (lambda tmp: (tmp / "text.fmu").write_text("hello") and tmp / "text.fmu",
     ["text.fmu: not an FMU (not a zip archive)"]),
])
def test_user_mistakes_give_one_line(tmp_path, make, words):
    proc = check(make(tmp_path))
    assert proc.returncode == 1 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auvtrack: error: ")
    assert all(w in lines[0] for w in words)


def test_unknown_role_is_a_usage_error(build_dir):
    proc = check(build_dir / "fmus" / "Target.fmu", "--role", "boat")
    assert proc.returncode == 2 and "invalid choice: 'boat'" in proc.stderr


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "abc"])
def test_timeout_must_be_a_positive_number(tmp_path, value):
    """(nan was a ValueError traceback from the selector; 0 and -1 ran every check and
    reported the FMU as failing them)"""
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "check", tmp_path / "x.fmu",
                           f"--timeout={value}"], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        f"auvtrack check: error: argument --timeout: expected a number of seconds > 0, "
        f"got {value!r}")
