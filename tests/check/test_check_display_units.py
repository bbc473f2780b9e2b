"""Display units as each FMI version's text says (auvtrack.check.compliance.check_units,
fmpy_problems). FMI 2.0 §2.2.7: "If the corresponding displayUnit is not defined under
<UnitDefinitions><Unit><DisplayUnit>, then displayUnit is ignored. It is an error if
displayUnit is defined in element Real, but unit is not"; FMI 3.0: displayUnit refers to a
DisplayUnit "which must exist" under the variable's Unit, and needs a unit. Before, fmpy's
validation failed an FMI 2.0 FMU for a displayUnit that is ignored, and a displayUnit
without a unit (or of an undefined unit) raised a KeyError inside fmpy that made the whole
finding "1 problem(s): None" (or "'m'"), every other problem lost."""
from __future__ import annotations

import zipfile

import fmpy

import fmu_kit
from auvtrack.check.compliance import check_fmpy_validation, check_units
from auvtrack.check.report import FAIL, PASS, WARN

UNITS2 = '<UnitDefinitions><Unit name="m"><BaseUnit m="1"/><DisplayUnit name="mm" ' \
    'factor="1000"/></Unit></UnitDefinitions>\n  <TypeDefinitions>'


def archive(tmp_path, name: str, xml: str):
    """An FMU archive holding only ``xml`` as its modelDescription.xml (enough for the
    checks of the model description)."""
    fmu = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    return fmu


def ticker(tmp_path, name: str, real: str, units: bool = True):
    """c_fmu/ticker.xml with x's <Real> element as ``real`` (and a unit m with a display
    unit mm when ``units``)."""
    xml = (fmu_kit.C_FMU / "ticker.xml").read_text()
    old = '<ScalarVariable name="x" valueReference="0" causality="output" ' \
        'variability="continuous" initial="exact">\n      <Real start="0"/>'
    assert old in xml
    xml = xml.replace(old, old.replace('<Real start="0"/>', real))
    if units:
        xml = xml.replace("<TypeDefinitions>", UNITS2, 1)
    return archive(tmp_path, name, xml)


def static(fmu):
    md = fmpy.read_model_description(str(fmu), validate=False)
    return check_fmpy_validation(fmu, md.fmiVersion), check_units(md)


def test_fmi2_a_display_unit_not_defined_is_ignored(tmp_path):
    fmu = ticker(tmp_path, "ignored", '<Real start="0" unit="m" displayUnit="km"/>')
    validation, units = static(fmu)
    assert validation.status == PASS, validation.detail
    assert units.shown() == WARN and units.detail.startswith("1 Real variable(s) without a "
                                                             "unit: k"), units.detail
    defined = ticker(tmp_path, "defined", '<Real start="0" unit="m" displayUnit="mm"/>')
    assert [r.status for r in static(defined)][0] == PASS


def test_fmi2_a_display_unit_without_a_unit_is_an_error_naming_the_variable(tmp_path):
    fmu = ticker(tmp_path, "no_unit", '<Real start="0" displayUnit="km"/>', units=False)
    validation, units = static(fmu)
    assert validation.status == PASS, validation.detail   # not "1 problem(s): None"
    assert units.status == FAIL and units.severity == "error"
    assert units.detail.startswith("display unit(s) ruled out: x (displayUnit 'km' without "
                                   "a unit)"), units.detail
    assert units.rule.startswith("FMI 2.0 §2.2.7: it is an error if displayUnit is defined "
                                 "but unit is not")


def test_other_problems_are_kept_beside_an_undefined_unit_with_a_display_unit(tmp_path):
    xml = (fmu_kit.C_FMU / "ticker.xml").read_text()
    xml = xml.replace('<Real start="0"/>', '<Real start="0" unit="m" displayUnit="km"/>', 1)
    xml = xml.replace('<Unknown index="3" dependencies=""/>', "")   # an output left out
    validation, units = static(archive(tmp_path, "both", xml))
    assert validation.status == FAIL
    assert 'The unit "m" of variable "x" (line' in validation.detail, validation.detail
    assert "ModelStructure/Outputs must have exactly one entry" in validation.detail
    assert units.status == FAIL and units.detail.startswith(
        "unit(s) not in UnitDefinitions: x (m)"), units.detail


def test_fmi3_a_display_unit_must_be_one_of_its_unit(tmp_path):
    xml = (fmu_kit.C_FMU / "fmi3" / "modelDescription.xml").read_text()
    old = '<Unit name="m"><BaseUnit m="1"/></Unit>'
    assert old in xml
    xml = xml.replace(old, '<Unit name="m"><BaseUnit m="1"/><DisplayUnit name="mm" '
                      'factor="1000"/></Unit>')
    good = archive(tmp_path, "good3", xml.replace('start="1" unit="m"',
                                                  'start="1" unit="m" displayUnit="mm"', 1))
    bad = archive(tmp_path, "bad3", xml.replace('start="1" unit="m"',
                                                'start="1" unit="m" displayUnit="km"', 1))
    assert [r.shown() for r in static(good)] == [PASS, WARN]   # WARN: gain has no unit
    validation, units = static(bad)
    assert validation.status == PASS, validation.detail
    assert units.status == FAIL and units.detail.startswith(
        "display unit(s) ruled out: x0 (displayUnit 'km' is no DisplayUnit of 'm')"), \
        units.detail
    assert units.rule.startswith("FMI 3.0 'Variable Types'")
