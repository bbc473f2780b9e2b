"""`auvtrack check` on FMI 2.0 Model Exchange FMUs: our VehicleME passes every check of the
vehicle role; c_fmu/me/decay.c passes (with and without an FMU state); an FMU with both
interfaces is checked as both, "(CS)" and "(ME)" in the names, or as one with --interface;
each broken variant of decay.c fails exactly the Model Exchange check meant for it; a missing
interface is one line, exit status 1 (FMI 1.0 and 3.0: test_check_other_versions.py)."""
from __future__ import annotations

import json

import pytest

import fmu_kit
from test_check_command import CHECKS, check, lines_by_check
from test_check_hosts import failing

ME_CHECKS = ["simulation", "FMU state", "reset", "two instances", "logging off", "exit",
             "C host", "self-contained"]
STATIC = CHECKS[:4]   # model description ... units


def named(suffix: str) -> list[str]:
    return [f"{name} {suffix}" for name in ME_CHECKS]


@pytest.fixture(scope="module")
def decays(tmp_path_factory):
    work = tmp_path_factory.mktemp("decays")
    return {variant: fmu_kit.build_decay(work, variant) for variant in fmu_kit.DECAY}


def test_vehicle_me_passes_every_check_of_the_vehicle_role(build_dir):
    fmu = build_dir / "fmus" / "VehicleME.fmu"
    proc = check(fmu, "--role", "vehicle")
    assert proc.returncode == 0, proc.stdout
    checks = lines_by_check(proc.stdout)
    assert list(checks) == [*STATIC, *named("(ME)"), "contract vehicle"]
    assert checks["model description"][1].startswith("FMI 2.0 Model Exchange, model VehicleME")
    assert checks["FMU state (ME)"] == ("SKIP", "canGetAndSetFMUstate is not declared")
    assert {s for name, (s, _) in checks.items() if name != "FMU state (ME)"} == {"PASS"}
    assert checks["simulation (ME)"][1].startswith("t = 0 to 1440 s (901 output points, every "
                                                   "1.6 s; CVode rtol 1e-05; events: none)")
    assert "agrees with fmpy.simulate_fmu at 901 points" in checks["simulation (ME)"][1]
    assert checks["C host (ME)"][1].startswith("14400 forward Euler steps of 0.1 s to "
                                               "t = 1440 s")


def test_decay_with_its_events_and_an_fmu_state(decays):
    proc = check(decays["state"])
    assert proc.returncode == 0, proc.stdout
    checks = lines_by_check(proc.stdout)
    assert list(checks) == [*STATIC, *named("(ME)")]
    assert {s for name, (s, _) in checks.items() if name != "units"} == {"PASS"}
    assert checks["units"][0] == "WARN"   # decay.c has no units
    assert checks["simulation (ME)"][1].startswith(
        "t = 0 to 3 s (501 output points, every 0.006 s; CVode rtol 1e-08; events: 4 state, "
        "12 time): every call OK; 1 state(s), 1 event indicator(s), 3 output(s) finite; "
        "agrees with fmpy.simulate_fmu at 501 points (max. deviation ")
    assert checks["FMU state (ME)"][1] == (
        "get/set and serialize/deserialize restore the values of t = 1.5 s bit for bit, and "
        "the run from there repeats 250 output points exactly")
    assert checks["reset (ME)"][1] == "the run after fmi2Reset repeats 501 output points exactly"


def test_both_interfaces_by_default_or_one_with_interface(decays):
    fmu = decays["both"]
    proc = check(fmu)
    assert proc.returncode == 0, proc.stdout
    checks = lines_by_check(proc.stdout)
    assert list(checks) == [*STATIC, *named("(CS)"), *named("(ME)")]
    assert checks["model description"][1].startswith("FMI 2.0 co-simulation and Model "
                                                     "Exchange, model Decay")
    assert checks["simulation (CS)"][1] == "10 steps of 0.1 s, 3 outputs, all finite"
    assert proc.stdout.splitlines()[-1].endswith("PASS (17 passed, 0 failed, 1 warned, "
                                                 "2 skipped)")
    only_me = check(fmu, "--interface", "me", "--json")
    report = json.loads(only_me.stdout)
    assert report["interfaces"] == ["me"]
    assert [c["name"] for c in report["checks"]] == [*STATIC, *named("(ME)")]
    only_cs = lines_by_check(check(fmu, "--interface", "cs").stdout)
    assert list(only_cs) == CHECKS   # as a co-simulation FMU's report: the plain names


