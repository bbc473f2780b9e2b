"""Start values for FMU variables: SSD parameter bindings, then user overrides.

Both resolve to ``StartValue`` records, checked against the FMU's model
description (name, type, settable before initialization), in the order they
are to be set: later ones win.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from fmpy.model_description import ModelVariable

from master.errors import MasterError
from master.fmi.model import FmuModel
from master.ssp.flatten import SystemStructure
from master.ssp.package import SspSource
from master.ssp.ssv import ParameterValue, load_ssv, parameter_set_name
from master.ssp.units import conversion, fmu_units, variable_unit

# SSV value type -> FMU variable types it may set
_ACCEPTS = {"Real": ("Real",), "Integer": ("Integer", "Enumeration", "Real"),
            "Boolean": ("Boolean",), "String": ("String",),
            "Enumeration": ("Enumeration", "Integer")}


# the values each integer type holds: FMI 1.0 and 2.0 Integers (and Enumerations) are C
# ints of 32 bits; FMI 3.0 has sized types and sets Enumerations as Int64
_INTEGER_RANGES = {**{f"Int{n}": (-2 ** (n - 1), 2 ** (n - 1) - 1) for n in (8, 16, 32, 64)},
                   **{f"UInt{n}": (0, 2 ** n - 1) for n in (8, 16, 32, 64)}}


def integer_range(model: FmuModel, var: ModelVariable) -> tuple[str, int, int] | None:
    """(type name, lowest, highest) of the values an Integer or Enumeration variable of
    ``model`` can take (a larger number would be cut to its low bits on the way into the
    FMU); None for the other types."""
    if var.type not in ("Integer", "Enumeration"):
        return None
    if model.scalars is None:
        return ("Integer (32 bits)", *_INTEGER_RANGES["Int32"])
    kind = model.scalars[var.valueReference][0]  # FMI 3.0: the variable's own type
    kind = kind if kind in _INTEGER_RANGES else "Int64"
    return (kind, *_INTEGER_RANGES[kind])


def check_integer(value: int, limits: tuple[str, int, int] | None) -> int:
    """``value`` if ``limits`` (``integer_range``) allow it; else ValueError."""
    if limits is not None and not limits[1] <= value <= limits[2]:
        raise ValueError(f"{value} is out of the range of its type, {limits[0]}: "
                         f"{limits[1]} .. {limits[2]}")
    return value


@dataclass(frozen=True)
class StartValue:
    """Value ``value`` for variable ``variable`` of component number ``index``."""

    index: int
    variable: ModelVariable
    value: float | int | bool | str


def not_settable_reason(var: ModelVariable, fmi_version: str = "2.0") -> str | None:
    """Why ``var`` may not be set before initialization, or None: FMI 2.0's (and 3.0's)
    rules, or FMI 1.0's for a variable of an FMI 1.0 FMU (``fmi_version``)."""
    if var.variability == "constant":
        return "it is a constant"
    if fmi_version == "1.0":
        # FMI 1.0: an input or any variable with a start value (SSP: "variables eligible
        # for parameterization are those with: either causality = "input" or a start value
        # for FMI 1.0"), an output with start="1" fixed="true" included
        if var.causality == "input" or var.start is not None:
            return None
        return f"an FMI 1.0 {var.causality} variable without a start value"
    if var.causality == "independent":
        return "it is the independent variable"
    if var.causality in ("parameter", "input") or var.initial in ("exact", "approx"):
        return None
    return f"causality '{var.causality}' with initial '{var.initial or 'calculated'}' is computed by the FMU"


def binding_values(system: SystemStructure, models: list[FmuModel]) -> list[StartValue]:
    """The parameter bindings of every component, checked against its FMU."""
    return [bound_value(i, p, f"{p.origin}: component '{comp.name}': parameter '{p.name}'",
                        system, models)
            for i, comp in enumerate(system.components) for p in comp.parameters]


def bound_value(i: int, p: ParameterValue, where: str, system: SystemStructure,
                models: list[FmuModel]) -> StartValue:
    """Parameter ``p`` bound to component number ``i`` (its name relative to the component)
    as the start value of that FMU's variable, checked, in the variable's unit."""
    comp, model = system.components[i], models[i]
    var = model.variables.get(p.name)
    if var is None:
        raise MasterError(f"{where}: the FMU ({model.display}) has no such variable")
    value = _start_value(i, var, p, where, system.enumerations, model.fmi_version)
    return _in_variable_unit(value, p, comp, model, system, where)


