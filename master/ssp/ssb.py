"""SSP signal dictionaries (``ssb:SignalDictionary``, inline in ``ssd:SignalDictionaries``
or in ``.ssb`` files): the entries a ``ssd:SignalDictionaryReference`` may name.

A dictionary is a bus: each entry is one signal, written by at most one connection into
any reference of that dictionary and read through any of them (``master.ssp.flatten``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from master.errors import MasterError
from master.ssp.ssv import fmi2_type
from master.ssp.xmlio import SSB_NS, SSC_NS, qname, read_xml


@dataclass(frozen=True)
class Dictionary:
    """A signal dictionary: entry name -> FMI 2.0 type; ``origin``: file:line."""

    name: str
    entries: dict[str, str]
    origin: str


def read_dictionary(element, name: str, display: str) -> Dictionary:
    """The entries of a (schema-valid) ``ssb:SignalDictionary`` element."""
    entries: dict[str, str] = {}
    for e in element.iterfind(qname(SSB_NS, "DictionaryEntry")):
        where = f"{display}:{e.sourceline}: ssb:DictionaryEntry '{e.get('name')}'"
        typed = next(c for c in e if c.tag.startswith(f"{{{SSC_NS}}}"))
        local = etree.QName(typed).localname
        if local == "Clock":
            raise MasterError(f"{where}: ssc:Clock entries are not supported (clocks are not)")
        if e.find(qname(SSC_NS, "Dimension")) is not None:
            raise MasterError(f"{where}: array entries (ssc:Dimension) are not supported")
        if e.get("name") in entries:
            raise MasterError(f"{where}: duplicate entry")
        entries[e.get("name")] = fmi2_type(local)
    return Dictionary(name, entries, f"{display}:{element.sourceline}")


def load_ssb(path: Path, name: str, display: str) -> Dictionary:
    """Read and validate an ``.ssb`` file."""
    if not path.is_file():
        raise MasterError(f"no such file: {display}")
    return read_dictionary(read_xml(path, display, qname(SSB_NS, "SignalDictionary")), name, display)
