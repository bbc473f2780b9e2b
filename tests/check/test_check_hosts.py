"""`auvtrack check` against what hosts meet: an FMU without units and with an Enumeration
passes (units a warning); an FMU that asks to terminate is not a failure; each broken
variant of c_fmu/ticker.c fails exactly the check meant for it: two instances (shared
state), logging off (no instance without logging), exit (SIGABRT at exit, SIGSEGV at
dlclose), C host (needs an environment variable; the same crashes); no compiler: C host
skipped."""
from __future__ import annotations

import os

import pytest

import fmu_kit
from test_check_command import CHECKS, check, lines_by_check, rules_by_check


@pytest.fixture(scope="module")
def tickers(tmp_path_factory):
    work = tmp_path_factory.mktemp("tickers")
    return {variant: fmu_kit.build_ticker(work, variant) for variant in fmu_kit.TICKER}


def failing(checks, warnings: bool = True) -> dict[str, str]:
    """The FAIL lines (and WARN lines, but the units' of an FMU without units) by name."""
    shown = ("FAIL", "WARN") if warnings else ("FAIL",)
    return {name: detail for name, (status, detail) in checks.items()
            if status in shown and not (name == "units" and status == "WARN")}


def test_no_units_and_an_enumeration_pass_with_a_warning(tickers):
    proc = check(tickers[""])
    checks = lines_by_check(proc.stdout)
    assert proc.returncode == 0, proc.stdout
    assert list(checks) == CHECKS
    assert {s for name, (s, _) in checks.items() if name not in ("FMU state", "units")} \
        == {"PASS"}
    assert checks["FMU state"] == ("SKIP", "canGetAndSetFMUstate is not declared")
    assert rules_by_check(proc.stdout)["units"] == (
        "WARN", "2 Real variable(s) without a unit: x; k (FMI 2.0 does not require units; "
        "--role does)", "not a rule of the standard: FMI does not require units")
    assert proc.stdout.splitlines()[-1].endswith("PASS (10 passed, 0 failed, 1 warned, "
                                                 "1 skipped)")
    assert checks["simulation"][1] == "10 steps of 0.1 s, 3 outputs, all finite"
    assert checks["logging off"][1] == "10 steps with loggingOn=false, every call OK"
    assert checks["exit"][1] == ("the check process closed the FMU's library (dlclose) and "
                                 "exited normally")
    assert checks["C host"][1] == ("10 steps of 0.1 s, fmi2Terminate, fmi2FreeInstance, "
                                   "dlclose, main returned (empty environment)")
    assert checks["self-contained"][1].endswith(
        "hidden (empty environment), the same outputs as with them visible; no file opened "
        "outside its folder but the C library's, /proc, /sys, /dev and the time zone")


def test_a_role_requires_units(tickers):
    proc = check(tickers[""], "--role", "target")
    checks = lines_by_check(proc.stdout)
    assert proc.returncode == 1
    assert checks["units"] == ("FAIL", "2 Real variable(s) without a unit: x; k (the "
                               "contract requires units)")


def test_an_fmu_that_asks_to_terminate_is_not_a_failure(tickers):
    """Like the Reference FMU Stair: the step past t = 0.5 s returns fmi2Discard with
    fmi2Terminated set; the C host then takes the 5 steps before it."""
    proc = check(tickers["stops"])
    checks = lines_by_check(proc.stdout)
    assert proc.returncode == 0, proc.stdout
    assert checks["simulation"][1] == ("5 steps of 0.1 s, 3 outputs, all finite; the FMU asked "
                                       "to terminate in step 6 (from t = 0.5 s: fmi2Discard, "
                                       "fmi2Terminated)")
    assert checks["two instances"][1] == ("2 instances stepped in turn: each identical to an "
                                          "instance alone over 5 steps")
    assert checks["C host"][0] == "PASS" and checks["C host"][1].startswith("5 steps of 0.1 s")


