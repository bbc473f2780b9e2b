"""The SSP 1.0 system structure (``SystemStructure.ssd``) as plain data.

``load_ssd`` validates the file against the schema and returns the system
tree: systems (possibly nested) holding components, connectors, connections,
parameter bindings, plus the SSD's units and default experiment. It checks
what the SSD alone can tell (names, references, supported features);
``master.flatten`` turns the tree into one flat system and checks against the
FMUs come later.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlsplit
from urllib.request import url2pathname

from lxml import etree

from master.errors import MasterError
from master.package import SspSource
from master.ssv import ParameterValue, load_ssv, read_parameter_set
from master.units import BaseUnit, UnitDef
from master.xmlio import (MASTER_ANNOTATION, MASTER_NS, OSP_NS, SSC_NS, SSD_NS, SSV_NS, qname,
                          read_xml)

FMU_TYPE = "application/x-fmu-sharedlibrary"
SSP_TYPES = ("application/x-ssp-definition", "application/x-ssp-package")
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _d(local: str) -> str:
    return qname(SSD_NS, local)


def _c(local: str) -> str:
    return qname(SSC_NS, local)


@dataclass(frozen=True)
class Connector:
    """A connector of a component or system: ``kind`` is input/output/parameter/...;
    ``type`` the declared SSC type (Real, Integer, ...) or None when left to the
    FMU; ``unit`` the declared unit name of a Real, if any."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    line: int


@dataclass(frozen=True)
class Binding:
    """One ParameterBinding: its values (names already prefixed) and where it came from."""

    values: tuple[ParameterValue, ...]
    origin: str


@dataclass(frozen=True)
class Component:
    """An FMU component; ``name`` is hierarchical (``Sub.Comp``) once flattened,
    ``path`` the resolved FMU file, ``parameters`` the values of its own
    parameter bindings in binding order (later ones win). ``own_process``: the SSD asks
    (annotation ``org.auvtrack.master``, element ``OwnProcess``) that the FMU run in a
    worker process of its own, in parallel with the others."""

    name: str
    source: str
    path: Path
    connectors: tuple[Connector, ...]
    parameters: tuple[ParameterValue, ...]
    line: int
    own_process: bool = False

    def connector(self, name: str) -> Connector | None:
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class Linear:
    """ssc:LinearTransformation: target = factor * source + offset."""

    factor: float
    offset: float


@dataclass(frozen=True)
class Mapping:
    """ssc:Boolean/Integer/EnumerationMappingTransformation: ``entries`` maps
    source to target values (enumeration item names for Enumerations);
    values without an entry pass unchanged."""

    kind: str  # "Boolean", "Integer" or "Enumeration"
    entries: tuple[tuple, ...]


@dataclass(frozen=True)
class Connection:
    """One ssd:Connection as written; direction follows the connector kinds."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    transform: Linear | Mapping | None
    suppress_units: bool
    line: int

    @property
    def label(self) -> str:
        return f"{_endpoint(self.start_element, self.start_connector)} -> " \
               f"{_endpoint(self.end_element, self.end_connector)}"


@dataclass(frozen=True)
class System:
    """An ssd:System: connectors, elements (Components and Systems, in SSD
    order), connections and its own parameter bindings."""

    name: str
    connectors: tuple[Connector, ...]
    elements: tuple["Component | System", ...]
    connections: tuple[Connection, ...]
    bindings: tuple[Binding, ...]
    line: int

    def connector(self, name: str) -> Connector | None:
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class DefaultExperiment:
    """Times from ``ssd:DefaultExperiment``; ``step_size`` from its OSP annotation."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None


@dataclass(frozen=True)
class SsdDocument:
    """What ``load_ssd`` returns: the root system and the document-wide data."""

    name: str
    display: str
    system: System
    units: dict[str, UnitDef]
    experiment: DefaultExperiment


def load_ssd(source: SspSource) -> SsdDocument:
    """Read, validate and check the SSD of ``source``."""
    display = source.ssd_display
    root = read_xml(source.ssd_path, display, _d("SystemStructureDescription"))
    system = _system(root.find(_d("System")), source, display)
    return SsdDocument(root.get("name"), display, system, _units(root.find(_d("Units"))),
                       _experiment(root.find(_d("DefaultExperiment")), display))


