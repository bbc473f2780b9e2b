"""SSP parameter mappings (``ssm:ParameterMapping``, inline or in ``.ssm`` files).

A mapping renames (and may transform) the values of a parameter binding: only the mapped
parameters are applied, under their target names; one source may feed several targets,
two entries may not share a target (SSP 1.0, section 7).

An entry whose ``source`` is empty names no parameter ("the name of the parameter in the
parameter source that is to be mapped", SSP 1.0 section 7.1.1) and is skipped, target and
all: OMSimulator writes such entries as a template to fill in (its ``exportSSMTemplate``,
the ``.ssm`` of its ``embrace`` example) and skips them when it reads one back. A tolerated
deviation: the schema accepts the empty string, the text asks for a parameter's name.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from master.errors import MasterError
from master.ssp.ssv import ParameterValue
from master.ssp.transforms import Linear, Mapping, apply, first_transform
from master.ssp.xmlio import SSM_NS, qname, read_xml


@dataclass(frozen=True)
class MappingEntry:
    """``target`` receives parameter ``source`` through ``transform``; ``origin``: file:line."""

    source: str
    target: str
    transform: Linear | Mapping | None
    origin: str
    suppress_units: bool = False  # suppressUnitConversion: the value is the number as it is


def load_ssm(path: Path, display: str) -> list[MappingEntry]:
    """Read and validate an ``.ssm`` file."""
    if not path.is_file():
        raise MasterError(f"no such file: {display}")
    return read_mapping(read_xml(path, display, qname(SSM_NS, "ParameterMapping")), display)


def read_mapping(element, display: str) -> list[MappingEntry]:
    """The entries of a (schema-valid) ``ssm:ParameterMapping`` element, in order."""
    entries: list[MappingEntry] = []
    for e in element.iterfind(qname(SSM_NS, "MappingEntry")):
        if e.get("source") == "":  # a template's placeholder: maps nothing (see the module)
            continue
        origin = f"{display}:{e.sourceline}"
        clash = next((x for x in entries if x.target == e.get("target")), None)
        if clash is not None:
            raise MasterError(f"{origin}: ssm:MappingEntry: target '{e.get('target')}' is already "
                              f"mapped by {clash.origin}")
        entries.append(MappingEntry(e.get("source"), e.get("target"),
                                    first_transform(e, f"{origin}: ssm:MappingEntry"), origin,
                                    e.get("suppressUnitConversion", "false").strip() in ("true", "1")))
    return entries


def map_values(values: list[ParameterValue], entries: list[MappingEntry]) -> list[ParameterValue]:
    """The mapped values, in mapping order: each entry's target gets its source's value,
    transformed; unmapped values are dropped, and a source the set lacks is an error."""
    by_name = {p.name: p for p in values}
    mapped = []
    for e in entries:
        p = by_name.get(e.source)
        if p is None:
            raise MasterError(f"{e.origin}: ssm:MappingEntry: the parameter set has no parameter "
                              f"'{e.source}' (it has: {', '.join(by_name) or 'none'})")
        value, kind = p.value, "Real" if isinstance(e.transform, Linear) else p.type
        if e.transform is not None:
            try:
                value = apply(e.transform, value)
            except (TypeError, ValueError):
                raise MasterError(f"{e.origin}: ssm:MappingEntry: cannot apply the transformation "
                                  f"to the ssv:{p.type} value {p.value!r}") from None
        unit = {"unit": None, "unit_def": None} if e.suppress_units else {}
        mapped.append(replace(p, name=e.target, type=kind, value=value,
                              origin=f"{p.origin} via {e.origin}",
                              transformed=p.transformed or e.transform is not None, **unit))
    return mapped
