"""Flattening an SSD's system tree into one system of FMU components.

Components get hierarchical names (``Sub.Comp``). Connections through system
connectors and signal dictionaries are followed to the FMU connectors at both ends; the
direction of each connection follows the connector kinds, as SSP says (not the
start/end attribute names), with SSP's table of allowed connections: data flows from an
element's output, local, calculatedParameter or constant, or a system's own input or
parameter, to an element's input or parameter, or a system's own output (inout and
unspecified take the role the other end leaves); a parameter is fed by parameters only.
A signal dictionary entry is one signal shared by every reference to that dictionary.

Parameter bindings of systems apply to what they name (``Comp.var``, ``Sub.Comp.var``,
after the binding's ``prefix``): a component's variable, or a system's own connector
(``Sub.conn``, or ``conn`` at the binding's own system; SSP: "all kinds of system
connectors can be parameterized"), whose value then sets every FMU variable that the
connector feeds (through the connections' transformations). They apply after the
components' own bindings, inner systems before outer ones: the outermost binding wins.
A variable that a bound system connector feeds takes the connector's value whatever
binds the variable itself, at any level, as OMSimulator does (its import_export_parameters
tests: addP.k1 bound to 10, fed by k_cref = 30 -> 30): the connection is the variable's
data flow (SSP allows one connection into an element's parameter), a binding only its
start value; the connectors' own values keep the outermost-wins order among themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from master.errors import MasterError
from master.ssp.ssd import (Component, Connection, DefaultExperiment, DictionaryReference,
                            SsdDocument, System)
from master.ssp.ssv import ParameterValue
from master.ssp.transforms import Linear, Mapping, apply
from master.ssp.units import UnitDef

# data-flow roles of connector kinds, seen from the connection (SSP's "Allowed Connections")
_SOURCE_KINDS = {"element": ("output", "local", "calculatedParameter", "constant"),
                 "system": ("input", "parameter", "structuralParameter")}
_SINK_KINDS = {"element": ("input", "parameter", "structuralParameter"),
               "system": ("output", "calculatedParameter", "local", "constant")}
_EITHER_KINDS = ("inout", "unspecified")
# kinds whose values are parameters: such a sink takes only such a source
_PARAMETER_KINDS = ("parameter", "structuralParameter", "calculatedParameter", "constant")


@dataclass(frozen=True)
class Stage:
    """A stretch of a flat connection that ends at a system connector declaring a unit
    (``unit``), or, the last one (``unit`` None), at the FMU target: the value is converted
    from the unit where the stretch starts to ``unit`` (unless ``suppress_units``), then
    transformed by ``transforms``, as each SSD connection converts, then transforms. A system
    connector without a unit is transparent: it belongs to the stretch it lies in."""

    unit: str | None
    transforms: tuple[Linear | Mapping, ...]
    suppress_units: bool


@dataclass(frozen=True)
class FlatConnection:
    """Data flow from FMU connector ``source`` to FMU connector ``target``
    (``(component, connector)`` each), through ``transforms`` in flow order."""

    source: tuple[str, str]
    target: tuple[str, str]
    transforms: tuple[Linear | Mapping, ...]
    suppress_units: bool
    where: str  # "file:line: Connection ..." of the SSD connection that ends at the target
    stages: tuple[Stage, ...] = ()  # the units on the way (empty: one stretch, as above)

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
    """A flat SSP system: FMU components in SSD order and their connections; ``carried``:
    ``(FMU connector, declared type, "file:line: ...")`` of each typed system connector or
    signal dictionary entry that a component's variable flows into (each to be checked
    against that variable's type)."""

    name: str
    display: str
    components: tuple[Component, ...]
    connections: tuple[FlatConnection, ...]
    experiment: DefaultExperiment
    units: dict[str, UnitDef]
    enumerations: dict[str, dict[str, int]] = field(default_factory=dict)
    carried: tuple[tuple[tuple[str, str], str, str], ...] = ()


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def flatten(doc: SsdDocument) -> SystemStructure:
    """The flat system of ``doc``."""
    components: list[Component] = []
    leaves: set[tuple[str, str]] = set()
    incoming: dict[tuple[str, str], tuple[tuple[str, str], Connection, str]] = {}
    systems: list[tuple[str, System]] = []
    typed: dict[tuple[str, str], tuple[str, str]] = {}  # node -> (declared type, where)
    declared_units: dict[tuple[str, str], str] = {}  # system connector node -> its unit
    display = doc.display

    def walk(system: System, path: str, scopes: tuple) -> None:
        scopes = ((path, system.dictionaries),) + scopes  # innermost first
        by_name = {e.name: e for e in system.elements}
        typed.update(((path, c.name), (c.type, f"{display}:{c.line}: system '{system.name}': "
                                       f"connector '{c.name}'"))
                     for c in system.connectors if c.type is not None)
        declared_units.update(((path, c.name), c.unit) for c in system.connectors if c.unit)
        buses = {}
        for e in system.elements:
            if isinstance(e, System):
                walk(e, _join(path, e.name), scopes)
            elif isinstance(e, DictionaryReference):
                buses[e.name] = _bus(e, scopes, display, typed)
            else:
                name = _join(path, e.name)
                components.append(replace(e, name=name))
                leaves.update((name, c.name) for c in e.connectors)
        for conn in system.connections:
            where = f"{display}:{conn.line}: Connection {conn.label}"
            ends = [_end(system, by_name, buses, path, element, connector, where)
                    for element, connector in ((conn.start_element, conn.start_connector),
                                               (conn.end_element, conn.end_connector))]
            src, dst = _direction(ends, where)
            if dst in incoming:
                what = "signal" if dst[0].startswith("#") else "input"
                raise MasterError(f"{where}: {what} '{_node_label(dst)}' is already connected by "
                                  f"{incoming[dst][1].label}")
            incoming[dst] = (src, conn, where)
        systems.append((path, system))  # post-order: inner systems first

    walk(doc.system, "", ())
    flat = []
    for node in (n for n in incoming if n in leaves):
        chain = _trace(node, incoming, leaves)
        if chain is None:
            continue
        source, hops = chain
        flat.append(FlatConnection(
            source, node, tuple(h.transform for h in reversed(hops) if h.transform is not None),
            any(h.suppress_units for h in hops), incoming[node][2],
            _stages(node, incoming, leaves, declared_units)))
    order = {(c.name, k.name): i for i, (c, k) in
             enumerate((c, k) for c in components for k in c.connectors)}
    flat.sort(key=lambda f: order[f.target])
    components = _apply_system_bindings(components, systems, incoming, leaves)
    carried = [(chain[0], *typed[node]) for node in typed
               if (chain := _trace(node, incoming, leaves)) is not None]
    return SystemStructure(doc.name, display, tuple(components), tuple(flat), doc.experiment,
                           doc.units, doc.enumerations, tuple(carried))


