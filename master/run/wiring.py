"""The data exchange plan: connectors and links resolved to value references and slots.

Every exchanged value lives in one slot of a flat list. Reading fills the
slots of each FMU's read connectors (outputs, parameters, unconnected inputs)
with one get call per FMU and type; writing converts each link's source slot
into its input's slot and sets the inputs of an FMU and type with one set
call. Names are resolved here, once; the stepping loop only sees value
references and slot numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

from master.fmi.model import FmuModel
from master.run.coupling import Link
from master.ssp.flatten import SystemStructure

# the FMI 2.0 get/set families, and FMI 3.0's Binary (hexadecimal text, ``master.fmi.fmi3``)
ACCESS_TYPES = ("Real", "Integer", "Boolean", "String", "Binary")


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
class Input:
    """A connected input: component ``index``, its slot, and the link feeding it."""

    index: int
    type: str
    vr: int
    slot: int
    source_slot: int
    source_index: int
    convert: tuple[float, float] | dict | None
    label: str
    init_only: bool = False  # a parameter: set during initialization, not while stepping


@dataclass(frozen=True)
class WriteGroup:
    """Set inputs ``vrs`` of component ``index`` (family ``type``) from ``sources``
    slots through ``converts`` (None when no input of the group converts), into ``slots``."""

    index: int
    type: str
    vrs: tuple[int, ...]
    sources: tuple[int, ...]
    slots: tuple[int, ...]
    converts: tuple | None


@dataclass(frozen=True)
class Column:
    """A recorded connector: CSV column ``name``, the slot it reads, its FMU variable type
    (FMI 2.0's names, and UInt64 for an FMI 3.0 UInt64: ``FmuModel.recorded_type``)."""

    name: str
    slot: int
    type: str


@dataclass(frozen=True)
class Wiring:
    reads: tuple[ReadGroup, ...]
    inputs: tuple[Input, ...]
    columns: tuple[Column, ...]
    slot_count: int

    @property
    def stepped(self) -> tuple[Input, ...]:
        """The inputs set after every step (all but the init-only parameters)."""
        return tuple(i for i in self.inputs if not i.init_only)

    @property
    def writes(self) -> tuple[WriteGroup, ...]:
        return write_groups(self.stepped)

    def slot_of(self, index: int, vr: int, var_type: str) -> int | None:
        """The slot of a connector of component ``index``, if it is exchanged."""
        t = access_type(var_type)
        for g in self.reads:
            if g.index == index and g.type == t and vr in g.vrs:
                return g.first + g.vrs.index(vr)
        return next((i.slot for i in self.inputs if i.index == index and i.vr == vr and i.type == t), None)


def write_groups(inputs) -> tuple[WriteGroup, ...]:
    """The inputs grouped per component and type family, in the order given."""
    groups: dict[tuple[int, str], list[Input]] = {}
    for i in inputs:
        groups.setdefault((i.index, i.type), []).append(i)
    result = []
    for (index, kind), members in groups.items():
        converts = tuple(m.convert for m in members)
        result.append(WriteGroup(index, kind, tuple(m.vr for m in members),
                                 tuple(m.source_slot for m in members), tuple(m.slot for m in members),
                                 None if all(c is None for c in converts) else converts))
    return tuple(result)


def wire(system: SystemStructure, models: list[FmuModel], links: list[Link]) -> Wiring:
    """Plan the exchange. ``models[i]`` belongs to component ``i``."""
    fed = {(link.target, link.target_var.name): link for link in links}
    slot = 0
    slot_of: dict[tuple[int, str], int] = {}
    reads = []
    for i, (comp, model) in enumerate(zip(system.components, models)):
        for t in ACCESS_TYPES:
            names = [c.name for c in comp.connectors if (i, c.name) not in fed
                     and access_type(model.variables[c.name].type) == t]
            if names:
                reads.append(ReadGroup(i, t, tuple(model.variables[n].valueReference for n in names), slot))
                for n in names:
                    slot_of[(i, n)] = slot
                    slot += 1
    inputs = []
    for i, (comp, model) in enumerate(zip(system.components, models)):
        for t in ACCESS_TYPES:
            for c in comp.connectors:
                link = fed.get((i, c.name))
                if link is None or access_type(link.target_var.type) != t:
                    continue
                inputs.append(Input(i, t, link.target_var.valueReference, slot,
                                    slot_of[(link.source, link.source_var.name)], link.source,
                                    link.convert, link.label, link.init_only))
                slot_of[(i, c.name)] = slot
                slot += 1
    columns = tuple(Column(f"{comp.name}.{c.name}", slot_of[(i, c.name)],
                           model.recorded_type(model.variables[c.name]))
                    for i, (comp, model) in enumerate(zip(system.components, models))
                    for c in comp.connectors)
    return Wiring(tuple(reads), tuple(inputs), columns, slot)