def _system(element, source: SspSource, display: str) -> System:
    name = element.get("name")
    elements: list = []
    items = element.find(_d("Elements"))
    for e in (items if items is not None else ()):
        local = etree.QName(e).localname
        if any(x.name == e.get("name") for x in elements):
            raise MasterError(f"{display}:{e.sourceline}: duplicate element name '{e.get('name')}' "
                              f"in system '{name}'")
        if local == "System":
            elements.append(_system(e, source, display))
        elif local == "Component":
            elements.append(_component(e, source, display))
        else:
            raise MasterError(f"{display}:{e.sourceline}: ssd:{local} elements are not supported")
    connectors = _connectors(element, f"system '{name}'", display)
    return System(name, connectors, tuple(elements), _connections(element, display),
                  _bindings(element, f"system '{name}'", source, display), element.sourceline)


def _component(e, source: SspSource, display: str) -> Component:
    where = f"{display}:{e.sourceline}"
    name = e.get("name")
    kind = e.get("type", FMU_TYPE)
    if kind in SSP_TYPES:
        raise MasterError(f"{where}: component '{name}' refers to an SSP ({kind}): referenced "
                          "SSPs are not supported (write the system inline as a nested ssd:System)")
    if kind != FMU_TYPE:
        raise MasterError(f"{where}: component '{name}': type '{kind}' is not supported")
    if e.get("implementation", "any") not in ("any", "CoSimulation"):
        raise MasterError(f"{where}: component '{name}': implementation "
                          f"'{e.get('implementation')}' is not supported (only CoSimulation)")
    path = _resolve(e.get("source"), source, f"{where}: component '{name}'")
    if not path.is_file():
        raise MasterError(f"{where}: component '{name}': no such FMU: {source.display(path)}")
    bindings = _bindings(e, f"component '{name}'", source, display)
    own_process = any(a.get("type") == MASTER_ANNOTATION
                      and a.find(qname(MASTER_NS, "OwnProcess")) is not None
                      for a in e.iterfind(f"{_d('Annotations')}/{_c('Annotation')}"))
    return Component(name, e.get("source"), path, _connectors(e, f"component '{name}'", display),
                     tuple(v for b in bindings for v in b.values), e.sourceline, own_process)


def _connectors(owner, owner_label: str, display: str) -> tuple[Connector, ...]:
    connectors: list[Connector] = []
    for c in owner.iterfind(f"{_d('Connectors')}/{_d('Connector')}"):
        name = c.get("name")
        if any(x.name == name for x in connectors):
            raise MasterError(f"{display}:{c.sourceline}: {owner_label}: duplicate connector '{name}'")
        typed = next((t for t in c if t.tag in {_c(n) for n in CONNECTOR_TYPES}), None)
        kind = etree.QName(typed).localname if typed is not None else None
        if kind == "Binary":
            raise MasterError(f"{display}:{c.sourceline}: {owner_label}: connector '{name}': "
                              "ssc:Binary connectors are not supported (FMI 2.0 has no Binary)")
        unit = typed.get("unit") if kind == "Real" else None
        connectors.append(Connector(name, c.get("kind"), kind, unit, c.sourceline))
    return tuple(connectors)


def _bindings(owner, owner_label: str, source: SspSource, display: str) -> tuple[Binding, ...]:
    bindings: list[Binding] = []
    for b in owner.iterfind(f"{_d('ParameterBindings')}/{_d('ParameterBinding')}"):
        here = f"{display}:{b.sourceline}: {owner_label}: ParameterBinding"
        if b.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            raise MasterError(f"{here}: type '{b.get('type')}' is not supported")
        if b.find(_d("ParameterMapping")) is not None:
            raise MasterError(f"{here}: ssd:ParameterMapping is not supported")
        if b.get("sourceBase", "SSD") != "SSD":
            raise MasterError(f"{here}: sourceBase='{b.get('sourceBase')}' is not supported")
        inline = b.find(_d("ParameterValues"))
        href = b.get("source")
        if (inline is None) == (href is None):
            raise MasterError(f"{here}: needs either a source attribute or inline "
                              "ssd:ParameterValues (not both)")
        if inline is not None:
            pset = inline.find(qname(SSV_NS, "ParameterSet"))
            if pset is None:
                raise MasterError(f"{here}: ssd:ParameterValues holds no ssv:ParameterSet")
            found = read_parameter_set(pset, display)
        else:
            path = _resolve(href, source, here)
            found = load_ssv(path, source.display(path))
        prefix = b.get("prefix", "")
        bindings.append(Binding(tuple(ParameterValue(prefix + p.name, p.type, p.value, p.origin)
                                      for p in found), here))
    return tuple(bindings)


