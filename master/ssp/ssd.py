"""The SSP 1.0/2.0 system structure (``SystemStructure.ssd``) as plain data.

``load_ssd`` validates the file against the schema of the version it declares and
returns the system tree: systems (possibly nested) holding components, signal dictionary
references, connectors, connections, parameter bindings (with their parameter mappings)
and signal dictionaries, plus the SSD's units, enumerations and default experiment. It
checks what the SSD alone can tell (names, references, supported features);
``master.ssp.flatten`` turns the tree into one flat system and checks against the FMUs come
later. A component without ``source`` (SSP 2.0: an architecture placeholder) is read as
an empty system with its connectors; a same-document ``source="#id"`` instantiates the
``ssd:System`` of that id in its place.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from urllib.parse import unquote, urlsplit
from urllib.request import url2pathname

from lxml import etree

from master.errors import MasterError
from master.ssp.package import SspSource
from master.ssp.ssb import Dictionary, load_ssb, read_dictionary
from master.ssp.ssm import load_ssm, map_values, read_mapping
from master.ssp.ssv import (ParameterValue, fmi2_type, load_ssv, parameter_set_name,
                            read_parameter_set)
from master.ssp.transforms import Linear, Mapping, first_transform
from master.ssp.units import UnitDef, read_units
from master.ssp.xmlio import (MASTER_ANNOTATION, MASTER_NS, OSP_NS, SSB_NS, SSC_NS, SSD_NS, SSM_NS,
                              SSV_NS, qname, read_xml)

FMU_TYPE = "application/x-fmu-sharedlibrary"
SSP_TYPES = ("application/x-ssp-definition", "application/x-ssp-package")
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
PARAMETER_MAPPING_TYPE = "application/x-ssp-parameter-mapping"
SIGNAL_DICTIONARY_TYPE = "application/x-ssp-signal-dictionary"
CONNECTOR_TYPES = ("Real", "Float64", "Float32", "Integer", "Int8", "UInt8", "Int16", "UInt16",
                   "Int32", "UInt32", "Int64", "UInt64", "Boolean", "String", "Enumeration",
                   "Binary", "Clock")


def _d(local: str) -> str:
    return qname(SSD_NS, local)


def _c(local: str) -> str:
    return qname(SSC_NS, local)


@dataclass(frozen=True)
class Connector:
    """A connector of a component or system: ``kind`` is input/output/parameter/...;
    ``type`` the declared type as FMI 2.0 names it (Real, Integer, ...; SSP 2.0's
    Float64 reads as Real, Int32 as Integer) or None when left to the FMU; ``unit``
    the declared unit name of a Real, if any."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    line: int


@dataclass(frozen=True)
class Binding:
    """One ParameterBinding: its values (names already prefixed and mapped), where it came
    from, and the ``name`` of its ``ssv:ParameterSet`` and, for one in an ``.ssv`` file, the
    resolved ``path`` of that file (``--parameter-set NAME`` applies it again by name)."""

    values: tuple[ParameterValue, ...]
    origin: str
    set_name: str | None = None
    path: Path | None = None


@dataclass(frozen=True)
class Component:
    """An FMU component; ``name`` is hierarchical (``Sub.Comp``) once flattened,
    ``path`` the resolved FMU file, ``parameters`` the values of its own
    parameter bindings in binding order (later ones win). ``own_process``: the SSD asks
    (annotation ``org.auvtrack.master``, element ``OwnProcess``) that the FMU run in a
    worker process of its own, in parallel with the others; ``solver``: the attributes of
    its ``Solver`` element (a Model Exchange FMU's integration, ``master.fmi.me``)."""

    name: str
    source: str
    path: Path
    connectors: tuple[Connector, ...]
    parameters: tuple[ParameterValue, ...]
    line: int
    own_process: bool = False
    solver: tuple[tuple[str, str], ...] | None = None  # Model Exchange: master:Solver's attributes
    implementation: str = "any"  # the SSD's: any, CoSimulation, ModelExchange
    bindings: tuple[Binding, ...] = ()  # its own ParameterBindings, in order ("parameters")

    def connector(self, name: str) -> Connector | None:
        return next((c for c in self.connectors if c.name == name), None)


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
class DictionaryReference:
    """An ssd:SignalDictionaryReference: a place where the signals of ``dictionary``
    (looked up in this system, then the enclosing ones) are written and read."""

    name: str
    dictionary: str
    connectors: tuple[Connector, ...]
    line: int

    def connector(self, name: str) -> Connector | None:
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class System:
    """An ssd:System: connectors, elements (Components, Systems and signal dictionary
    references, in SSD order), connections, its own parameter bindings and the signal
    dictionaries it defines."""

    name: str
    connectors: tuple[Connector, ...]
    elements: tuple["Component | System | DictionaryReference", ...]
    connections: tuple[Connection, ...]
    bindings: tuple[Binding, ...]
    line: int
    dictionaries: dict[str, Dictionary] = field(default_factory=dict)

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
    enumerations: dict[str, dict[str, int]] = field(default_factory=dict)  # name -> item -> value
    version: str = "1.0"


