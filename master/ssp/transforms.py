"""SSP transformations (``ssc:GTransformationChoice``) of connections and parameter mappings.

``read_transform`` turns one transformation element into a ``Linear`` or a ``Mapping``;
``apply`` transforms a single value (a bound parameter's) the way a connection would.
"""

from __future__ import annotations

from dataclasses import dataclass

from lxml import etree

from master.errors import MasterError

MAPPINGS = ("BooleanMappingTransformation", "IntegerMappingTransformation",
            "EnumerationMappingTransformation")


@dataclass(frozen=True)
class Linear:
    """ssc:LinearTransformation: target = factor * source + offset."""

    factor: float
    offset: float


@dataclass(frozen=True)
class Mapping:
    """ssc:Boolean/Integer/EnumerationMappingTransformation: ``entries`` maps
    source to target values (enumeration item names for Enumerations);
    values without an entry pass unchanged."""

    kind: str  # "Boolean", "Integer" or "Enumeration"
    entries: tuple[tuple, ...]


def read_transform(element, where: str) -> Linear | Mapping | None:
    """The transformation of ``element`` (an ssc transformation, or anything else: None)."""
    local = etree.QName(element).localname
    if local == "LinearTransformation":
        return Linear(float(element.get("factor", "1")), float(element.get("offset", "0")))
    if local in MAPPINGS:
        kind = local.removesuffix("MappingTransformation")
        return Mapping(kind, _map_entries(element, kind, where))
    if local.endswith("Transformation"):
        raise MasterError(f"{where}: ssc:{local} is not supported")
    return None


def first_transform(parent, where: str) -> Linear | Mapping | None:
    """The transformation among ``parent``'s children, if any."""
    found = (read_transform(t, where) for t in parent)
    return next((t for t in found if t is not None), None)


def apply(t: Linear | Mapping, value):
    """``value`` transformed by ``t`` (a Linear one needs a number)."""
    if isinstance(t, Linear):
        return t.factor * float(value) + t.offset
    return dict(t.entries).get(value, value)


def _map_entries(element, kind: str, where: str) -> tuple[tuple, ...]:
    convert = {"Boolean": lambda s: s.strip() in ("true", "1"), "Integer": lambda s: int(s.strip()),
               "Enumeration": str}[kind]
    entries = [(convert(e.get("source")), convert(e.get("target"))) for e in element
               if etree.QName(e).localname == "MapEntry"]
    sources = [s for s, _ in entries]
    if len(set(sources)) != len(sources):
        raise MasterError(f"{where}: ssc:{kind}MappingTransformation maps a source value twice")
    return tuple(entries)
