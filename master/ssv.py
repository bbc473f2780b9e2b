"""SSP 1.0 parameter sets (``ssv:ParameterSet``), inline or in ``.ssv`` files."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from master.errors import MasterError
from master.xmlio import SSV_NS, qname, read_xml

SUPPORTED_TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass(frozen=True)
class ParameterValue:
    """One parameter of a set: FMU variable ``name``, SSV ``type``, typed ``value``.

    ``origin`` names the file and line it came from, for messages.
    """

    name: str
    type: str
    value: float | int | bool | str
    origin: str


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
    for p in element.iterfind(f"{{{SSV_NS}}}Parameters/{{{SSV_NS}}}Parameter"):
        name = p.get("name")
        origin = f"{display}:{p.sourceline}"
        typed = next((c for c in p if c.tag.startswith(f"{{{SSV_NS}}}") and
                      c.tag != qname(SSV_NS, "Annotations")), None)
        kind = etree.QName(typed).localname if typed is not None else "?"
        if kind not in SUPPORTED_TYPES:
            raise MasterError(f"{origin}: parameter '{name}': ssv:{kind} values are not supported")
        values.append(ParameterValue(name, kind, _typed(kind, typed.get("value")), origin))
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
