"""SSP parameter sets (``ssv:ParameterSet``, SSP 1.0 and 2.0), inline or in ``.ssv`` files.

SSP 2.0's sized types read as FMI 2.0 ones (Float64/Float32 as Real, Int8 ... UInt64 as
Integer); an ``ssv:Enumeration`` value is kept as its text (an item name, or a number),
resolved against the FMU variable it sets. An ``ssv:Real``'s ``unit`` is kept with the
value (and its definition, when the set's own ``ssv:Units`` has it): the value is converted
to the unit of the variable it sets (``master.run.parameters``). Arrays (several values) and Binary values are
refused, naming the file and line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from master.errors import MasterError
from master.ssp.units import UnitDef, read_units
from master.ssp.xmlio import SSC_NS, SSV_NS, qname, read_xml

SUPPORTED_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
# SSP 2.0 value and connector types -> the FMI 2.0 type they read as
SIZED_TYPES = {"Float64": "Real", "Float32": "Real",
               **{f"{u}Int{n}": "Integer" for u in ("", "U") for n in (8, 16, 32, 64)}}


def fmi2_type(ssp_type: str) -> str:
    """The FMI 2.0 type of an SSP type name (``Float64`` -> ``Real``; others unchanged)."""
    return SIZED_TYPES.get(ssp_type, ssp_type)


@dataclass(frozen=True)
class ParameterValue:
    """One parameter of a set: FMU variable ``name``, SSV ``type``, typed ``value``.

    ``origin`` names the file and line it came from, for messages; ``enumeration``
    the ``name`` of an ``ssv:Enumeration`` value's enumeration, if given.
    """

    name: str
    type: str
    value: float | int | bool | str
    origin: str
    enumeration: str | None = None
    unit: str | None = None  # an ssv:Real's unit: the value is converted to the variable's
    unit_def: UnitDef | None = None  # its definition in the set's own ssv:Units, if there
    transformed: bool = False  # a transformation (mapping, connection) changed the number


def load_ssv(path: Path, display: str) -> list[ParameterValue]:
    """Read and validate an ``.ssv`` file."""
    if not path.is_file():
        raise MasterError(f"no such file: {display}")
    return read_parameter_set(read_xml(path, display, qname(SSV_NS, "ParameterSet")), display)


def parameter_set_name(path: Path, display: str) -> str:
    """The ``name`` of the ``ssv:ParameterSet`` in ``path`` (validated)."""
    return read_xml(path, display, qname(SSV_NS, "ParameterSet")).get("name")


def read_parameter_set(element: etree._Element, display: str) -> list[ParameterValue]:
    """The parameters of a (schema-valid) ``ssv:ParameterSet`` element, in order."""
    values = []
    units = read_units(element.find(qname(SSV_NS, "Units")),
                       f"the ssv:Units of {display}:{element.sourceline}")
    for p in element.iterfind(f"{{{SSV_NS}}}Parameters/{{{SSV_NS}}}Parameter"):
        name = p.get("name")
        origin = f"{display}:{p.sourceline}"
        typed = next((c for c in p if c.tag.startswith(f"{{{SSV_NS}}}") and
                      c.tag != qname(SSV_NS, "Annotations")), None)
        local = etree.QName(typed).localname if typed is not None else "?"
        kind = fmi2_type(local)
        if kind not in SUPPORTED_TYPES:
            raise MasterError(f"{origin}: parameter '{name}': ssv:{local} values are not supported")
        text = typed.get("value")
        if typed.find(qname(SSV_NS, "Value")) is not None or (
                kind not in ("String", "Enumeration") and len((text or "").split()) != 1) or \
                p.find(qname(SSC_NS, "Dimension")) is not None:
            raise MasterError(f"{origin}: parameter '{name}': array values (ssv:Value, several "
                              "values or ssc:Dimension) are not supported")
        if text is None:
            raise MasterError(f"{origin}: parameter '{name}': ssv:{local} has no value")
        unit = typed.get("unit") if kind == "Real" else None
        values.append(ParameterValue(name, kind, _typed(kind, text), origin,
                                     typed.get("name") if kind == "Enumeration" else None,
                                     unit, units.get(unit) if unit else None))
    return values


def _typed(kind: str, text: str) -> float | int | bool | str:
    """Convert a schema-valid SSV value attribute to Python."""
    if kind == "Real":
        return _xs_double(text)
    if kind == "Integer":
        return int(text.strip())
    if kind == "Boolean":
        return text.strip() in ("true", "1")
    return text


def _xs_double(text: str) -> float:
    special = {"INF": math.inf, "+INF": math.inf, "-INF": -math.inf, "NaN": math.nan}
    text = text.strip()
    return special[text] if text in special else float(text)