def load_ssd(source: SspSource) -> SsdDocument:
    """Read, validate and check the SSD of ``source``."""
    display = source.ssd_display
    root = read_xml(source.ssd_path, display, _d("SystemStructureDescription"))
    system = _system(root.find(_d("System")), source, display, ())
    return SsdDocument(root.get("name"), display, system, _units(root.find(_d("Units"))),
                       _experiment(root.find(_d("DefaultExperiment")), display),
                       read_enumerations(root.find(_d("Enumerations"))), root.get("version"))


def read_enumerations(element) -> dict[str, dict[str, int]]:
    """``ssd:Enumerations`` (or an SSV's): enumeration name -> item name -> value."""
    return {e.get("name"): {i.get("name"): int(i.get("value")) for i in e.iterfind(_c("Item"))}
            for e in (element if element is not None else ()) if e.tag == _c("Enumeration")}


def _system(element, source: SspSource, display: str, expanding: tuple[str, ...],
            name: str | None = None, extra_bindings: tuple = ()) -> System:
    name = name or element.get("name")
    elements: list = []
    items = element.find(_d("Elements"))
    for e in (items if items is not None else ()):
        local = etree.QName(e).localname
        if any(x.name == e.get("name") for x in elements):
            raise MasterError(f"{display}:{e.sourceline}: duplicate element name '{e.get('name')}' "
                              f"in system '{name}'")
        if local == "System":
            elements.append(_system(e, source, display, expanding))
        elif local == "Component":
            elements.append(_component(e, source, display, expanding))
        elif local == "SignalDictionaryReference":
            elements.append(DictionaryReference(
                e.get("name"), e.get("dictionary"),
                _connectors(e, f"signal dictionary reference '{e.get('name')}'", display),
                e.sourceline))
        else:
            raise MasterError(f"{display}:{e.sourceline}: ssd:{local} elements are not supported")
    connectors = _connectors(element, f"system '{name}'", display)
    bindings = _bindings(element, f"system '{name}'", source, display) + extra_bindings
    return System(name, connectors, tuple(elements), _connections(element, display), bindings,
                  element.sourceline, _dictionaries(element, source, display))


def _dictionaries(system, source: SspSource, display: str) -> dict[str, Dictionary]:
    found: dict[str, Dictionary] = {}
    for d in system.iterfind(f"{_d('SignalDictionaries')}/{_d('SignalDictionary')}"):
        name, href = d.get("name"), d.get("source")
        where = f"{display}:{d.sourceline}: ssd:SignalDictionary '{name}'"
        if d.get("type", SIGNAL_DICTIONARY_TYPE) != SIGNAL_DICTIONARY_TYPE:
            raise MasterError(f"{where}: type '{d.get('type')}' is not supported")
        if name in found:
            raise MasterError(f"{where}: duplicate signal dictionary name")
        inline = d.find(qname(SSB_NS, "SignalDictionary"))
        if (inline is None) == (href is None):
            raise MasterError(f"{where}: needs either a source attribute or an inline "
                              "ssb:SignalDictionary (not both)")
        if inline is not None:
            found[name] = read_dictionary(inline, name, display)
        else:
            path = _referenced_file(href, source, where)
            found[name] = load_ssb(path, name, source.display(path))
    return found


