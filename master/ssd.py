"""The SSP 1.0 system structure (``SystemStructure.ssd``) of a flat system.

``load_ssd`` validates the file against the schema and turns it into plain
data: components with their connectors and parameter values, connections and
the default experiment. It checks what the SSD alone can tell (names,
references, supported features); checks against the FMUs come later.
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
from master.xmlio import OSP_NS, SSC_NS, SSD_NS, SSV_NS, qname, read_xml

FMU_TYPE = "application/x-fmu-sharedlibrary"
SSP_TYPES = ("application/x-ssp-definition", "application/x-ssp-package")
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


def _d(local: str) -> str:
    return qname(SSD_NS, local)


@dataclass(frozen=True)
class Connector:
    """A component connector: ``kind`` is input/output/parameter/...; ``type`` is
    the declared SSC type (Real, Integer, ...) or None when left to the FMU."""

    name: str
    kind: str
    type: str | None
    line: int


@dataclass(frozen=True)
class Component:
    """An FMU component; ``path`` is the resolved FMU file, ``parameters`` the
    values of its parameter bindings in binding order (later ones win)."""

    name: str
    source: str
    path: Path
    connectors: tuple[Connector, ...]
    parameters: tuple[ParameterValue, ...]
    line: int

    def connector(self, name: str) -> Connector | None:
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class Connection:
    """``start_element.start_connector -> end_element.end_connector``, with an
    optional linear transformation ``end = factor * start + offset``."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    factor: float | None
    offset: float | None
    line: int

    @property
    def label(self) -> str:
        return (f"{self.start_element}.{self.start_connector} -> "
                f"{self.end_element}.{self.end_connector}")