def _in_variable_unit(value: StartValue, p: ParameterValue, comp, model: FmuModel,
                      system: SystemStructure, where: str) -> StartValue:
    """``value`` converted from the unit of ``p`` (an ssv:Real's ``unit``) to the unit of
    the variable it sets: the component connector's declared unit, else the FMU's. No
    conversion when either has none or they are the same."""
    if p.unit is None or value.variable.type != "Real":
        return value
    connector = comp.connector(value.variable.name)
    declared = connector.unit if connector is not None else None
    target = declared or variable_unit(value.variable)
    if target is None or target == p.unit:
        return value
    fmu = fmu_units(model.description)
    source_def = p.unit_def or system.units.get(p.unit) or fmu.get(p.unit)
    target_def = (system.units.get(target) if declared else fmu.get(target)) or \
        fmu.get(target) or system.units.get(target)
    factor_offset = conversion(source_def, target_def, p.unit, target, where)
    if factor_offset is None:
        return value
    if p.transformed:
        raise MasterError(f"{where}: the value is in '{p.unit}' and the variable in "
                          f"'{target}', and a transformation on its way changed it: the "
                          "master does not order a unit conversion and a transformation for "
                          "parameter values (give the value in the variable's unit, or set "
                          'suppressUnitConversion="true")')
    factor, offset = factor_offset
    return replace(value, value=factor * value.value + offset)


def _start_value(index: int, var: ModelVariable, p: ParameterValue, where: str,
                 enumerations: dict[str, dict[str, int]], fmi_version: str) -> StartValue:
    """Parameter ``p`` as the start value of ``var`` (of an FMI ``fmi_version`` FMU),
    checked (type, settable)."""
    if var.type not in _ACCEPTS[p.type]:
        raise MasterError(f"{where}: an ssv:{p.type} value cannot set a {var.type} variable")
    reason = not_settable_reason(var, fmi_version)
    if reason:
        raise MasterError(f"{where}: cannot be set ({reason})")
    if p.type == "Enumeration":
        return StartValue(index, var, enumeration_value(p, var, where, enumerations))
    return StartValue(index, var, float(p.value) if var.type == "Real" else p.value)


def enumeration_value(p: ParameterValue, var: ModelVariable, where: str,
                      enumerations: dict[str, dict[str, int]]) -> int:
    """An ``ssv:Enumeration`` value as the number ``var`` takes: the item of that name in
    the FMU's enumeration type (an Enumeration variable) or in the SSD's enumeration the
    value names (``name``); else the value as a number."""
    text = str(p.value).strip()
    items = ({i.name: int(i.value) for i in var.declaredType.items}
             if var.type == "Enumeration" and var.declaredType is not None
             else enumerations.get(p.enumeration, {}))
    if text in items:
        return items[text]
    try:
        return int(text)
    except ValueError:
        known = ", ".join(items) or "none declared"
        raise MasterError(f"{where}: '{text}' is not an item of the enumeration "
                          f"(items: {known}) nor a number") from None


def resolve_name(key: str, system: SystemStructure, models: list[FmuModel],
                 where: str) -> tuple[int, ModelVariable]:
    """``Component.variable`` (hierarchical component names allowed) to (index, variable)."""
    names = [c.name for c in system.components]
    matches = [n for n in names if key.startswith(n + ".")]
    if not matches:
        if "." not in key:
            raise MasterError(f"{where}: expected Component.variable")
        raise MasterError(f"{where}: no component '{key.split('.', 1)[0]}'")
    comp_name = max(matches, key=len)
    i = names.index(comp_name)
    var_name = key[len(comp_name) + 1:]
    var = models[i].variables.get(var_name)
    if var is None:
        raise MasterError(f"{where}: component '{comp_name}' has no variable '{var_name}'")
    return i, var


def find_parameter_sets(source: SspSource) -> dict[str, list[Path]]:
    """The .ssv files of the SSP (its root folder and below) by parameter set name."""
    found: dict[str, list[Path]] = {}
    for path in sorted(source.root.rglob("*.ssv")):
        name = parameter_set_name(path, source.display(path))
        found.setdefault(name, []).append(path)
    return found


