"""Write the paper scenario as SSP 1.0 files: ``python -m auvtrack.ssd [ROOT]`` writes
ROOT/<variant>/ for every variant of ``auvtrack.scenario.VARIANTS`` (default ROOT: ssp/).

Connectors come from the interface contract (``fmus.contract``), units from ``fmus.units``,
components, connections and values from ``auvtrack.scenario``. The default experiment
carries the OSP annotation with the macro step, which both our master and libcosim read.
"""
from __future__ import annotations

import sys
from pathlib import Path
from xml.etree import ElementTree as ET

from auvtrack import scenario
from auvtrack.paths import SSP_SOURCES
from fmus.contract import REAL, ROLES
from fmus.units import BASE_UNITS
from master.ssp.xmlio import MASTER_ANNOTATION, MASTER_NS

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "mst": MASTER_NS,
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

SSD_NAME = "SystemStructure.ssd"


def _q(tag: str) -> str:
    prefix, local = tag.split(":")
    return f"{{{NS[prefix]}}}{local}"


def _sub(parent, tag, **attrib):
    return ET.SubElement(parent, _q(tag), {k: str(v) for k, v in attrib.items()})


def _value_element(parent, value):
    if isinstance(value, bool):
        _sub(parent, "ssv:Boolean", value=str(value).lower())
    elif isinstance(value, int):
        _sub(parent, "ssv:Integer", value=value)
    else:
        _sub(parent, "ssv:Real", value=repr(float(value)))


def parameter_set(name: str, values: dict) -> ET.Element:
    """An ``ssv:ParameterSet`` element holding ``values``."""
    pset = ET.Element(_q("ssv:ParameterSet"), version="1.0", name=name)
    params = _sub(pset, "ssv:Parameters")
    for pname, value in values.items():
        _value_element(_sub(params, "ssv:Parameter", name=pname), value)
    return pset


def fmu_models(variant: str = "paper") -> dict[str, str]:
    """Instance name -> FMU model name (resources/<model>.fmu) of an SSP variant."""
    return {name: scenario.VARIANTS[variant].get(name, name) for name in scenario.COMPONENTS}


def system_structure(variant: str = "paper") -> ET.Element:
    """The paper scenario's SystemStructureDescription (``variant`` picks the FMUs)."""
    models = fmu_models(variant)
    root = ET.Element(_q("ssd:SystemStructureDescription"), version="1.0", name=scenario.NAME)
    system = _sub(root, "ssd:System", name="AUVTargetTracking",
                  description="AUV tracking a moving underwater target (paper, section V)")
    elements = _sub(system, "ssd:Elements")
    roles = {role.instance: role for role in ROLES.values()}
    units = set()
    for name in scenario.COMPONENTS:
        role = roles[name]
        comp = _sub(elements, "ssd:Component", name=name,
                    type="application/x-fmu-sharedlibrary",
                    source=f"resources/{models[name]}.fmu")
        connectors = _sub(comp, "ssd:Connectors")
        for var in role.inputs + role.outputs:
            conn = _sub(connectors, "ssd:Connector", name=var.name, kind=var.causality)
            attrs = {"unit": var.unit} if var.type == REAL and var.unit else {}
            _sub(conn, f"ssc:{var.type}", **attrs)
            units.update(attrs.values())
        bindings = []
        if name in scenario.INLINE_PARAMETERS:
            bindings.append(None)
        if name == "Vehicle":
            bindings.append(scenario.INITIAL_CONDITIONS_FILE)
        if bindings:
            pbs = _sub(comp, "ssd:ParameterBindings")
            for source in bindings:
                if source is None:
                    values = _sub(_sub(pbs, "ssd:ParameterBinding"), "ssd:ParameterValues")
                    values.append(parameter_set("paper", scenario.INLINE_PARAMETERS[name]))
                else:
                    _sub(pbs, "ssd:ParameterBinding", source=source)
        if name in scenario.OWN_PROCESS.get(variant, ()):
            annotation = _sub(_sub(comp, "ssd:Annotations"), "ssc:Annotation",
                              type=MASTER_ANNOTATION)
            _sub(annotation, "mst:OwnProcess")
    connections = _sub(system, "ssd:Connections")
    for a, ac, b, bc in scenario.CONNECTIONS:
        _sub(connections, "ssd:Connection", startElement=a, startConnector=ac,
             endElement=b, endConnector=bc)
    unit_defs = _sub(root, "ssd:Units")
    for unit in sorted(units):
        _sub(_sub(unit_defs, "ssc:Unit", name=unit), "ssc:BaseUnit",
             **{k: e for k, e in BASE_UNITS[unit].items()})
    experiment = _sub(root, "ssd:DefaultExperiment", startTime=repr(scenario.START_TIME),
                      stopTime=repr(scenario.STOP_TIME))
    annotation = _sub(_sub(experiment, "ssd:Annotations"), "ssc:Annotation",
                      type="com.opensimulationplatform")
    _sub(_sub(annotation, "osp:Algorithm"), "osp:FixedStepAlgorithm",
         baseStepSize=repr(scenario.STEP_SIZE))
    return root


def _serialize(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def files(variant: str = "paper") -> dict[str, bytes]:
    """File name -> content of every file of a variant's SSP folder."""
    return {
        SSD_NAME: _serialize(system_structure(variant)),
        scenario.INITIAL_CONDITIONS_FILE: _serialize(
            parameter_set("initial_conditions", scenario.INITIAL_CONDITIONS)),
    }


def write(root: Path = SSP_SOURCES) -> None:
    """Write every variant's folder under ``root`` (default: the project's ssp/)."""
    for variant in scenario.VARIANTS:
        folder = root / variant
        folder.mkdir(parents=True, exist_ok=True)
        for name, content in files(variant).items():
            (folder / name).write_bytes(content)


if __name__ == "__main__":
    write(Path(sys.argv[1]) if len(sys.argv) > 1 else SSP_SOURCES)
