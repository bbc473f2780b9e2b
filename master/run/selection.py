"""Which variables a run records: the SSD's connectors, or those matching globs.

Variables are named ``Component.variable``; a glob (``fnmatch`` syntax, case
sensitive) may match any FMU variable, connector or not. Columns come in
component order; within a component its connectors (SSD order), then its
other variables (model description order). Variables that are not exchanged
get extra slots after the exchange slots and are read only when a row is
recorded.
"""

from __future__ import annotations

from fnmatch import fnmatchcase

from master.errors import MasterError
from master.fmi.model import FmuModel
from master.run.wiring import ACCESS_TYPES, Column, ReadGroup, Wiring, access_type
from master.ssp.flatten import SystemStructure


def select_columns(patterns: list[str], system: SystemStructure, models: list[FmuModel],
                   wiring: Wiring) -> tuple[tuple[Column, ...], tuple[ReadGroup, ...]]:
    """The recorded columns and the extra read groups they need."""
    if not patterns:
        return wiring.columns, ()
    used = [False] * len(patterns)

    def wanted(name: str) -> bool:
        hits = [fnmatchcase(name, p) for p in patterns]
        for j, hit in enumerate(hits):
            used[j] = used[j] or hit
        return any(hits)

    by_name = {c.name: c for c in wiring.columns}
    columns: list[Column] = []
    extra: dict[tuple[int, str], list] = {}
    for i, (comp, model) in enumerate(zip(system.components, models)):
        connectors = {c.name for c in comp.connectors}
        for c in comp.connectors:
            if wanted(f"{comp.name}.{c.name}"):
                columns.append(by_name[f"{comp.name}.{c.name}"])
        for v in model.description.modelVariables:
            if v.name in connectors or v.causality == "independent" or v.type not in (*ACCESS_TYPES, "Enumeration"):
                continue
            if wanted(f"{comp.name}.{v.name}"):
                extra.setdefault((i, access_type(v.type)), []).append(v)
                columns.append(Column(f"{comp.name}.{v.name}", -1,  # slot set below
                                      model.recorded_type(v)))
    for p, hit in zip(patterns, used):
        if not hit:
            raise MasterError(f"--record '{p}': matches no variable (variables are named "
                              "Component.variable)")
    slot, groups, slots = wiring.slot_count, [], {}
    for (i, t), variables in extra.items():
        groups.append(ReadGroup(i, t, tuple(v.valueReference for v in variables), slot))
        for v in variables:
            slots[f"{system.components[i].name}.{v.name}"] = slot
            slot += 1
    return tuple(Column(c.name, slots.get(c.name, c.slot), c.type) for c in columns), tuple(groups)