def named_set_values(names: list[str], source: SspSource, system: SystemStructure,
                     models: list[FmuModel]) -> list[StartValue]:
    """The parameter sets called ``names`` (``ssv:ParameterSet name``), in the order given.

    A set that ParameterBindings of components hold (inline, or the ``.ssv`` file a binding's
    ``source`` names) applies again to each of those components, as its binding did (names
    relative to the component, after the binding's prefix and mapping): e.g. the paper SSP's
    ``initial_conditions``, bound to the Vehicle, or its inline sets ``paper``; Ecos's
    ``--parameterSet NAME`` chooses sets so. Any other ``.ssv`` file of the SSP (anywhere under
    its root) of that name holds ``Component.variable`` names."""
    if not names:
        return []
    available = find_parameter_sets(source)
    values = []
    for name in names:
        bound = [(i, b) for i, comp in enumerate(system.components) for b in comp.bindings
                 if b.set_name == name]
        bound_files = {b.path.resolve() for _, b in bound if b.path is not None}
        paths = [p for p in available.get(name, []) if p.resolve() not in bound_files]
        if not paths and not bound:
            known = ", ".join(sorted(set(available) | {
                b.set_name for c in system.components for b in c.bindings if b.set_name}))
            raise MasterError(f"--parameter-set '{name}': the SSP has no parameter set of that "
                              f"name (it has: {known or 'none'})")
        if len(paths) > 1:
            raise MasterError(f"--parameter-set '{name}': ambiguous, defined by "
                              f"{', '.join(source.display(p) for p in paths)}")
        values += [bound_value(i, p, f"--parameter-set '{name}': {p.origin}: component "
                               f"'{system.components[i].name}': parameter '{p.name}'",
                               system, models)
                   for i, binding in bound for p in binding.values]
        for path in paths:
            for p in load_ssv(path, source.display(path)):
                where = f"{p.origin}: parameter '{p.name}'"
                i, var = resolve_name(p.name, system, models, where)
                value = _start_value(i, var, p, where, system.enumerations,
                                     models[i].fmi_version)
                values.append(_in_variable_unit(value, p, system.components[i], models[i],
                                                system, where))
    return values


def override_values(parameters: dict[str, str], system: SystemStructure,
                    models: list[FmuModel]) -> list[StartValue]:
    """``{"Component.variable": "text"}`` overrides, the text converted per variable type."""
    values = []
    for key, text in parameters.items():
        where = f"--param '{key}={text}'"
        i, var = resolve_name(key, system, models, where)
        reason = not_settable_reason(var, models[i].fmi_version)
        if reason:
            raise MasterError(f"{where}: '{key}' cannot be set ({reason})")
        try:
            value = parse_value(str(text), var.type, integer_range(models[i], var))
        except ValueError as e:
            raise MasterError(f"{where}: {e}") from None
        values.append(StartValue(i, var, value))
    return values


def parse_value(text: str, var_type: str,
                limits: tuple[str, int, int] | None = None) -> float | int | bool | str:
    """Text to a value of FMU type ``var_type`` (an Integer within ``limits``, as
    ``integer_range`` gives them); ValueError says what is wrong."""
    s = text.strip()
    if var_type == "Real":
        try:
            return float(s)
        except ValueError:
            raise ValueError(f"{text!r} is not a Real number") from None
    if var_type in ("Integer", "Enumeration"):
        try:
            value = int(s)
        except ValueError:
            raise ValueError(f"{text!r} is not an Integer") from None
        return check_integer(value, limits)
    if var_type == "Boolean":
        if s.lower() in ("true", "1"):
            return True
        if s.lower() in ("false", "0"):
            return False
        raise ValueError(f"{text!r} is not a Boolean (use true, false, 1 or 0)")
    return text


def effective_parameters(names: list[str], models: list[FmuModel],
                         start_values: list[StartValue]) -> dict[str, object]:
    """``"Component.variable" -> value`` of every parameter a run uses: the last value set
    (bindings, then overrides), else the FMU's start value (for provenance records)."""
    values: dict[str, object] = {}
    for name, model in zip(names, models):
        for var in model.variables.values():
            if var.causality == "parameter" and var.start is not None:
                try:
                    values[f"{name}.{var.name}"] = parse_value(str(var.start), var.type)
                except ValueError:
                    values[f"{name}.{var.name}"] = str(var.start)
    for v in start_values:
        values[f"{names[v.index]}.{v.variable.name}"] = v.value
    return values

