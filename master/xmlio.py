"""Safe XML reading and validation against the SSP 1.0 schemas that FMPy ships.

The parser never expands entities, loads DTDs or touches the network, and a
document with a DOCTYPE is refused outright. One schema imports the SSD, SSV,
SSM and SSB schemas, so the ``lax`` wildcards of the normative XML Schema 1.0
files (e.g. an inline ``ssv:ParameterSet`` in ``ssd:ParameterValues``) are
validated too.
"""

from __future__ import annotations

import functools
from pathlib import Path

import fmpy
from lxml import etree

from master.errors import MasterError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB_NS = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
# our master's own annotations (ssc:Annotation type MASTER_ANNOTATION); other tools skip them
MASTER_NS = "urn:auvtrack:ssp:master"
MASTER_ANNOTATION = "org.auvtrack.master"

SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"
_SCHEMA_FILES = {
    SSD_NS: "SystemStructureDescription.xsd",
    SSV_NS: "SystemStructureParameterValues.xsd",
    SSM_NS: "SystemStructureParameterMapping.xsd",
    SSB_NS: "SystemStructureSignalDictionary.xsd",
}


def qname(ns: str, local: str) -> str:
    """Clark notation ``{ns}local`` as lxml uses for tags."""
    return f"{{{ns}}}{local}"


def safe_parser() -> etree.XMLParser:
    """A parser that resolves no entities, loads no DTD and uses no network."""
    return etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False,
        dtd_validation=False, huge_tree=False, remove_comments=True,
        remove_pis=True,
    )


@functools.lru_cache(maxsize=1)
def ssp_schema() -> etree.XMLSchema:
    """The SSP 1.0 schema set (SSD + SSV + SSM + SSB), loaded once."""
    imports = "".join(
        f'<xs:import namespace="{ns}" schemaLocation="{(SCHEMA_DIR / f).as_uri()}"/>'
        for ns, f in _SCHEMA_FILES.items()
    )
    text = f'<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">{imports}</xs:schema>'
    return etree.XMLSchema(etree.fromstring(text.encode(), safe_parser()))


def read_xml(path: Path, display: str, root: str) -> etree._Element:
    """Parse ``path``, validate it against the SSP schemas and return its root.

    ``root`` is the expected root tag (Clark notation); ``display`` is how the
    file is named in error messages.
    """
    try:
        tree = etree.parse(str(path), safe_parser())
    except etree.XMLSyntaxError as e:
        line = e.lineno if e.lineno else "?"
        raise MasterError(f"{display}:{line}: XML syntax error: {e.msg}") from None
    except OSError as e:
        raise MasterError(f"{display}: cannot read: {e}") from None
    if tree.docinfo.doctype:
        raise MasterError(f"{display}: DOCTYPE declarations are not allowed")
    element = tree.getroot()
    if element.tag != root:
        raise MasterError(
            f"{display}:{element.sourceline}: root element is {_pretty(element.tag)}, "
            f"expected {_pretty(root)}"
        )
    schema = ssp_schema()
    if not schema.validate(tree):
        err = schema.error_log[0]
        message = err.message
        for ns, prefix in _PREFIXES.items():
            message = message.replace(f"{{{ns}}}", f"{prefix}:")
        raise MasterError(f"{display}:{err.line}: XML schema error: {message}")
    return element


_PREFIXES = {SSD_NS: "ssd", SSV_NS: "ssv", SSC_NS: "ssc", SSM_NS: "ssm", SSB_NS: "ssb"}


def _pretty(tag: str) -> str:
    if tag.startswith("{"):
        ns, local = tag[1:].split("}", 1)
        return f"{_PREFIXES[ns]}:{local}" if ns in _PREFIXES else f"{local} (namespace {ns})"
    return tag
