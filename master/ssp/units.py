"""Units of connected values, after FMI 2.0 ``UnitDefinitions`` and SSP ``ssc:Unit``.

A unit is defined by its exponents of the SI base units (kg, m, s, A, K, mol,
cd and rad) and a ``factor`` and ``offset``: value_SI = factor * value + offset.
Two units are compatible when their exponents are equal; converting from A to
B is then linear: v_B = (fA * v_A + oA - oB) / fB.
"""

from __future__ import annotations

from dataclasses import dataclass

from master.errors import MasterError
from master.ssp.xmlio import SSC_NS, qname

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class BaseUnit:
    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0

    def describe(self) -> str:
        parts = [f"{b}^{e}" if e != 1 else b for b, e in zip(BASE_UNITS, self.exponents) if e]
        return "*".join(parts) or "1"


@dataclass(frozen=True)
class UnitDef:
    """A named unit and where its definition came from (for messages)."""

    name: str
    base: BaseUnit
    origin: str


def fmu_units(description) -> dict[str, UnitDef]:
    """The UnitDefinitions of an fmpy ``ModelDescription``."""
    units = {}
    for u in description.unitDefinitions:
        b = u.baseUnit
        if b is None:
            base = BaseUnit((0,) * len(BASE_UNITS))
        else:
            base = BaseUnit(tuple(int(getattr(b, k)) for k in BASE_UNITS), float(b.factor), float(b.offset))
        units[u.name] = UnitDef(u.name, base, "the FMU's UnitDefinitions")
    return units


def variable_unit(variable) -> str | None:
    """The unit of an fmpy ``ModelVariable`` (its own or its declared type's)."""
    if variable.unit:
        return variable.unit
    declared = getattr(variable, "declaredType", None)
    return getattr(declared, "unit", None) or None


def conversion(source: UnitDef | None, target: UnitDef | None, source_name: str | None,
               target_name: str | None, where: str) -> tuple[float, float] | None:
    """``(factor, offset)`` taking a value in the source unit to the target unit,
    None when no conversion is needed; MasterError when it is impossible."""
    if source_name is None or target_name is None or source_name == target_name:
        return None
    for name, unit in ((source_name, source), (target_name, target)):
        if unit is None:
            raise MasterError(f"{where}: cannot convert '{source_name}' to '{target_name}': unit "
                              f"'{name}' is defined neither in the SSD's ssd:Units nor in the FMU's "
                              "UnitDefinitions")
    a, b = source.base, target.base
    if a.exponents != b.exponents:
        raise MasterError(f"{where}: incompatible units '{source_name}' ({a.describe()}) and "
                          f"'{target_name}' ({b.describe()})")
    factor, offset = a.factor / b.factor, (a.offset - b.offset) / b.factor
    return None if (factor, offset) == (1.0, 0.0) else (factor, offset)


def read_units(element, origin: str) -> dict[str, UnitDef]:
    """The ``ssc:Unit`` definitions of a (schema-valid) ``ssd:Units`` or ``ssv:Units``
    element (None: none); ``origin`` names it in messages."""
    units: dict[str, UnitDef] = {}
    for u in (element if element is not None else ()):
        b = u.find(qname(SSC_NS, "BaseUnit"))
        exps = tuple(int(b.get(k, "0")) for k in BASE_UNITS) if b is not None else (0,) * len(BASE_UNITS)
        factor = float(b.get("factor", "1")) if b is not None else 1.0
        offset = float(b.get("offset", "0")) if b is not None else 0.0
        units[u.get("name")] = UnitDef(u.get("name"), BaseUnit(exps, factor, offset), origin)
    return units
