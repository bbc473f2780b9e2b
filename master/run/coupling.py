"""Connections checked against the FMUs: what flows from which variable to which.

Each flat connection becomes a ``Link`` from an FMU output (or calculated parameter,
local or constant) to an FMU input (or parameter) with one conversion, composed of (in
this order, as SSP 1.0 says) the automatic unit conversion between the connectors' units
and the connection's transformations: ``None``, ``(factor, offset)`` for Reals, or a dict
for Integer, Boolean and Enumeration values (values without an entry pass unchanged).
Enumerations of different types are mapped by item name, Integers and Enumerations by
value. A link into a parameter is ``init_only``: it is set during initialization (FMI 2.0
lets a parameter be set then, not later).
"""

from __future__ import annotations

from dataclasses import dataclass

from fmpy.model_description import ModelVariable

from master.errors import MasterError
from master.fmi.model import FmuModel
from master.ssp.flatten import FlatConnection, SystemStructure
from master.ssp.ssd import Component
from master.ssp.transforms import Linear, Mapping
from master.ssp.units import UnitDef, conversion, fmu_units, variable_unit

_KIND_CAUSALITY = {"input": ("input",), "output": ("output",), "parameter": ("parameter",),
                   "calculatedParameter": ("calculatedParameter",), "local": ("local",),
                   "inout": ("input", "output"), "constant": ("output", "local"),
                   "unspecified": ("input", "output", "parameter", "calculatedParameter", "local")}
_SOURCE_CAUSALITIES = ("output", "calculatedParameter", "local")
_TARGET_CAUSALITIES = ("input", "parameter")
_NUMBERED = ("Integer", "Enumeration")  # connected by value
_MAPPING_TYPES = {"Boolean": ("Boolean",), "Integer": ("Integer", "Enumeration"),
                  "Enumeration": ("Enumeration",)}


@dataclass(frozen=True)
class Link:
    """``target = convert(source)`` between component indices and FMU variables."""

    source: int
    source_var: ModelVariable
    target: int
    target_var: ModelVariable
    convert: tuple[float, float] | dict | None
    label: str
    init_only: bool = False  # into a parameter: set during initialization only


def couple(system: SystemStructure, models: list[FmuModel], given=frozenset()
           ) -> tuple[list[Link], list[str]]:
    """The links of ``system`` (``models[i]`` belongs to component ``i``) and warnings:
    FMU inputs that neither a connection feeds nor ``given`` (``(index, name)`` of the
    variables that get a start value) sets."""
    index = {c.name: i for i, c in enumerate(system.components)}
    for comp, model in zip(system.components, models):
        _check_connectors(system, comp, model)
    for (element, connector), declared, where in system.carried:
        var = models[index[element]].variables[connector]  # there: connectors are checked
        if declared != var.type and not {declared, var.type} <= set(_NUMBERED):
            raise MasterError(f"{where}: declared {declared} but it carries the {var.type} "
                              f"'{element}.{connector}'")
    units = [fmu_units(m.description) for m in models]
    links = [_link(system, conn, index, models, units) for conn in system.connections]
    return links, unconnected_warnings(system, models, links, given)


def unconnected_warnings(system: SystemStructure, models: list[FmuModel], links: list[Link],
                         given=frozenset()) -> list[str]:
    """A warning for each FMU input that no link feeds and no start value in ``given`` sets."""
    fed = {(link.target, link.target_var.name) for link in links} | set(given)
    return [f"component '{comp.name}': input '{v.name}' is not connected (it keeps its "
            "start value)"
            for i, (comp, model) in enumerate(zip(system.components, models))
            for v in model.description.modelVariables
            if v.causality == "input" and (i, v.name) not in fed]


def _link(system: SystemStructure, conn: FlatConnection, index: dict[str, int],
          models: list[FmuModel], units: list[dict[str, UnitDef]]) -> Link:
    where = conn.where if conn.where.endswith(conn.label) else f"{conn.where} ({conn.label})"
    ends = []
    for (element, connector), allowed in ((conn.source, _SOURCE_CAUSALITIES),
                                          (conn.target, _TARGET_CAUSALITIES)):
        model = models[index[element]]
        var = model.variables.get(connector)
        if var is None:
            raise MasterError(f"{where}: the FMU of component '{element}' ({model.display}) "
                              f"has no variable '{connector}'")
        if var.causality not in allowed:
            raise MasterError(f"{where}: '{element}.{connector}' must be an {' or '.join(allowed)} "
                              f"(its causality is '{var.causality}')")
        ends.append(var)
    src, dst = ends
    if src.type != dst.type and not {src.type, dst.type} <= set(_NUMBERED):
        raise MasterError(f"{where}: type mismatch: {src.type} -> {dst.type}")
    convert = None
    if src.type == "Real" and len(conn.stages) > 1:
        convert = _staged_conversion(system, conn, index, models, units, src, dst, where)
    else:
        if src.type == "Real" and not conn.suppress_units:
            convert = _unit_conversion(system, conn, index, models, units, where)
        if src.type == dst.type == "Enumeration" and not any(
                isinstance(t, Mapping) and t.kind == "Enumeration" for t in conn.transforms):
            convert = _enumeration_map(src, dst, where)
        for t in conn.transforms:
            convert = _compose(convert, t, src, dst, where)
    return Link(index[conn.source[0]], src, index[conn.target[0]], dst, convert, conn.label,
                dst.causality == "parameter")


def _unit_conversion(system, conn, index, models, units, where):
    (su, sd), (tu, td) = (_unit(system, end, index, models, units) for end in (conn.source, conn.target))
    return conversion(sd, td, su, tu, where)