def _component(e, source: SspSource, display: str, expanding: tuple[str, ...]):
    where = f"{display}:{e.sourceline}"
    name = e.get("name")
    href = e.get("source")
    if href is None:  # SSP 2.0: no implementation; treated as an empty system
        return System(name, _connectors(e, f"component '{name}'", display), (), (),
                      _bindings(e, f"component '{name}'", source, display), e.sourceline)
    if href.startswith("#"):
        return _referenced_system(e, href[1:], source, display, expanding)
    kind = e.get("type", FMU_TYPE)
    if kind in SSP_TYPES:
        raise MasterError(f"{where}: component '{name}' refers to an SSP ({kind}): referenced "
                          "SSPs are not supported (write the system inline as a nested ssd:System)")
    if kind != FMU_TYPE:
        raise MasterError(f"{where}: component '{name}': type '{kind}' is not supported")
    implementation = e.get("implementation", "any")
    if implementation not in ("any", "CoSimulation", "ModelExchange"):
        raise MasterError(f"{where}: component '{name}': implementation "
                          f"'{implementation}' is not supported (only CoSimulation, ModelExchange)")
    path = _resolve(href, source, f"{where}: component '{name}'")
    if not path.is_file():
        raise MasterError(f"{where}: component '{name}': no such FMU: {source.display(path)}")
    bindings = _bindings(e, f"component '{name}'", source, display)
    ours = [a for a in e.iterfind(f"{_d('Annotations')}/{_c('Annotation')}")
            if a.get("type") == MASTER_ANNOTATION]
    own_process = any(a.find(qname(MASTER_NS, "OwnProcess")) is not None for a in ours)
    solver = next((tuple(sorted(x.attrib.items())) for a in ours
                   for x in a.iterfind(qname(MASTER_NS, "Solver"))), None)
    return Component(name, e.get("source"), path, _connectors(e, f"component '{name}'", display),
                     tuple(v for b in bindings for v in b.values), e.sourceline, own_process,
                     solver, implementation, bindings)


def _referenced_system(e, ident: str, source: SspSource, display: str,
                       expanding: tuple[str, ...]) -> System:
    """Component ``e`` with ``source="#ident"``: the ``ssd:System`` whose id is ``ident``,
    named after the component, the component's bindings after the system's own."""
    where = f"{display}:{e.sourceline}: component '{e.get('name')}': source '#{ident}'"
    target = next((s for s in e.getroottree().iter(_d("System")) if s.get("id") == ident), None)
    if target is None:
        raise MasterError(f"{where}: no ssd:System has id '{ident}'")
    if ident in expanding:
        raise MasterError(f"{where}: the system refers to itself")
    system = _system(target, source, display, expanding + (ident,), e.get("name"),
                     _bindings(e, f"component '{e.get('name')}'", source, display))
    for c in _connectors(e, f"component '{e.get('name')}'", display):
        if system.connector(c.name) is None:
            raise MasterError(f"{display}:{c.line}: component '{e.get('name')}': connector "
                              f"'{c.name}': the system of id '{ident}' has no such connector")
    return system


def _connectors(owner, owner_label: str, display: str) -> tuple[Connector, ...]:
    connectors: list[Connector] = []
    for c in owner.iterfind(f"{_d('Connectors')}/{_d('Connector')}"):
        name = c.get("name")
        if any(x.name == name for x in connectors):
            raise MasterError(f"{display}:{c.sourceline}: {owner_label}: duplicate connector '{name}'")
        typed = next((t for t in c if t.tag in {_c(n) for n in CONNECTOR_TYPES}), None)
        local = etree.QName(typed).localname if typed is not None else None
        where = f"{display}:{c.sourceline}: {owner_label}: connector '{name}'"
        if local == "Clock":
            raise MasterError(f"{where}: ssc:Clock connectors are not supported (clocks are "
                              "not)")
        if c.find(_c("Dimension")) is not None:
            raise MasterError(f"{where}: array connectors (ssc:Dimension) are not supported")
        if c.find(_d("Clock")) is not None:
            raise MasterError(f"{where}: clocked connectors (ssd:Clock) are not supported")
        kind = fmi2_type(local) if local else None
        unit = typed.get("unit") if kind == "Real" else None
        connectors.append(Connector(name, c.get("kind"), kind, unit, c.sourceline))
    return tuple(connectors)