BY_HAND = "; confirmed by fmpy's FMU2Model driven by hand in a fresh process: "


@pytest.mark.parametrize("variant, expected", [
    # warnings (WARN): no rule of FMI 2.0, a host's expectation
    ("side_effect", {"simulation (ME)": "WARN differs from fmpy.simulate_fmu of the same FMU "
                                        "(CVode, rtol 1e-08, 501 points; relative to max(1, "
                                        "|value|), at most 1e-06): x by "}),
    ("abort_at_exit", {"exit (ME)": "WARN the FMU crashed the process at exit (SIGABRT)",
                       "C host (ME)": "WARN the FMU crashed the C host after the steps (in "
                                      "fmi2Terminate, fmi2FreeInstance, dlclose or at exit) "
                                      "(SIGABRT)"}),
    ("needs_home", {"C host (ME)": "WARN fmi2ExitInitializationMode returned fmi2Error (status "
                                   "3); it logged: [Decay_1] status 3 logStatusError: "
                                   "fmi2ExitInitializationMode: HOME is not set"}),
    # errors (FAIL), those of FMU state, reset and two instances confirmed by hand
    ("state_keeps_count", {"FMU state (ME)": "FAIL get/set: after setting the state of t = "
                                             "1.5 s, resets differ from those of then"
                                             + BY_HAND + "get/set: right after setting the "
                                             "state of t = 0.596 s, resets differ"}),
    ("reset_keeps_count", {"reset (ME)": "FAIL the run after fmi2Reset differs in resets"
                                         + BY_HAND + "the run after reset differs in resets"}),
    ("shared", {"two instances (ME)": "FAIL 2 instances run in turn: instance1 differs from an "
                                      "instance alone in resets" + BY_HAND + "2 instances "
                                      "stepped in turn: instance1 differs from an instance "
                                      "alone in resets"}),
    ("needs_logging", {"logging off (ME)": "FAIL logging_off: exitInitializationMode returned "
                                           "fmi2Error: fmi2ExitInitializationMode: this FMU "
                                           "needs loggingOn=true"}),
    # defects every run meets: each check that runs the FMU fails the same way (a warning)
    ("nan", {name: "WARN (in CVode's step): getDerivatives gave non-finite values: der(x)"
             for name in named("(ME)")[:5] if name != "FMU state (ME)"}),
    ("endless_events", {**{name: "WARN t = 0 s: initialization: newDiscreteStatesNeeded is "
                                 "still true after 100 calls of fmi2NewDiscreteStates"
                           for name in named("(ME)")[:5] if name != "FMU state (ME)"},
                        "C host (ME)": "WARN event iteration: newDiscreteStatesNeeded stays "
                                       "true"}),
])
def test_a_broken_model_exchange_fmu_fails_exactly_its_check(decays, variant, expected):
    proc = check(decays[variant])
    errors = any(words.startswith("FAIL ") for words in expected.values())
    assert proc.returncode == (1 if errors else 0)
    checks = lines_by_check(proc.stdout)
    got = failing(checks)
    assert list(got) == list(expected), proc.stdout
    for name, words in expected.items():
        status, words = words.split(" ", 1)
        assert checks[name][0] == status, (name, checks[name])
        assert words in got[name], (name, got[name])
    if variant == "side_effect":   # --strict: the warnings fail too
        assert check(decays[variant], "--strict").returncode == 1


@pytest.mark.parametrize("asked", ["cs", "both"])
def test_an_interface_the_fmu_lacks_is_one_line(decays, asked):
    proc = check(decays[""], "--interface", asked)
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr == (f"auvtrack: error: {decays['']}: --interface {asked}: the FMU has "
                           "no co-simulation interface (it has Model Exchange)\n")


def test_an_unknown_interface_is_a_usage_error(decays):
    proc = check(decays[""], "--interface", "se")
    assert proc.returncode == 2 and "invalid choice: 'se'" in proc.stderr