def _bus(ref: DictionaryReference, scopes, display: str, typed: dict
         ) -> dict[str, tuple[str, str]]:
    """connector name -> the signal node (``#path/dictionary``, entry) of a dictionary
    reference, the dictionary looked up from the innermost system outwards; each node's
    entry type is noted in ``typed`` (node -> (type, where))."""
    what = f"signal dictionary reference '{ref.name}'"
    path, found = next(((p, d[ref.dictionary]) for p, d in scopes if ref.dictionary in d),
                       (None, None))
    if found is None:
        raise MasterError(f"{display}:{ref.line}: {what}: no signal dictionary "
                          f"'{ref.dictionary}' in this system or an enclosing one")
    nodes = {}
    for c in ref.connectors:
        where = f"{display}:{c.line}: {what}: connector '{c.name}'"
        entry = found.entries.get(c.name)
        if entry is None:
            raise MasterError(f"{where}: dictionary '{ref.dictionary}' ({found.origin}) has no "
                              "such entry")
        if c.type is not None and c.type != entry:
            raise MasterError(f"{where}: declared {c.type}, the dictionary entry is {entry}")
        nodes[c.name] = (f"#{_join(path, ref.dictionary)}", c.name)
        typed[nodes[c.name]] = (entry, f"{found.origin}: entry '{c.name}' of signal dictionary "
                                       f"'{ref.dictionary}'")
    return nodes


def _node_label(node: tuple[str, str]) -> str:
    return f"{node[0][1:]}.{node[1]}" if node[0].startswith("#") else ".".join(n for n in node if n)


def _end(system: System, by_name: dict, buses: dict, path: str, element: str | None,
         connector: str, where: str) -> tuple[tuple[str, str], str, str]:
    """One connection end: its node, its role ("source", "sink" or "either") in the data
    flow, and its kind."""
    if element is None:
        side, node = "system", (path, connector)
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
            what = {System: "system", DictionaryReference: "signal dictionary reference"}.get(
                type(owner), "component")
            raise MasterError(f"{where}: {what} '{element}' declares no connector '{connector}'")
        if isinstance(owner, DictionaryReference):
            node = buses[element][connector]
    if c.kind in _SOURCE_KINDS[side]:
        return node, "source", c.kind
    if c.kind in _SINK_KINDS[side]:
        return node, "sink", c.kind
    if c.kind in _EITHER_KINDS:
        return node, "either", c.kind
    raise MasterError(f"{where}: a connector of kind '{c.kind}' cannot be connected")


def _direction(ends, where: str) -> tuple[tuple[str, str], tuple[str, str]]:
    """(source node, sink node) of a connection's two ends, checked against SSP's table."""
    roles = [e[1] for e in ends]
    if roles[0] == "either":
        roles[0] = {"source": "sink", "sink": "source"}.get(roles[1], "source")
    if roles[1] == "either":
        roles[1] = "sink" if roles[0] == "source" else "source"
    if roles.count("source") != 1:
        both = "outputs" if roles[0] == "source" else "inputs"
        raise MasterError(f"{where}: connects two {both} (data must flow from an output "
                          "to an input)")
    src, dst = ends if roles[0] == "source" else ends[::-1]
    if dst[2] in _PARAMETER_KINDS and src[2] not in _PARAMETER_KINDS + _EITHER_KINDS:
        raise MasterError(f"{where}: {_article(src[2])} {src[2]} connector cannot feed "
                          f"{_article(dst[2])} {dst[2]} connector "
                          "(parameters take parameters, calculated parameters or constants)")
    return src[0], dst[0]


