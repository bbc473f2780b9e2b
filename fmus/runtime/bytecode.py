"""Python bytecode (.pyc) for the code an FMU carries, compiled once at build time.

An FMU's folder is a fresh extraction (no ``__pycache__``) and may be read-only, and a
self-contained FMU's interpreter writes no bytecode: without .pyc beside its sources, every
process that loads the FMU compiles them again (0.3 s for the paper's five FMUs, measured
with ``python -X importtime``). Hash-based .pyc (PEP 552) do not depend on file times, which
a ZIP extraction does not keep.
"""
from __future__ import annotations

import py_compile
import sys
import tempfile
from pathlib import Path, PurePosixPath

UNCHECKED = py_compile.PycInvalidationMode.UNCHECKED_HASH  # trusted as is (the runtime)
CHECKED = py_compile.PycInvalidationMode.CHECKED_HASH      # the source's hash is checked


def compiled(source: bytes, name: str, mode=CHECKED) -> bytes:
    """``source`` (Python text) compiled to .pyc bytes for this interpreter; ``name`` is the
    file name its code objects report (tracebacks)."""
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "module.py", Path(tmp) / "module.pyc"
        src.write_bytes(source)
        py_compile.compile(str(src), cfile=str(out), dfile=name, doraise=True,
                           invalidation_mode=mode)
        return out.read_bytes()


def cache_name(member: str) -> str:
    """The archive member of ``member``'s .pyc for this interpreter: ``__pycache__`` beside
    it, whatever ``sys.pycache_prefix`` the build runs with."""
    path = PurePosixPath(member)
    return (path.parent / "__pycache__" /
            f"{path.stem}.{sys.implementation.cache_tag}.pyc").as_posix()
