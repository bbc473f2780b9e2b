"""The model description's references to its own variables, read from the XML before fmpy
reads it: fmpy turns an FMI 2.0 ``index="0"`` into the last variable (Python's ``[-1]``),
and an index or FMI 3.0 value reference that names no variable ends its reading with a bare
``list index out of range`` or ``KeyError``.

* FMI 2.0 §2.2.8: each ``Unknown`` of ``ModelStructure`` names a variable by ``index``,
  its 1-based position in ``ModelVariables``; ``dependencies`` lists such indices.
* FMI 3.0 'Model Structure': each element of ``ModelStructure`` names a variable by
  ``valueReference``, and ``dependencies`` lists value references; 'Variables': every
  variable has a value reference of its own (unique in the FMU).
"""
from __future__ import annotations

from lxml import etree

RULES = {"2.0": "FMI 2.0 §2.2.8: ModelStructure's index and dependencies are 1-based "
                "positions in ModelVariables",
         "3.0": "FMI 3.0 'Model Structure', 'Variables': ModelStructure's valueReference and "
                "dependencies name variables; value references are unique"}


def reference_problems(xml: bytes) -> list[str]:
    """What the ModelStructure of an FMI 2.0 or 3.0 ``modelDescription.xml`` refers to that
    is not there (each naming the element and its line), and FMI 3.0 value references
    given twice; [] for other versions and for XML that does not parse (the schema check
    reports it)."""
    try:
        root = etree.fromstring(xml, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError:
        return []
    version = root.get("fmiVersion", "")
    structure = root.find("ModelStructure")
    if version == "2.0":
        variables = root.find("ModelVariables")
        count = 0 if variables is None else len(variables.findall("ScalarVariable"))
        return _unresolved(structure, "index", lambda i: 1 <= i <= count, f"not 1 .. {count}")
    if version.startswith("3."):
        variables = root.find("ModelVariables")
        known: dict[int, int] = {}
        problems = []
        for v in (() if variables is None else variables):
            if not isinstance(v.tag, str) or v.get("valueReference") is None:
                continue
            try:
                vr = int(v.get("valueReference"))
            except ValueError:
                continue  # the schema check reports it
            if vr in known:
                problems.append(f"<{v.tag} name=\"{v.get('name')}\"> (line {v.sourceline}): "
                                f"valueReference {vr} is already that of the variable at "
                                f"line {known[vr]}")
            known.setdefault(vr, v.sourceline)
        return problems + _unresolved(structure, "valueReference", known.__contains__,
                                      "no variable has it")
    return []


def _unresolved(structure, attribute: str, exists, why: str) -> list[str]:
    """The references of ``structure``'s elements (``attribute`` and ``dependencies``)
    that ``exists`` refuses."""
    problems = []
    for element in (() if structure is None else structure.iter()):
        if not isinstance(element.tag, str) or element is structure:
            continue
        where = f"<{element.tag}> (line {element.sourceline})"
        refs = [(attribute, element.get(attribute))] + [
            ("dependencies", d) for d in (element.get("dependencies") or "").split()]
        for name, text in refs:
            if text is None:
                continue
            try:
                ok = exists(int(text))
            except ValueError:
                continue  # not a number: the schema check reports it
            if not ok:
                problems.append(f"{where}: {name} {text}: {why}")
    return problems
