"""The data exchange plan: SSD connectors and connections resolved to FMU value references.

Every exchanged value lives in one slot of a flat list. Reading fills the
slots of each FMU's connectors with one get call per FMU and type; writing
copies each connection's source slot (linearly transformed if the SSD says
so) into the end connector's slot and sets all inputs of an FMU and type with
one set call. Names are resolved here, once; the stepping loop only sees
value references and slot numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

from master.errors import MasterError
from master.model import FmuModel
from master.ssd import Component, Connection, SystemStructure

ACCESS_TYPES = ("Real", "Integer", "Boolean", "String")  # the FMI 2.0 get/set families
_KIND_CAUSALITY = {"input": ("input",), "output": ("output",), "parameter": ("parameter",),
                   "calculatedParameter": ("calculatedParameter",), "inout": ("input", "output")}


def access_type(var_type: str) -> str:
    """The FMI get/set family of a variable type (Enumerations go through Integer)."""
    return "Integer" if var_type == "Enumeration" else var_type


@dataclass(frozen=True)
class ReadGroup:
    """Get ``vrs`` of component ``index`` with the ``type`` family into slots ``first``...``first+len(vrs)``."""

    index: int
    type: str
    vrs: tuple[int, ...]
    first: int


@dataclass(frozen=True)
class WriteGroup:
    """Set input ``vrs`` of component ``index`` from ``sources`` slots, into slots ``first``...

    ``transforms`` holds ``(factor, offset)`` per input when any connection of
    the group has a linear transformation, else None.
    """

    index: int
    type: str
    vrs: tuple[int, ...]
    sources: tuple[int, ...]
    first: int
    transforms: tuple[tuple[float, float], ...] | None


@dataclass(frozen=True)
class Column:
    """A recorded connector: CSV column ``name``, the slot it reads, its FMU variable type."""

    name: str
    slot: int
    type: str


@dataclass(frozen=True)
class Wiring:
    reads: tuple[ReadGroup, ...]
    writes: tuple[WriteGroup, ...]
    columns: tuple[Column, ...]
    links: tuple[tuple[str, int], ...]  # (connection label, end slot), for initialization reports
    slot_count: int


def wire(system: SystemStructure, models: list[FmuModel]) -> Wiring:
    """Check the SSD against the FMUs and plan the exchange. ``models[i]`` belongs to component ``i``."""
    index = {c.name: i for i, c in enumerate(system.components)}
    incoming: dict[tuple[int, str], Connection] = {}
    for conn in system.connections:
        _check_connection(system, conn, index, models)
        key = (index[conn.end_element], conn.end_connector)
        if key in incoming:
            raise MasterError(f"{system.display}:{conn.line}: Connection {conn.label}: input "
                              f"'{conn.end_element}.{conn.end_connector}' is already connected "
                              f"by {incoming[key].label}")
        incoming[key] = conn
    for comp, model in zip(system.components, models):
        _check_connectors(system, comp, model)

    slot = 0
    slot_of: dict[tuple[int, str], int] = {}
    reads = []
    for i, (comp, model) in enumerate(zip(system.components, models)):
        for t in ACCESS_TYPES:
            names = [c.name for c in comp.connectors if (i, c.name) not in incoming
                     and access_type(model.variables[c.name].type) == t]
            if names:
                reads.append(ReadGroup(i, t, tuple(model.variables[n].valueReference for n in names), slot))
                for n in names:
                    slot_of[(i, n)] = slot
                    slot += 1
    writes = []
    for i, (comp, model) in enumerate(zip(system.components, models)):
        for t in ACCESS_TYPES:
            conns = [incoming[(i, c.name)] for c in comp.connectors if (i, c.name) in incoming
                     and access_type(model.variables[c.name].type) == t]
            if not conns:
                continue
            sources = tuple(slot_of[(index[c.start_element], c.start_connector)] for c in conns)
            transforms = None
            if any(c.factor is not None for c in conns):
                transforms = tuple((1.0, 0.0) if c.factor is None else (c.factor, c.offset) for c in conns)
            writes.append(WriteGroup(i, t, tuple(model.variables[c.end_connector].valueReference
                                                 for c in conns), sources, slot, transforms))
            for c in conns:
                slot_of[(i, c.end_connector)] = slot
                slot += 1
    columns = tuple(Column(f"{comp.name}.{c.name}", slot_of[(i, c.name)], model.variables[c.name].type)
                    for i, (comp, model) in enumerate(zip(system.components, models))
                    for c in comp.connectors)
    links = tuple((c.label, slot_of[(index[c.end_element], c.end_connector)]) for c in system.connections)
    return Wiring(tuple(reads), tuple(writes), columns, links, slot)


def _check_connection(system: SystemStructure, conn: Connection, index: dict[str, int],
                      models: list[FmuModel]) -> None:
    where = f"{system.display}:{conn.line}: Connection {conn.label}"
    ends = []
    for element, connector, causality in ((conn.start_element, conn.start_connector, "output"),
                                          (conn.end_element, conn.end_connector, "input")):
        model = models[index[element]]
        var = model.variables.get(connector)
        if var is None:
            raise MasterError(f"{where}: the FMU of component '{element}' ({model.display}) "
                              f"has no variable '{connector}'")
        if var.causality != causality:
            role = "start" if causality == "output" else "end"
            raise MasterError(f"{where}: {role} '{element}.{connector}' must be an {causality} "
                              f"(its causality is '{var.causality}')")
        ends.append(var)
    if ends[0].type != ends[1].type:
        raise MasterError(f"{where}: type mismatch: {ends[0].type} -> {ends[1].type}")
    if conn.factor is not None and ends[0].type != "Real":
        raise MasterError(f"{where}: ssc:LinearTransformation needs Real connectors, not {ends[0].type}")


def _check_connectors(system: SystemStructure, comp: Component, model: FmuModel) -> None:
    for c in comp.connectors:
        where = f"{system.display}:{c.line}: component '{comp.name}': connector '{c.name}'"
        var = model.variables.get(c.name)
        if var is None:
            raise MasterError(f"{where}: the FMU ({model.display}) has no variable '{c.name}'")
        if c.type is not None and c.type != var.type:
            raise MasterError(f"{where}: declared {c.type} but the FMU variable is {var.type}")
        if var.causality not in _KIND_CAUSALITY.get(c.kind, ()):
            raise MasterError(f"{where}: kind '{c.kind}' does not match the FMU variable's "
                              f"causality '{var.causality}'")
