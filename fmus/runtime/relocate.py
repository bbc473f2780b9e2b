"""Make the build's binaries relocatable: strip them (binutils' ``strip``, skipped with a
note when absent), set or remove their RUNPATH (``patchelf``, the PyPI wheel), and overwrite
the build's install prefix compiled into libpython (``scrub_prefix``)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from fmus.compiler import FmuBuildError


def _tool(name: str) -> str | None:
    """``name`` beside this Python (a venv's bin, where the patchelf wheel puts it) or on PATH."""
    beside = Path(sys.executable).parent / name
    return str(beside) if beside.is_file() else shutil.which(name)


PATCHELF = _tool("patchelf")
STRIP = _tool("strip")


def notes() -> list[str]:
    """What the relocation could not do on this machine."""
    return [] if STRIP else ["strip (binutils) not found: the bundled libraries are not "
                             "stripped (larger FMUs)"]


def _run(command: list[str]) -> None:
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuBuildError(f"{' '.join(command)} failed: {proc.stderr.strip()}")


def relocate(path: Path, rpath: str | None) -> None:
    """Strip ``path`` (debug and local symbols) and set its RUNPATH to ``rpath`` (e.g.
    ``$ORIGIN``), or remove it (None)."""
    if PATCHELF is None:
        raise FmuBuildError("patchelf not found (pip install patchelf): self-contained FMUs "
                            "need it to make the bundled libraries relocatable")
    os.chmod(path, 0o755)
    if STRIP:
        _run([STRIP, "--strip-unneeded", str(path)])
    if rpath is None:
        _run([PATCHELF, "--remove-rpath", str(path)])
    else:
        _run([PATCHELF, "--set-rpath", rpath, str(path)])


def scrub_prefix(path: Path, prefix: str) -> None:
    """Overwrite ``prefix``'s parent folder (``/root/.pyenv/versions/``) in ``path`` with a
    path of the same length that exists nowhere. Only the parent: the last component
    ("3.11.7") may share its bytes with PY_VERSION, which Py_GetVersion returns. The
    defaults it held are unused (the FMU's binary always sets home and sys.path)."""
    old = (os.path.dirname(prefix.rstrip("/")) + "/").encode()
    new = b"/nonexistent".ljust(len(old) - 1, b"_") + b"/"
    if len(old) < len(new):
        return
    path.write_bytes(path.read_bytes().replace(old, new))