def _bindings(owner, owner_label: str, source: SspSource, display: str) -> tuple[Binding, ...]:
    bindings: list[Binding] = []
    for b in owner.iterfind(f"{_d('ParameterBindings')}/{_d('ParameterBinding')}"):
        here = f"{display}:{b.sourceline}: {owner_label}: ParameterBinding"
        if b.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            raise MasterError(f"{here}: type '{b.get('type')}' is not supported")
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
            set_name, path = pset.get("name"), None
        else:
            path = _referenced_file(href, source, here)
            found = load_ssv(path, source.display(path))
            set_name = parameter_set_name(path, source.display(path))
        prefix = b.get("prefix", "")
        found = [replace(p, name=prefix + p.name) for p in found]
        mapping = b.find(_d("ParameterMapping"))
        if mapping is not None:
            found = map_values(found, _mapping(mapping, source, display, here))
        bindings.append(Binding(tuple(found), here, set_name, path))
    return tuple(bindings)


def _mapping(element, source: SspSource, display: str, here: str):
    """The entries of a binding's ``ssd:ParameterMapping`` (inline or by source)."""
    where = f"{display}:{element.sourceline}: ssd:ParameterMapping"
    if element.get("type", PARAMETER_MAPPING_TYPE) != PARAMETER_MAPPING_TYPE:
        raise MasterError(f"{where}: type '{element.get('type')}' is not supported")
    if element.get("sourceBase", "SSD") != "SSD":
        raise MasterError(f"{where}: sourceBase='{element.get('sourceBase')}' is not supported")
    inline = element.find(qname(SSM_NS, "ParameterMapping"))
    href = element.get("source")
    if (inline is None) == (href is None):
        raise MasterError(f"{where}: needs either a source attribute or an inline "
                          "ssm:ParameterMapping (not both)")
    if inline is not None:
        return read_mapping(inline, display)
    path = _referenced_file(href, source, where)
    return load_ssm(path, source.display(path))


def _connections(system, display: str) -> tuple[Connection, ...]:
    connections: list[Connection] = []
    for c in system.iterfind(f"{_d('Connections')}/{_d('Connection')}"):
        se, sc, ee, ec = (c.get(a) for a in ("startElement", "startConnector", "endElement", "endConnector"))
        where = f"{display}:{c.sourceline}: Connection {_endpoint(se, sc)} -> {_endpoint(ee, ec)}"
        if c.get("startIndices") is not None or c.get("endIndices") is not None:
            raise MasterError(f"{where}: startIndices/endIndices (array connections) are not "
                              "supported")
        transform = first_transform(c, where)
        suppress = c.get("suppressUnitConversion", "false").strip() in ("true", "1")
        connections.append(Connection(se, sc, ee, ec, transform, suppress, c.sourceline))
    return tuple(connections)


def _units(element) -> dict[str, UnitDef]:
    return read_units(element, "the SSD's ssd:Units")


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


def _referenced_file(uri: str, source: SspSource, where: str) -> Path:
    """The file a ``source`` attribute (of a binding, mapping or dictionary) names, which
    must exist: the error names the element that refers to it."""
    path = _resolve(uri, source, where)
    if not path.is_file():
        raise MasterError(f"{where}: source '{uri}': no such file: {source.display(path)}")
    return path


def _resolve(uri: str, source: SspSource, where: str) -> Path:
    """A ``source`` URI as a file path, relative ones against the SSD's folder.

    A ``file:`` URI with a relative path (``file:resources/X.fmu``) resolves against the SSD
    too, as RFC 3986 (section 5.2.2) lets a parser read a reference whose scheme is the base
    URI's own (the SSD's is ``file:``); before, it resolved against the working folder.
    A source of an archive must lie inside it (symbolic links are followed before the
    check); an SSD read from disk (a folder or a bare .ssd) may name any file, ``..``
    included, as other tools that read SSD folders allow.
    """
    parts = urlsplit(uri)
    if parts.scheme == "file" and (parts.netloc or parts.path.startswith("/")):
        path = Path(url2pathname(parts.path))
    elif parts.scheme in ("", "file"):  # file:rel/x.fmu: relative to the SSD (RFC 3986 5.2.2)
        path = Path(os.path.normpath(source.ssd_path.parent / unquote(parts.path)))
    else:
        raise MasterError(f"{where}: source '{uri}': URI scheme '{parts.scheme}' is not supported")
    if source.archived and not path.resolve().is_relative_to(source.root.resolve()):
        raise MasterError(f"{where}: source '{uri}' points outside the archive")
    return path
