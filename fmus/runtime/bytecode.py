"""Python bytecode (.pyc) for the code an FMU carries, compiled once at build time.

An FMU's folder is a fresh extraction (no ``__pycache__``) and may be read-only, and a
self-contained FMU's interpreter writes no bytecode: without .pyc beside its sources, every
process that loads the FMU compiles them again (0.3 s for the paper's five FMUs, measured
with ``python -X importtime``). Hash-based .pyc (PEP 552) do not depend on file times, which
a ZIP extraction does not keep.
"""
from __future__ import annotations

import importlib.util
import py_compile
import sys
from importlib._bootstrap_external import _code_to_hash_pyc  # what py_compile writes with
from pathlib import PurePosixPath

UNCHECKED = py_compile.PycInvalidationMode.UNCHECKED_HASH  # trusted as is (the runtime)
CHECKED = py_compile.PycInvalidationMode.CHECKED_HASH      # the source's hash is checked


def compiled(source: bytes, name: str, mode=CHECKED) -> bytes:
    """``source`` (Python text) compiled to .pyc bytes for this interpreter; ``name`` is the
    file name its code objects report (tracebacks). In memory, the bytes
    ``py_compile.compile`` writes for a hash-based .pyc: the code as the import system's
    ``source_to_code`` compiles it, after the PEP 552 header."""
    if mode not in (CHECKED, UNCHECKED):
        raise ValueError(f"a hash-based .pyc only (PEP 552), not {mode}")
    code = compile(source, name, "exec", dont_inherit=True, optimize=-1)
    return _code_to_hash_pyc(code, importlib.util.source_hash(source), mode == CHECKED)


def cache_name(member: str) -> str:
    """The archive member of ``member``'s .pyc for this interpreter: ``__pycache__`` beside
    it, whatever ``sys.pycache_prefix`` the build runs with."""
    path = PurePosixPath(member)
    return (path.parent / "__pycache__" /
            f"{path.stem}.{sys.implementation.cache_tag}.pyc").as_posix()
