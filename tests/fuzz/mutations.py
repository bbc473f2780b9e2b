"""Hypothesis strategies that break valid input files: XML (an SSD, an SSV) and TOML (a
campaign), each mutated one to three times.

XML, on the parsed tree: an attribute removed, an attribute's value swapped for one of
another type, an element removed, duplicated or renamed, an element wrapped in many
levels of its own kind (deep nesting); on the bytes: truncation, random bytes inserted,
bytes overwritten. TOML, on the parsed data: a key removed, a value swapped for one of
another type, a value nested deeply in arrays or tables; on the text: a line duplicated
(a duplicated key or table), truncation, random bytes.
"""
from __future__ import annotations

import copy
import math
import tomllib

from hypothesis import strategies as st
from lxml import etree

ODD_VALUES = ["", " ", "x", "-1", "0", "1e999", "-1e999", "nan", "NaN", "INF", "-INF", "1e-320",
              "2147483648", "-2147483649", "18446744073709551616", "1.5", "true", "false",
              "0x10", "1_000", "\u00e9\u4e2d\U0001f600", "a" * 5000, "../../etc/passwd",
              "file:///etc/passwd", "http://example.com/x.fmu", "resources/../../x.fmu",
              "Target.x", ".", "\t\n", "&amp;", "-0", "+5", " 7 "]
ODD_TOML = ["", "x", -1, 0, 10 ** 30, -(10 ** 30), 1.5, -0.0, math.inf, -math.inf, math.nan,
            True, False, [], [1, "a"], {}, {"a": 1}, "paper", "../nowhere", "jacobi",
            [[1, 2], [3]], "1e999", 2 ** 63, [math.nan]]
DEEP = st.integers(min_value=1, max_value=2000)


def _elements(root):
    return [e for e in root.iter() if isinstance(e.tag, str)]


@st.composite
def xml_mutation(draw, text: bytes) -> bytes:
    """``text`` with one mutation."""
    kind = draw(st.sampled_from(["drop attribute", "odd attribute", "drop element",
                                 "duplicate element", "rename element", "nest", "truncate",
                                 "insert bytes", "overwrite bytes"]))
    if kind in ("truncate", "insert bytes", "overwrite bytes"):
        at = draw(st.integers(min_value=0, max_value=len(text)))
        if kind == "truncate":
            return text[:at]
        junk = draw(st.binary(min_size=1, max_size=64))
        return text[:at] + junk + text[at + (len(junk) if kind == "overwrite bytes" else 0):]
    try:
        root = etree.fromstring(text, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError:  # broken by an earlier mutation: break the bytes further
        return text[:draw(st.integers(min_value=0, max_value=len(text)))]
    elements = _elements(root)
    element = draw(st.sampled_from(elements))
    if kind in ("drop attribute", "odd attribute"):
        names = list(element.attrib)
        if not names:
            return text
        name = draw(st.sampled_from(names))
        if kind == "drop attribute":
            del element.attrib[name]
        else:
            element.set(name, draw(st.one_of(st.sampled_from(ODD_VALUES),
                                             st.text(max_size=20).filter(_xml_text))))
    elif element is root:
        return text
    elif kind == "drop element":
        element.getparent().remove(element)
    elif kind == "duplicate element":
        element.addnext(copy.deepcopy(element))
    elif kind == "rename element":
        element.tag = draw(st.sampled_from(sorted({e.tag for e in elements})))
    else:  # nest: the element inside ``depth`` levels of its own parent's kind
        depth = draw(DEEP)
        parent = element.getparent()
        outer = inner = etree.Element(parent.tag, parent.attrib)
        for _ in range(depth - 1):
            inner = etree.SubElement(inner, parent.tag, parent.attrib)
        element.addprevious(outer)
        inner.append(element)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


def _xml_text(s: str) -> bool:
    """Text lxml can put into an attribute (XML 1.0 characters)."""
    return all(c in "\t\n\r" or 0x20 <= ord(c) <= 0xD7FF or 0xE000 <= ord(c) <= 0xFFFD
               or ord(c) >= 0x10000 for c in s)


def mutated_xml(text: bytes):
    """``text`` mutated one to three times."""
    return _repeated(xml_mutation, text)


@st.composite
def toml_mutation(draw, text: bytes) -> bytes:
    kind = draw(st.sampled_from(["drop key", "odd value", "nest", "duplicate line", "truncate",
                                 "insert bytes"]))
    if kind in ("duplicate line", "truncate", "insert bytes"):
        if kind == "duplicate line":
            lines = text.split(b"\n")
            i = draw(st.integers(min_value=0, max_value=len(lines) - 1))
            return b"\n".join(lines[:i + 1] + lines[i:])
        at = draw(st.integers(min_value=0, max_value=len(text)))
        if kind == "truncate":
            return text[:at]
        return text[:at] + draw(st.binary(min_size=1, max_size=32)) + text[at:]
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, RecursionError):
        return text[:draw(st.integers(min_value=0, max_value=len(text)))]
    places = list(_places(data))
    if not places:
        return text
    table, key = draw(st.sampled_from(places))
    try:
        if kind == "drop key":
            del table[key]
            return dumps(data).encode("utf-8")
        if kind == "odd value":
            table[key] = draw(st.sampled_from(ODD_TOML))
            return dumps(data).encode("utf-8")
        depth, inner = draw(DEEP), _value(table[key])   # nest: the value in arrays or tables
        table[key] = _NESTED
        nested = ("[" * depth + inner + "]" * depth if draw(st.booleans())
                  else "{a = " * depth + inner + "}" * depth)
        return dumps(data).replace(_value(_NESTED), nested).encode("utf-8")
    except RecursionError:  # deep data of an earlier mutation
        return text


_NESTED = "\x00nested\x00"


def _places(data, depth=0):
    """(table, key) of every value, tables and arrays of tables included."""
    if depth > 50:
        return
    for key, value in data.items():
        yield data, key
        if isinstance(value, dict):
            yield from _places(value, depth + 1)


def mutated_toml(text: bytes):
    return _repeated(toml_mutation, text)


@st.composite
def _repeated(draw, mutation, text: bytes) -> bytes:
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        text = draw(mutation(text))
    return text


def dumps(data: dict) -> str:
    """TOML text of ``data``: top-level tables as [sections], the rest inline."""
    plain = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    tables = [f"[{_key(k)}]\n" + "\n".join(f"{_key(kk)} = {_value(vv)}" for kk, vv in v.items())
              for k, v in data.items() if isinstance(v, dict)]
    return "\n".join(plain + tables) + "\n"


def _key(k: str) -> str:
    return '"' + k.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _key(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    return _key(str(v))
