"""The severity and rule of findings (auvtrack.check.rules, report): fmpy's problems name
their FMI sections (InitialUnknowns: FMI 2.0 §2.2.8); a warning is WARN unless --strict;
--json carries severity and rule; a crash's FMI call is read from faulthandler's stack."""
from __future__ import annotations

from auvtrack.check import crash
from auvtrack.check.report import ERROR, FAIL, PASS, WARNING, Report, Result, finding
from auvtrack.check.rules import fmpy_rules, severity_of


def test_fmpy_problems_name_their_sections():
    problems = ["ModelStructure/InitialUnknowns does not contain the expected set of "
                "variables. Expected {x} but was {}.",
                'The unit "m" of variable "x" (line 3) is not defined.',
                'Variable "u" (line 4) has no start value.']
    rules = fmpy_rules(problems, "2.0")
    assert rules[0].startswith("FMI 2.0 §2.2.8 Definition of the Model Structure: "
                               "InitialUnknowns: this list consists of all outputs")
    assert rules[1].startswith("FMI 2.0 §2.2.2 / §2.2.7")
    assert rules[2] == "FMI 2.0 §2.2.7 Definition of Model Variables"
    assert fmpy_rules(problems[:1], "3.0")[0].startswith(
        "FMI 3.0 'Definition of the Model Structure'")


def test_each_kind_has_its_severity():
    assert severity_of("state", "2.0") == (ERROR, "FMI 2.0 §2.1.8: fmi2SetFMUstate copies "
                                                  "the content of the previously copied "
                                                  "FMUstate back and uses it as actual new "
                                                  "FMU state")
    assert severity_of("crash", "3.0")[0] == ERROR
    assert severity_of("chatter", "2.0")[0] == WARNING
    assert severity_of("chatter", "3.0")[0] == ERROR   # FMI 3.0: must not call logMessage
    for kind in ("no unit", "exit", "C host", "self-contained", "non-finite", "agreement",
                 "not confirmed", "load"):
        severity, rule = severity_of(kind, "2.0")
        assert severity == WARNING and rule.startswith("not a rule of the standard: "), kind


def test_a_warning_is_warn_unless_strict():
    results = [Result("simulation", PASS, "ok"),
               finding("units", "2 without a unit", WARNING, "no rule")]
    report = Report("x.fmu", None, list(results))
    assert report.passed
    assert report.format().splitlines()[1] == "WARN  units       2 without a unit [no rule]"
    assert report.format().splitlines()[-1] == "x.fmu: PASS (1 passed, 0 failed, 1 warned, " \
        "0 skipped)"
    strict = Report("x.fmu", None, list(results), strict=True)
    assert not strict.passed
    checks = strict.to_dict()["checks"]
    assert checks[1] == {"name": "units", "status": FAIL, "detail": "2 without a unit",
                         "severity": WARNING, "rule": "no rule"}
    assert checks[0]["severity"] is None and checks[0]["rule"] is None


def test_the_call_a_crash_happened_in():
    stderr = """free(): invalid pointer
Fatal Python error: Aborted

Current thread 0x00007f (most recent call first):
  File "/x/site-packages/fmpy/fmi1.py", line 361 in _call
  File "/x/site-packages/fmpy/fmi2.py", line 470 in getFMUstate
  File "/y/auvtrack/check/fmu_instance.py", line 130 in call
"""
    assert crash.crashed_call(stderr, "2.0") == "fmi2GetFMUstate"
    assert crash.where(stderr, "2.0") == " in fmi2GetFMUstate: free(): invalid pointer"
    assert crash.crashed_call(stderr.replace("fmi2.py", "fmi3.py").replace(
        "getFMUstate", "getFMUState"), "3.0") == "fmi3GetFMUState"
    assert crash.where("Segmentation fault\n", "2.0") == ": Segmentation fault"
