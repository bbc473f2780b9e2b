"""Flattening an SSD's system tree into one system of FMU components.

Components get hierarchical names (``Sub.Comp``). Connections through system
connectors are followed to the FMU connectors at both ends; the direction of
each connection follows the connector kinds, as SSP 1.0 says (not the
start/end attribute names). Parameter bindings of systems apply to the
components they name (``Comp.var``, ``Sub.Comp.var``, after the binding's
``prefix``), after the components' own bindings, inner systems before outer
ones: the outermost binding wins.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from master.errors import MasterError
from master.ssd import Component, Connection, DefaultExperiment, Linear, Mapping, SsdDocument, System
from master.ssv import ParameterValue
from master.units import UnitDef

_SOURCE_KINDS = {"element": ("output",), "system": ("input",)}
_SINK_KINDS = {"element": ("input",), "system": ("output",)}


@dataclass(frozen=True)
class FlatConnection:
    """Data flow from FMU connector ``source`` to FMU connector ``target``
    (``(component, connector)`` each), through ``transforms`` in flow order."""

    source: tuple[str, str]
    target: tuple[str, str]
    transforms: tuple[Linear | Mapping, ...]
    suppress_units: bool
    where: str  # "file:line: Connection ..." of the SSD connection that ends at the target

    @property
    def label(self) -> str:
        return f"{'.'.join(self.source)} -> {'.'.join(self.target)}"

    # names kept from the flat model of earlier versions
    @property
    def start_element(self) -> str:
        return self.source[0]

    @property
    def start_connector(self) -> str:
        return self.source[1]

    @property
    def end_element(self) -> str:
        return self.target[0]

    @property
    def end_connector(self) -> str:
        return self.target[1]


@dataclass(frozen=True)
class SystemStructure:
    """A flat SSP system: FMU components in SSD order and their connections."""

    name: str
    display: str
    components: tuple[Component, ...]
    connections: tuple[FlatConnection, ...]
    experiment: DefaultExperiment
    units: dict[str, UnitDef]


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def flatten(doc: SsdDocument) -> SystemStructure:
    """The flat system of ``doc``."""
    components: list[Component] = []
    leaves: set[tuple[str, str]] = set()
    incoming: dict[tuple[str, str], tuple[tuple[str, str], Connection, str]] = {}
    systems: list[tuple[str, System]] = []
    display = doc.display

    def walk(system: System, path: str) -> None:
        by_name = {e.name: e for e in system.elements}
        for e in system.elements:
            if isinstance(e, System):
                walk(e, _join(path, e.name))
            else:
                name = _join(path, e.name)
                components.append(replace(e, name=name))
                leaves.update((name, c.name) for c in e.connectors)
        for conn in system.connections:
            where = f"{display}:{conn.line}: Connection {conn.label}"
            ends = [_end(system, by_name, path, element, connector, where)
                    for element, connector in ((conn.start_element, conn.start_connector),
                                               (conn.end_element, conn.end_connector))]
            roles = [role for _, role in ends]
            if roles.count("source") != 1:
                both = "outputs" if roles[0] == "source" else "inputs"
                raise MasterError(f"{where}: connects two {both} (data must flow from an output "
                                  "to an input)")
            (src, _), (dst, _) = ends if roles[0] == "source" else ends[::-1]
            if dst in incoming:
                raise MasterError(f"{where}: input '{'.'.join(dst)}' is already connected by "
                                  f"{incoming[dst][1].label}")
            incoming[dst] = (src, conn, where)
        systems.append((path, system))  # post-order: inner systems first

    walk(doc.system, "")
    flat = []
    for comp in components:
        for c in comp.connectors:
            node = (comp.name, c.name)
            if c.kind != "input":
                continue
            chain = _trace(node, incoming, leaves)
            if chain is None:
                continue
            source, hops = chain
            flat.append(FlatConnection(
                source, node, tuple(h.transform for h in reversed(hops) if h.transform is not None),
                any(h.suppress_units for h in hops), incoming[node][2]))
    components = _apply_system_bindings(components, systems)
    return SystemStructure(doc.name, display, tuple(components), tuple(flat), doc.experiment,
                           doc.units)


def _end(system: System, by_name: dict, path: str, element: str | None, connector: str,
         where: str) -> tuple[tuple[str, str], str]:
    """The node of one connection end and its role ("source" or "sink") in the data flow."""
    if element is None:
        owner, side, node = system, "system", (path, connector)
        c = system.connector(connector)
        if c is None:
            raise MasterError(f"{where}: system '{system.name}' declares no connector '{connector}'")
    else:
        owner = by_name.get(element)
        if owner is None:
            raise MasterError(f"{where}: no component '{element}' in system '{system.name}'")
        side, node = "element", (_join(path, element), connector)
        c = owner.connector(connector)
        if c is None:
            what = "system" if isinstance(owner, System) else "component"
            raise MasterError(f"{where}: {what} '{element}' declares no connector '{connector}'")
    if c.kind in ("parameter", "calculatedParameter"):
        raise MasterError(f"{where}: connections of {c.kind} connectors are not supported")
    if c.kind in _SOURCE_KINDS[side]:
        return node, "source"
    if c.kind in _SINK_KINDS[side]:
        return node, "sink"
    raise MasterError(f"{where}: a connector of kind '{c.kind}' cannot be connected")


def _trace(node, incoming, leaves):
    """Follow a component input back through system connectors to a component
    output: ``(source node, connections from the target back)``, or None."""
    hops, seen = [], {node}
    while node in incoming:
        node, conn, _ = incoming[node]
        hops.append(conn)
        if node in leaves:
            return node, hops
        if node in seen:  # pragma: no cover - a system connector cannot feed itself
            return None
        seen.add(node)
    return None


def _apply_system_bindings(components: list[Component], systems) -> list[Component]:
    extra: dict[str, list[ParameterValue]] = {c.name: [] for c in components}
    names = sorted(extra, key=len, reverse=True)
    for path, system in systems:
        for binding in system.bindings:
            for p in binding.values:
                full = _join(path, p.name)
                owner = next((n for n in names if full.startswith(n + ".")), None)
                if owner is None:
                    raise MasterError(f"{p.origin}: system '{system.name}': parameter '{p.name}' "
                                      "names no component of the system (expected Component.variable)")
                extra[owner].append(replace(p, name=full[len(owner) + 1:]))
    return [replace(c, parameters=c.parameters + tuple(extra[c.name])) for c in components]
