"""A call that returns a value that is no status of the FMU's version (FMI 2.0 §2.1.3: every
function returns an fmi2Status, fmi2OK .. fmi2Pending) fails the checks that made it, as an
error naming the call and the value, in the check process and in the C host; -1 used to
pass as fmi2OK (fmpy raises only above fmi2Warning) and 7 ended in "IndexError: tuple index
out of range" (a warning, the FMU passing)."""
from __future__ import annotations

import pytest

import fmu_kit
from test_check_command import check, rules_by_check

STATUS_RULE = "FMI 2.0 §2.1.3 Status Returned by Functions (every function returns an " \
    "fmi2Status)"


@pytest.fixture(scope="module")
def bad_status(tmp_path_factory):
    work = tmp_path_factory.mktemp("statuses")
    return {value: fmu_kit.compile_c_fmu(fmu_kit.C_FMU / "ticker.c",
                                         fmu_kit.C_FMU / "ticker.xml", "TickerC", work,
                                         flags=[f"-DBAD_STATUS={value}"],
                                         suffix=f"_status{value}".replace("-", "m"))
            for value in (7, -1)}


@pytest.mark.parametrize("value", [7, -1])
def test_a_value_that_is_no_status_is_an_error(bad_status, value):
    proc = check(bad_status[value])
    assert proc.returncode == 1, proc.stdout
    checks = rules_by_check(proc.stdout)
    said = f"step 3: doStep returned {value}, which is not an fmi2Status"
    assert checks["simulation"] == ("FAIL", said, STATUS_RULE)
    assert checks["logging off"] == ("FAIL", said, STATUS_RULE)
    for name in ("reset", "two instances"):   # confirmed by fmpy's classes by hand
        status, detail, rule = checks[name]
        assert status == "FAIL" and detail.startswith(said + "; confirmed by fmpy's "
                                                      "FMU2Slave"), detail
        assert rule == STATUS_RULE
    status, detail, _ = checks["C host"]
    assert status == "WARN" and detail.startswith(
        f"fmi2DoStep returned {value}, which is not an fmi2Status"), detail