def _connections(system, display: str) -> tuple[Connection, ...]:
    connections: list[Connection] = []
    for c in system.iterfind(f"{_d('Connections')}/{_d('Connection')}"):
        se, sc, ee, ec = (c.get(a) for a in ("startElement", "startConnector", "endElement", "endConnector"))
        where = f"{display}:{c.sourceline}: Connection {_endpoint(se, sc)} -> {_endpoint(ee, ec)}"
        transform = None
        for t in c:
            local = etree.QName(t).localname
            if t.tag == _c("LinearTransformation"):
                transform = Linear(float(t.get("factor", "1")), float(t.get("offset", "0")))
            elif local in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                           "EnumerationMappingTransformation"):
                kind = local.removesuffix("MappingTransformation")
                transform = Mapping(kind, _map_entries(t, kind, where))
            elif local.endswith("Transformation"):
                raise MasterError(f"{where}: ssc:{local} is not supported")
        suppress = c.get("suppressUnitConversion", "false").strip() in ("true", "1")
        connections.append(Connection(se, sc, ee, ec, transform, suppress, c.sourceline))
    return tuple(connections)


def _map_entries(element, kind: str, where: str) -> tuple[tuple, ...]:
    convert = {"Boolean": lambda s: s.strip() in ("true", "1"), "Integer": lambda s: int(s.strip()),
               "Enumeration": str}[kind]
    entries = [(convert(e.get("source")), convert(e.get("target"))) for e in element
               if etree.QName(e).localname == "MapEntry"]
    sources = [s for s, _ in entries]
    if len(set(sources)) != len(sources):
        raise MasterError(f"{where}: ssc:{kind}MappingTransformation maps a source value twice")
    return tuple(entries)


def _units(element) -> dict[str, UnitDef]:
    units: dict[str, UnitDef] = {}
    for u in (element if element is not None else ()):
        b = u.find(_c("BaseUnit"))
        exps = tuple(int(b.get(k, "0")) for k in _BASE) if b is not None else (0,) * len(_BASE)
        factor = float(b.get("factor", "1")) if b is not None else 1.0
        offset = float(b.get("offset", "0")) if b is not None else 0.0
        units[u.get("name")] = UnitDef(u.get("name"), BaseUnit(exps, factor, offset), "the SSD's ssd:Units")
    return units


def _endpoint(element: str | None, connector: str) -> str:
    return f"{element}.{connector}" if element else connector


def _experiment(element, display: str) -> DefaultExperiment:
    if element is None:
        return DefaultExperiment()
    start, stop = element.get("startTime"), element.get("stopTime")
    step = None
    algo = element.find(f"{_d('Annotations')}/{_c('Annotation')}"
                        f"[@type='com.opensimulationplatform']/{qname(OSP_NS, 'Algorithm')}"
                        f"/{qname(OSP_NS, 'FixedStepAlgorithm')}")
    if algo is not None:
        text = algo.get("baseStepSize")
        try:
            step = float(text)
        except (TypeError, ValueError):
            raise MasterError(f"{display}:{algo.sourceline}: osp:FixedStepAlgorithm: "
                              f"baseStepSize {text!r} is not a number") from None
    return DefaultExperiment(None if start is None else float(start),
                             None if stop is None else float(stop), step)


def _resolve(uri: str, source: SspSource, where: str) -> Path:
    """A ``source`` URI as a file path, relative ones against the SSD's folder.

    Whatever the input (archive, folder or bare .ssd), the file must lie inside
    the SSP's root folder; symbolic links are followed before the check.
    """
    parts = urlsplit(uri)
    if parts.scheme == "file":
        path = Path(url2pathname(parts.path))
    elif parts.scheme == "":
        path = Path(os.path.normpath(source.ssd_path.parent / unquote(parts.path)))
    else:
        raise MasterError(f"{where}: source '{uri}': URI scheme '{parts.scheme}' is not supported")
    if not path.resolve().is_relative_to(source.root.resolve()):
        what = "the archive" if source.archived else f"the SSP folder {source.display_root or '.'}"
        raise MasterError(f"{where}: source '{uri}' points outside {what}")
    return path
