"""The interface contract is the single source: the SSP files, the FMUs' model
descriptions and docs/interface.md must all agree with it."""
from __future__ import annotations

from pathlib import Path

import fmpy
import pytest
from lxml import etree

from auvtrack import scenario, ssd
from fmus.build import SLAVES, model_role
from fmus.contract import ROLES, markdown

ROOT = Path(__file__).resolve().parents[2]
SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"


@pytest.mark.parametrize("variant", list(scenario.VARIANTS))
def test_committed_ssp_files_are_generated_from_the_scenario(variant):
    for name, content in ssd.files(variant).items():
        committed = (ROOT / "ssp" / variant / name).read_bytes()
        assert committed == content, f"ssp/{variant}/{name} is stale: run python -m auvtrack.ssd"


def test_docs_interface_is_generated_from_the_contract():
    assert (ROOT / "docs" / "interface.md").read_text() == markdown(), \
        "docs/interface.md is stale: run python -m fmus.contract > docs/interface.md"


@pytest.mark.parametrize("name, xsd", [
    ("SystemStructure.ssd", "SystemStructureDescription.xsd"),
    (scenario.INITIAL_CONDITIONS_FILE, "SystemStructureParameterValues.xsd"),
])
def test_ssp_files_validate_against_the_ssp_1_0_schema(name, xsd):
    schema = etree.XMLSchema(etree.parse(str(SCHEMA_DIR / xsd)))
    doc = etree.parse(str(ROOT / "ssp" / "paper" / name))
    assert schema.validate(doc), schema.error_log


def test_ssd_connectors_are_the_contract():
    ns = {"ssd": ssd.NS["ssd"]}
    root = etree.parse(str(ROOT / "ssp" / "paper" / "SystemStructure.ssd"))
    roles = {r.instance: r for r in ROLES.values()}
    components = root.findall(".//ssd:Component", ns)
    assert [c.get("name") for c in components] == list(scenario.COMPONENTS)
    for comp in components:
        role = roles[comp.get("name")]
        got = [(c.get("name"), c.get("kind"), etree.QName(c[0]).localname, c[0].get("unit"))
               for c in comp.findall("ssd:Connectors/ssd:Connector", ns)]
        want = [(v.name, v.causality, v.type, v.unit or None) for v in role.inputs + role.outputs]
        assert got == want


def test_every_contract_input_is_connected_once():
    ends = [(b, bc) for _, _, b, bc in scenario.CONNECTIONS]
    assert len(ends) == len(set(ends))
    for role in ROLES.values():
        for var in role.inputs:
            assert (role.instance, var.name) in ends, f"{role.instance}.{var.name} unconnected"


def test_built_fmus_declare_the_contract_with_units(build_dir):
    for model in SLAVES:
        role = ROLES[model_role(model)]
        md = fmpy.read_model_description(str(build_dir / "fmus" / f"{model}.fmu"))
        variables = {v.name: v for v in md.modelVariables}
        for var in role.inputs + role.outputs:
            v = variables[var.name]
            assert (v.causality, v.type) == (var.causality, var.type)
            assert (v.unit or "") == var.unit
            assert v.description
        for v in md.modelVariables:
            assert v.description, f"{role.instance}.{v.name} has no description"
            if v.type == "Real" and v.causality == "parameter":
                assert v.unit is not None, f"{role.instance}.{v.name} has no unit"
        outputs = {u.variable.name: u.dependencies for u in md.outputs}
        assert set(outputs) == {v.name for v in role.outputs}
        assert all(deps == [] for deps in outputs.values())     # no direct feedthrough


def test_built_fmus_pass_fmpy_validation(build_dir):
    for model in SLAVES:
        problems = fmpy.validation.validate_fmu(str(build_dir / "fmus" / f"{model}.fmu"))
        assert problems == [], (model, problems)