def _staged_conversion(system, conn, index, models, units, src, dst, where):
    """The conversion of a Real connection through system connectors that declare units
    (``conn.stages``): each stretch converts from the unit it starts in to the one it ends
    in, then applies its transformations, so an offset on the way counts in the unit of the
    connector it leads into. Conversions with no transformation between them are made in
    one (as from the first unit to the last)."""
    (su, sd), (tu, td) = (_unit(system, end, index, models, units) for end in (conn.source, conn.target))
    fallback = {**units[index[conn.target[0]]], **units[index[conn.source[0]]]}

    def convert(a, b):
        return conversion(a[1], b[1], a[0], b[0], where)

    convert_value, here, start = None, (su, sd), (su, sd)
    for stage in conn.stages:
        end = (tu, td) if stage.unit is None else (
            stage.unit, system.units.get(stage.unit) or fallback.get(stage.unit))
        if stage.suppress_units:  # the value enters this stretch as the number it is
            convert_value = _then(convert_value, convert(here, start))
            here = end
        elif stage.transforms:
            convert_value = _then(convert_value, convert(here, end))
            here = end
        for t in stage.transforms:
            convert_value = _compose(convert_value, t, src, dst, where)
        start = end
    return _then(convert_value, convert(here, (tu, td)))


def _then(first, second):
    """The linear conversion ``second`` after ``first`` (None: none)."""
    if second is None:
        return first
    if first is None:
        return second
    return (second[0] * first[0], second[0] * first[1] + second[1])


def _unit(system: SystemStructure, end: tuple[str, str], index, models, units):
    """The unit name of a connector end (the SSD's declaration, else the FMU's) and its definition."""
    i = index[end[0]]
    declared = system.components[i].connector(end[1]).unit
    name = declared or variable_unit(models[i].variables[end[1]])
    if name is None:
        return None, None
    found = system.units.get(name) if declared else units[i].get(name)
    return name, found or units[i].get(name) or system.units.get(name)


def _enumeration_map(src: ModelVariable, dst: ModelVariable, where: str) -> dict | None:
    a, b = src.declaredType, dst.declaredType
    if a is None or b is None or a.name == b.name and _items(a) == _items(b):
        return None
    target = {name: value for value, name in _items(b)}
    mapping = {}
    for value, name in _items(a):
        if name not in target:
            raise MasterError(f"{where}: enumeration item '{name}' of type '{a.name}' has no "
                              f"counterpart in type '{b.name}'")
        mapping[value] = target[name]
    return None if all(k == v for k, v in mapping.items()) else mapping


def _named_entries(entries: dict, src: ModelVariable, dst: ModelVariable, where: str) -> dict:
    values = []
    for var, names in ((src, entries.keys()), (dst, entries.values())):
        known = {name: value for value, name in _items(var.declaredType)} if var.declaredType else {}
        for name in names:
            if name not in known:
                raise MasterError(f"{where}: ssc:EnumerationMappingTransformation: '{name}' is not "
                                  f"an item of '{var.name}'s enumeration type")
        values.append(known)
    return {values[0][s]: values[1][t] for s, t in entries.items()}


def _items(declared) -> list[tuple[int, str]]:
    return [(int(item.value), item.name) for item in declared.items]


def _compose(convert, t: Linear | Mapping, src: ModelVariable, dst: ModelVariable, where: str):
    var_type = src.type
    if isinstance(t, Linear):
        if var_type != "Real":
            raise MasterError(f"{where}: ssc:LinearTransformation needs Real connectors, not {var_type}")
        f, o = convert if convert is not None else (1.0, 0.0)
        return (t.factor * f, t.factor * o + t.offset)
    if var_type not in _MAPPING_TYPES[t.kind]:
        raise MasterError(f"{where}: ssc:{t.kind}MappingTransformation needs "
                          f"{' or '.join(_MAPPING_TYPES[t.kind])} connectors, not {var_type}")
    entries = dict(t.entries)
    if t.kind == "Enumeration":  # item names of the source type -> item names of the target type
        convert = None  # the entries replace the mapping by name
        entries = _named_entries(entries, src, dst, where)
    if convert is None:
        return entries
    return {k: entries.get(v, v) for k, v in convert.items()} | {
        k: v for k, v in entries.items() if k not in convert}


def _check_connectors(system: SystemStructure, comp: Component, model: FmuModel) -> None:
    for c in comp.connectors:
        where = f"{system.display}:{c.line}: component '{comp.name}': connector '{c.name}'"
        var = model.variables.get(c.name)
        if var is None:
            raise MasterError(f"{where}: the FMU ({model.display}) has no variable '{c.name}'")
        if c.type is not None and c.type != var.type and not {c.type, var.type} <= set(_NUMBERED):
            raise MasterError(f"{where}: declared {c.type} but the FMU variable is {var.type}")
        if c.kind == "constant" and var.variability != "constant":
            raise MasterError(f"{where}: kind 'constant' but the FMU variable's variability is "
                              f"'{var.variability}'")
        if var.causality not in _KIND_CAUSALITY.get(c.kind, ()):
            raise MasterError(f"{where}: kind '{c.kind}' does not match the FMU variable's "
                              f"causality '{var.causality}'")
        fmu_unit = variable_unit(var) if var.type == "Real" else None
        if c.unit and fmu_unit and c.unit != fmu_unit:
            ours, theirs = system.units.get(c.unit), fmu_units(model.description).get(fmu_unit)
            if ours is None or theirs is None or ours.base != theirs.base:
                raise MasterError(f"{where}: declared unit '{c.unit}' but the FMU variable's "
                                  f"unit is '{fmu_unit}'")