@dataclass(frozen=True)
class DefaultExperiment:
    """Times from ``ssd:DefaultExperiment``; ``step_size`` from its OSP annotation."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None


@dataclass(frozen=True)
class SystemStructure:
    """A flat SSP system: what ``load_ssd`` returns."""

    name: str
    display: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    experiment: DefaultExperiment


def load_ssd(source: SspSource) -> SystemStructure:
    """Read, validate and check the SSD of ``source``."""
    display = source.ssd_display
    root = read_xml(source.ssd_path, display, _d("SystemStructureDescription"))
    system = root.find(_d("System"))
    where = f"{display}:{system.sourceline}: system '{system.get('name')}'"
    if system.find(_d("ParameterBindings")) is not None:
        raise MasterError(f"{where}: parameter bindings on a system are not supported yet")
    components = _components(system, source, display)
    connections = _connections(system, components, display)
    return SystemStructure(root.get("name"), display, components, connections,
                           _experiment(root.find(_d("DefaultExperiment")), display))


def _components(system, source: SspSource, display: str) -> tuple[Component, ...]:
    components: list[Component] = []
    elements = system.find(_d("Elements"))
    for e in (elements if elements is not None else ()):
        where = f"{display}:{e.sourceline}"
        local = etree.QName(e).localname
        if local == "System":
            raise MasterError(f"{where}: ssd:System '{e.get('name')}': "
                              "nested systems are not supported yet")
        if local != "Component":
            raise MasterError(f"{where}: ssd:{local} elements are not supported yet")
        name = e.get("name")
        kind = e.get("type", FMU_TYPE)
        if kind in SSP_TYPES:
            raise MasterError(f"{where}: component '{name}' refers to an SSP ({kind}): "
                              "nested systems are not supported yet")
        if kind != FMU_TYPE:
            raise MasterError(f"{where}: component '{name}': type '{kind}' is not supported")
        if any(c.name == name for c in components):
            raise MasterError(f"{where}: duplicate component name '{name}'")
        path = _resolve(e.get("source"), source, f"{where}: component '{name}'")
        if not path.is_file():
            raise MasterError(f"{where}: component '{name}': no such FMU: {source.display(path)}")
        components.append(Component(
            name, e.get("source"), path, _connectors(e, name, display),
            _parameters(e, name, source, display), e.sourceline))
    return tuple(components)


def _connectors(component, component_name: str, display: str) -> tuple[Connector, ...]:
    connectors: list[Connector] = []
    for c in component.iterfind(f"{_d('Connectors')}/{_d('Connector')}"):
        name = c.get("name")
        if any(x.name == name for x in connectors):
            raise MasterError(f"{display}:{c.sourceline}: component '{component_name}': "
                              f"duplicate connector '{name}'")
        typed = next((t for t in c if t.tag in {qname(SSC_NS, n) for n in CONNECTOR_TYPES}), None)
        kind = etree.QName(typed).localname if typed is not None else None
        connectors.append(Connector(name, c.get("kind"), kind, c.sourceline))
    return tuple(connectors)


def _parameters(component, name: str, source: SspSource, display: str) -> tuple[ParameterValue, ...]:
    values: list[ParameterValue] = []
    for b in component.iterfind(f"{_d('ParameterBindings')}/{_d('ParameterBinding')}"):
        where = f"{display}:{b.sourceline}: component '{name}': ParameterBinding"
        if b.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            raise MasterError(f"{where}: type '{b.get('type')}' is not supported")
        if b.find(_d("ParameterMapping")) is not None:
            raise MasterError(f"{where}: ssd:ParameterMapping is not supported yet")
        if b.get("sourceBase", "SSD") != "SSD":
            raise MasterError(f"{where}: sourceBase='{b.get('sourceBase')}' is not supported yet")
        inline = b.find(_d("ParameterValues"))
        href = b.get("source")
        if (inline is None) == (href is None):
            raise MasterError(f"{where}: needs either a source attribute or inline "
                              "ssd:ParameterValues (not both)")
        if inline is not None:
            pset = inline.find(qname(SSV_NS, "ParameterSet"))
            if pset is None:
                raise MasterError(f"{where}: ssd:ParameterValues holds no ssv:ParameterSet")
            found = read_parameter_set(pset, display)
        else:
            path = _resolve(href, source, where)
            found = load_ssv(path, source.display(path))
        prefix = b.get("prefix", "")
        values.extend(ParameterValue(prefix + p.name, p.type, p.value, p.origin) for p in found)
    return tuple(values)


def _connections(system, components: tuple[Component, ...], display: str) -> tuple[Connection, ...]:
    by_name = {c.name: c for c in components}
    connections: list[Connection] = []
    for c in system.iterfind(f"{_d('Connections')}/{_d('Connection')}"):
        se, sc, ee, ec = (c.get(a) for a in ("startElement", "startConnector", "endElement", "endConnector"))
        label = f"{_endpoint(se, sc)} -> {_endpoint(ee, ec)}"
        where = f"{display}:{c.sourceline}: Connection {label}"
        if se is None or ee is None:
            raise MasterError(f"{where}: system-level connectors are not supported yet")
        for element, connector in ((se, sc), (ee, ec)):
            comp = by_name.get(element)
            if comp is None:
                raise MasterError(f"{where}: no component '{element}'")
            if comp.connector(connector) is None:
                raise MasterError(f"{where}: component '{element}' declares no connector '{connector}'")
        factor = offset = None
        for t in c:
            local = etree.QName(t).localname
            if t.tag == qname(SSC_NS, "LinearTransformation"):
                factor, offset = float(t.get("factor", "1")), float(t.get("offset", "0"))
            elif local.endswith("Transformation"):
                raise MasterError(f"{where}: ssc:{local} is not supported yet")
        connections.append(Connection(se, sc, ee, ec, factor, offset, c.sourceline))
    return tuple(connections)


def _endpoint(element: str | None, connector: str) -> str:
    return f"{element}.{connector}" if element else connector


def _experiment(element, display: str) -> DefaultExperiment:
    if element is None:
        return DefaultExperiment()
    start, stop = element.get("startTime"), element.get("stopTime")
    step = None
    algo = element.find(f"{_d('Annotations')}/{qname(SSC_NS, 'Annotation')}"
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
    """A ``source`` URI as a file path, relative ones against the SSD's folder."""
    parts = urlsplit(uri)
    if parts.scheme == "file":
        path = Path(url2pathname(parts.path))
    elif parts.scheme == "":
        path = Path(os.path.normpath(source.ssd_path.parent / unquote(parts.path)))
    else:
        raise MasterError(f"{where}: source '{uri}': URI scheme '{parts.scheme}' is not supported")
    if source.archived and not path.is_relative_to(source.root):
        raise MasterError(f"{where}: source '{uri}' points outside the archive")
    return path
