"""No check runs where the FMU's capability flags rule it out: each of these C test FMUs
(fmu_kit.DECLARING) declares one flag and fails or crashes on what that flag rules out
(a second instance in the process, another step size, the FMU state, serialization,
derivative or asynchronous functions); the check passes them, skipping what the flag rules
out and saying why (docs/compliance.md, "Capability flags")."""
from __future__ import annotations

import pytest

import fmu_kit
from auvtrack.check.compliance import check_fmu


def shown(report) -> dict[str, tuple[str, str]]:
    return {r.name: (r.shown(report.strict), r.detail) for r in report.results}


@pytest.fixture(scope="module")
def declaring(tmp_path_factory):
    work = tmp_path_factory.mktemp("declaring")
    return lambda name: fmu_kit.build_declaring(work, name)


# the FMU, the checks skipped (and why), beside those its version skips anyway
@pytest.mark.parametrize("name, skipped", [
    # a second fmi2Instantiate in the process fails: each check in a process of its own
    ("ticker_once", {"FMU state": "canGetAndSetFMUstate is not declared",
                     "two instances": "canBeInstantiatedOnlyOncePerProcess is declared"}),
    ("types3_once", {"two instances": "canBeInstantiatedOnlyOncePerProcess is declared"}),
    ("ramp1_once", {"FMU state": "FMI 1.0 has no FMU state (fmiGetFMUstate is FMI 2.0's)",
                    "two instances": "canBeInstantiatedOnlyOncePerProcess is declared"}),
    # Model Exchange: fmpy.simulate_fmu's instance (the agreement) in a process of its own
    ("bounce3_once", {"two instances": "canBeInstantiatedOnlyOncePerProcess is declared"}),
    # a step of another size fails: every run keeps one step size
    ("ticker_fixed_step", {"FMU state": "canGetAndSetFMUstate is not declared"}),
    ("types3_fixed_step", {}),
    ("ramp1_fixed_step", {"FMU state": "FMI 1.0 has no FMU state (fmiGetFMUstate is FMI "
                                       "2.0's)"}),
    # FMI 3.0 without canGetAndSetFMUState: fmi3GetFMUState crashes
    ("types3_no_state", {"FMU state": "canGetAndSetFMUState is not declared"}),
    # the FMU state, serialization, derivative functions and fmi2CancelStep crash
    ("ticker_unpromised", {"FMU state": "canGetAndSetFMUstate is not declared"}),
    # serialization crashes: the FMU state is got and set, not serialized
    ("types3_no_serialization", {}),
    # a tool-coupled FMU: it says it needs its tool, so self-contained is not asked of it
    ("ticker_needs_tool", {"FMU state": "canGetAndSetFMUstate is not declared",
                           "self-contained": "needsExecutionTool is declared: the FMU says "
                                             "it needs its tool"}),
    # its own memory functions: nothing to leave out (the callbacks are passed anyway)
    ("ticker_own_memory", {"FMU state": "canGetAndSetFMUstate is not declared"}),
])
def test_no_check_runs_where_a_flag_rules_it_out(declaring, name, skipped):
    report = check_fmu(declaring(name))
    got = shown(report)
    assert report.passed, report.format()
    suffix = " (ME)" if name.startswith("bounce3") else ""
    # self-contained may also be skipped for what this machine lacks (namespaces, strace)
    assert {n: d for n, (s, d) in got.items() if s == "skip" and (
        n != "self-contained" + suffix or "self-contained" in skipped)} == {
        n + suffix: d for n, d in skipped.items()}
    assert {s for n, (s, _) in got.items() if n != "units"} <= {"pass", "skip"}, \
        report.format()
    if name == "types3_no_serialization":
        assert got["FMU state"] == ("pass", "get/set reproduce 10 steps exactly")
