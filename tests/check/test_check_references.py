"""ModelStructure's references to the variables (compliance.reference_problems), checked in the
XML before fmpy reads it. Before, an FMI 2.0 index out of range or an FMI 3.0 value
reference that no variable has was "cannot be read: list index out of range" (or a bare
number) under FMI 2.0's zip rule, and index="0" passed (fmpy reads it as the last variable)."""
from __future__ import annotations

import zipfile

import pytest

import fmu_kit
from auvtrack.check.compliance import check_fmu, check_model_description
from auvtrack.check.report import FAIL, SKIP

TICKER = (fmu_kit.C_FMU / "ticker.xml").read_text()
TYPES3 = (fmu_kit.C_FMU / "fmi3" / "modelDescription.xml").read_text()


def archive(tmp_path, xml: str):
    fmu = tmp_path / "X.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    return fmu


def edited(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("xml, said", [
    (edited(TICKER, '<Unknown index="3" dependencies=""/>', '<Unknown index="9" dependencies=""/>'),
     r"<Unknown> (line 34): index 9: not 1 .. 4"),
    (edited(TICKER, '<Unknown index="3" dependencies=""/>', '<Unknown index="0" dependencies=""/>'),
     r"<Unknown> (line 34): index 0: not 1 .. 4"),
    (edited(TICKER, '<Unknown index="2" dependencies=""/>', '<Unknown index="2" dependencies="1 7"/>'),
     r"<Unknown> (line 33): dependencies 7: not 1 .. 4"),
])
def test_fmi2_indices_that_name_no_variable(tmp_path, xml, said):
    result, _, _ = check_model_description(archive(tmp_path, xml))
    assert result.status == FAIL and said in result.detail, result.detail
    assert result.rule.startswith("FMI 2.0 §2.2.8")


def test_index_zero_is_an_error_and_the_static_checks_still_run(tmp_path):
    xml = edited(TICKER, '<Unknown index="3" dependencies=""/>', '<Unknown index="0" dependencies=""/>')
    report = check_fmu(archive(tmp_path, xml))
    shown = {r.name: r.status for r in report.results}
    assert shown["model description"] == FAIL and not report.passed
    assert shown["fmpy validation"] != SKIP and shown["units"] != SKIP


@pytest.mark.parametrize("old, new, said", [
    ('<Output valueReference="8" dependencies=""/>', '<Output valueReference="99" dependencies=""/>',
     "<Output> (line 100): valueReference 99: no variable has it"),
    ('<Output valueReference="10" dependencies="9"/>', '<Output valueReference="10" dependencies="9 98"/>',
     "<Output> (line 101): dependencies 98: no variable has it"),
    ('name="k" valueReference="2"', 'name="k" valueReference="1"',
     'valueReference 1 is already that of the variable at line 27'),
])
def test_fmi3_value_references_that_name_no_variable_or_two(tmp_path, old, new, said):
    result, _, _ = check_model_description(archive(tmp_path, edited(TYPES3, old, new)))
    assert result.status == FAIL and said in result.detail, result.detail
    assert result.rule.startswith("FMI 3.0 'Model Structure'")


@pytest.mark.parametrize("xml", [TICKER, TYPES3])
def test_valid_model_descriptions_refer_to_what_is_there(tmp_path, xml):
    result, md, _ = check_model_description(archive(tmp_path, xml))
    assert md is not None and "bad references" not in result.detail