def _article(word: str) -> str:
    """'a' or 'an' before ``word`` (a connector kind) in a message."""
    return "an" if word[:1] in "aeiou" else "a"


def _trace(node, incoming, leaves):
    """Follow a component input (or a system connector or signal) back through system
    connectors to a component output: ``(source node, connections from ``node`` back)``,
    or None."""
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


def _stages(node, incoming, leaves, declared_units) -> tuple[Stage, ...]:
    """The stretches of the flat connection into ``node``, split at the system connectors on
    the way that declare a unit (``declared_units``), in flow order."""
    steps = []  # (connection, the node it flows into), from the target back
    while True:
        source, conn, _ = incoming[node]
        steps.append((conn, node))
        if source in leaves:
            break
        node = source
    stages, transforms, suppress = [], [], False
    for i, (conn, into) in enumerate(reversed(steps)):
        if conn.transform is not None:
            transforms.append(conn.transform)
        suppress = suppress or conn.suppress_units
        if i < len(steps) - 1 and into in declared_units:
            stages.append(Stage(declared_units[into], tuple(transforms), suppress))
            transforms, suppress = [], False
    stages.append(Stage(None, tuple(transforms), suppress))
    return tuple(stages)


def _apply_system_bindings(components: list[Component], systems, incoming, leaves
                           ) -> list[Component]:
    """The components with the systems' bindings appended to their own: first the values
    bound to their variables (inner systems first), then the values of the bound system
    connectors that feed them (inner systems first), so that a connection from a system
    connector wins over any binding of the variable it feeds (see the module)."""
    extra: dict[str, list[ParameterValue]] = {c.name: [] for c in components}
    fed: dict[str, list[ParameterValue]] = {c.name: [] for c in components}
    names = sorted(extra, key=len, reverse=True)
    connectors = {(path, c.name) for path, system in systems for c in system.connectors}
    connector_units = {(path, c.name): c.unit for path, system in systems
                       for c in system.connectors if c.unit}
    feeds: dict[tuple[str, str], list[tuple[tuple[str, str], Connection]]] = {}
    for dst, (src, conn, _) in incoming.items():
        feeds.setdefault(src, []).append((dst, conn))
    for path, system in systems:
        for binding in system.bindings:
            for p in binding.values:
                full = _join(path, p.name)
                owner = next((n for n in names if full.startswith(n + ".")), None)
                node = full.rpartition(".")[::2]
                if owner is None and node not in connectors:
                    raise MasterError(f"{p.origin}: system '{system.name}': parameter '{p.name}' "
                                      "names no component variable or system connector of the "
                                      "system (expected Component.variable or a connector)")
                if owner is not None:  # punning: a name may set both, as SSP says
                    extra[owner].append(replace(p, name=full[len(owner) + 1:]))
                if node in connectors:
                    # the value's unit: its own (ssv:Real unit), else the connector's
                    start = p if p.unit else replace(p, unit=connector_units.get(node),
                                                     unit_def=None)
                    for (comp, var), value, transformed, suppressed in _downstream(
                            node, p, feeds, leaves):
                        unit = {"unit": None, "unit_def": None} if suppressed else {}
                        fed[comp].append(replace(start, name=var, value=value, transformed=(
                            start.transformed or transformed), **unit))
    return [replace(c, parameters=c.parameters + tuple(extra[c.name]) + tuple(fed[c.name]))
            for c in components]


def _downstream(node, p: ParameterValue, feeds, leaves):
    """The FMU connectors that system connector ``node`` feeds, each with ``p``'s value
    through the transformations on the way, whether one changed it, and whether a
    connection on the way suppresses unit conversion."""
    found, todo = [], [(node, p.value, (), False, False)]
    while todo:
        here, value, seen, transformed, suppressed = todo.pop()
        for dst, conn in feeds.get(here, ()):
            if dst in seen:  # pragma: no cover - a connector cannot feed itself
                continue
            try:
                v = apply(conn.transform, value) if conn.transform is not None else value
            except (TypeError, ValueError):
                raise MasterError(f"{p.origin}: parameter '{p.name}': the transformation of "
                                  f"connection {conn.label} cannot apply to the ssv:{p.type} "
                                  f"value {p.value!r}") from None
            changed = transformed or conn.transform is not None
            quiet = suppressed or conn.suppress_units
            if dst in leaves:
                found.append((dst, v, changed, quiet))
            else:
                todo.append((dst, v, seen + (dst,), changed, quiet))
    return sorted(found)
