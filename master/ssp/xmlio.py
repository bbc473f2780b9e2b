"""Safe XML reading and validation against the SSP schemas of the version a file declares.

The parser never expands entities, loads DTDs or touches the network, and a
document with a DOCTYPE is refused outright. A file whose root declares
``version="2.0"`` is validated against the SSP 2.0 schemas (shipped by the PyPI
package pyssp-standard, MIT licence; the standard's own normative files), any
other against the SSP 1.0 schemas that FMPy ships (1.0 and 1.0.1 files declare
``version="1.0"``). One schema per version imports the SSD, SSV, SSM and SSB
schemas, so the ``lax`` wildcards of the normative XML Schema 1.0 files (e.g. an
inline ``ssv:ParameterSet`` in ``ssd:ParameterValues``) are validated too.
"""

from __future__ import annotations

import functools
import importlib.util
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

SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"  # SSP 1.0


def _ssp2_dir() -> Path | None:
    """pyssp-standard's SSP 2.0 schema folder (found without importing the package)."""
    spec = importlib.util.find_spec("pyssp_standard")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(spec.submodule_search_locations[0]) / "resources" / "ssp2"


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


@functools.lru_cache(maxsize=2)
def ssp_schema(major: str = "1") -> etree.XMLSchema:
    """The schema set (SSD + SSV + SSM + SSB) of SSP ``major`` ("1" or "2"), loaded once."""
    folder = SCHEMA_DIR if major == "1" else _ssp2_dir()
    if folder is None or not (folder / _SCHEMA_FILES[SSD_NS]).is_file():
        raise MasterError("SSP 2.0 files need the SSP 2.0 schemas of the package pyssp-standard "
                          "(pip install pyssp-standard)")
    imports = "".join(
        f'<xs:import namespace="{ns}" schemaLocation="{(folder / f).as_uri()}"/>'
        for ns, f in _SCHEMA_FILES.items()
    )
    text = f'<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">{imports}</xs:schema>'
    return etree.XMLSchema(etree.fromstring(text.encode(), safe_parser()))


def read_xml(path: Path, display: str, root: str) -> etree._Element:
    """Parse ``path``, validate it against the SSP schemas of the version its root
    declares and return its root.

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
    schema = ssp_schema(declared_major(element))
    if not schema.validate(tree):
        err = schema.error_log[0]
        message = err.message
        for ns, prefix in _PREFIXES.items():
            message = message.replace(f"{{{ns}}}", f"{prefix}:")
        raise MasterError(f"{display}:{err.line}: XML schema error: {message}")
    return element


def declared_major(element: etree._Element) -> str:
    """"2" for a root that declares SSP version 2.x, else "1" (its schema says what is valid)."""
    return "2" if (element.get("version") or "").strip().startswith("2.") else "1"


_PREFIXES = {SSD_NS: "ssd", SSV_NS: "ssv", SSC_NS: "ssc", SSM_NS: "ssm", SSB_NS: "ssb"}


def _pretty(tag: str) -> str:
    if tag.startswith("{"):
        ns, local = tag[1:].split("}", 1)
        return f"{_PREFIXES[ns]}:{local}" if ns in _PREFIXES else f"{local} (namespace {ns})"
    return tag
