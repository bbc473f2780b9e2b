"""A contract's unit may come from the variable's declaredType (FMI 2.0 §2.2.7: the
TypeDefinition's values are the variable's defaults): `contract ROLE` takes it, as `units`
does. Before, a Target whose x had declaredType="Length" (unit m) failed with "'x' has unit
'', must be 'm'"."""
from __future__ import annotations

import fmpy

from auvtrack.check.compliance import check_contract
from auvtrack.check.report import FAIL, PASS
from fmus.contract import ROLES

TYPES = {"m": "Length", "m/s": "Velocity", "rad": "Angle"}


def target_xml(path, own_unit_of=()):
    """An FMI 2.0 model description of the target role's outputs, each Real with the unit
    of its declaredType only (but those in ``own_unit_of``, which carry a wrong own unit)."""
    role = ROLES["target"]
    units = "".join(f'<Unit name="{u}"/>' for u in [*TYPES, "km"])
    types = "".join(f'<SimpleType name="{t}"><Real unit="{u}"/></SimpleType>'
                    for u, t in TYPES.items())
    variables, outputs = [], []
    for i, v in enumerate(role.outputs, start=1):
        own = ' unit="km"' if v.name in own_unit_of else ""
        variables.append(f'<ScalarVariable name="{v.name}" valueReference="{i}" '
                         f'causality="output" variability="continuous" initial="exact">'
                         f'<Real declaredType="{TYPES[v.unit]}"{own} start="0"/>'
                         f'</ScalarVariable>')
        outputs.append(f'<Unknown index="{i}" dependencies=""/>')
    path.write_text(f'<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription '
                    f'fmiVersion="2.0" modelName="T" guid="{{1}}"><CoSimulation '
                    f'modelIdentifier="T"/><UnitDefinitions>{units}</UnitDefinitions>'
                    f'<TypeDefinitions>{types}</TypeDefinitions><ModelVariables>'
                    f'{"".join(variables)}</ModelVariables><ModelStructure><Outputs>'
                    f'{"".join(outputs)}</Outputs></ModelStructure></fmiModelDescription>')
    return fmpy.read_model_description(str(path), validate=False)


def test_a_unit_of_the_declared_type_meets_the_contract(tmp_path):
    result = check_contract(target_xml(tmp_path / "md.xml"), "target")
    assert result.status == PASS, result.detail


def test_the_variables_own_unit_wins_over_its_declared_type(tmp_path):
    result = check_contract(target_xml(tmp_path / "md.xml", own_unit_of=["x"]), "target")
    assert result.status == FAIL
    assert "'x' has unit 'km', must be 'm'" in result.detail, result.detail