@pytest.mark.parametrize("variant, expected", [
    ("shared", {"two instances": ("FAIL", "2 instances stepped in turn: instance1 differs from "
                                          "an instance alone in x, n, parity; confirmed by "
                                          "fmpy's FMU2Slave driven by hand in a fresh process: "
                                          "2 instances stepped in turn: instance1 differs from "
                                          "an instance alone in x, n, parity")}),
    ("needs_logging", {"logging off": ("FAIL", "fmi2Instantiate (loggingOn=false) returned "
                                               "NULL: this FMU needs loggingOn=true")}),
    ("abort_at_exit", {"exit": ("WARN", "the FMU crashed the process at exit (SIGABRT)"),
                       "C host": ("WARN", "the FMU crashed the C host after the steps (in "
                                          "fmi2Terminate, fmi2FreeInstance, dlclose or at "
                                          "exit) (SIGABRT)")}),
    ("segv_at_unload", {"exit": ("WARN", "the FMU crashed the process when the FMU's library "
                                         "was closed (dlclose) (SIGSEGV)"),
                        "C host": ("WARN", "the FMU crashed the C host after the steps (in "
                                           "fmi2Terminate, fmi2FreeInstance, dlclose or at "
                                           "exit) (SIGSEGV)")}),
    ("needs_home", {"C host": ("WARN", "fmi2ExitInitializationMode returned fmi2Error (status "
                                       "3); it logged: [TickerC_1] status 3 logStatusError: "
                                       "HOME is not set")}),
])
def test_a_broken_fmu_fails_exactly_its_check(tickers, variant, expected):
    """... an error (FAIL) or a warning (WARN) as its rule says, and where the C host fails,
    self-contained (the C host again, with the Pythons hidden) is skipped, naming the C
    host's check."""
    proc = check(tickers[variant])
    errors = sum(status == "FAIL" for status, _ in expected.values())
    assert proc.returncode == (1 if errors else 0)
    checks = lines_by_check(proc.stdout)
    assert {name: checks[name] for name in failing(checks)} == expected
    skipped = 1 + ("C host" in expected)
    assert (checks["self-contained"][0] == "SKIP") == ("C host" in expected)
    warned = len(expected) - errors + 1   # and the units'
    assert proc.stdout.splitlines()[-1].endswith(
        f"{'FAIL' if errors else 'PASS'} ({12 - len(expected) - skipped - 1} passed, "
        f"{errors} failed, {warned} warned, {skipped} skipped)")


def test_an_fmu_that_reads_a_file_outside_its_folder_is_not_self_contained(tickers):
    proc = check(tickers["reads_outside"])
    checks = lines_by_check(proc.stdout)
    assert proc.returncode == 0, proc.stdout   # a warning: FMI recommends it, no more
    assert failing(checks) == {"self-contained": "the FMU opened 1 file(s) outside its "
                                                 "folder: /etc/passwd"}
    assert check(tickers["reads_outside"], "--strict").returncode == 1


def test_messages_with_logging_off_are_a_warning(tickers):
    proc = check(tickers["chatty"])
    checks = lines_by_check(proc.stdout)
    assert proc.returncode == 0, proc.stdout
    assert checks["logging off"] == ("WARN", "10 steps with loggingOn=false, every call OK, "
                                     "but 10 message(s) other than errors logged with "
                                     "logging off, e.g. fmi2OK 'step 1 to t = 0.1'")


def test_without_a_c_compiler_the_c_host_is_skipped(tickers, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(tmp_path)  # no cc there
    proc = check(tickers[""], env=env)
    checks = lines_by_check(proc.stdout)
    assert proc.returncode == 0, proc.stdout
    assert checks["C host"] == ("SKIP", "no C compiler ($CC or cc on PATH)")


def test_cc_from_the_environment(tickers, tmp_path):
    """$CC names the compiler; one that does not work skips the check, naming it."""
    fake = tmp_path / "broken-cc"
    fake.write_text("#!/bin/sh\necho 'broken-cc: cannot compile' >&2\nexit 1\n")
    fake.chmod(0o755)
    proc = check(tickers[""], env={**os.environ, "CC": str(fake)})
    checks = lines_by_check(proc.stdout)
    assert checks["C host"] == ("SKIP", f"the C host does not compile with {fake}: broken-cc: "
                                "cannot compile")


def test_a_model_description_problem_does_not_stop_the_dynamic_checks(tmp_path):
    """An undefined unit fails fmpy validation and units; the FMU still runs everywhere."""
    xml = tmp_path / "ticker.xml"
    xml.write_text((fmu_kit.C_FMU / "ticker.xml").read_text().replace(
        '<Real start="2"/>', '<Real start="2" unit="1/s"/>'))
    fmu = fmu_kit.compile_c_fmu(fmu_kit.C_FMU / "ticker.c", xml, "TickerC", tmp_path)
    proc = check(fmu)
    checks = lines_by_check(proc.stdout)
    assert checks["units"] == ("FAIL", "unit(s) not in UnitDefinitions: k (1/s); 1 Real "
                               "variable(s) without a unit: x (a warning only)")
    assert list(failing(checks)) == ["fmpy validation", "units"]
    rules = rules_by_check(proc.stdout)
    assert rules["units"][2] == "FMI 2.0 §2.2.2 / §2.2.7: unit, the name of a Unit of " \
        "UnitDefinitions"
    assert rules["fmpy validation"][2] == "FMI 2.0 §2.2.2 / §2.2.7: unit, the name of a " \
        "Unit of UnitDefinitions"
