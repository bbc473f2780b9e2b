"""The C step of the FMU build: where our C sources are (``NATIVE``), the system C compiler
(``find_cc``: ``$CC``, else ``cc`` or ``gcc``) and a shared library compiled from one of
them (``compile_native``); a failure is an ``FmuBuildError`` saying why.

Shared by the pythonfmu FMUs' build (``fmus.build``) and VehicleME's (``fmus.vehicle_me``).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

NATIVE = Path(__file__).resolve().parent / "native"


class FmuBuildError(Exception):
    """The FMU build cannot go on; the message says why."""


def compile_native(cc: str, source: str, dest: Path, flags: list[str], libraries=(),
                   sources=(), executable: bool = False) -> Path:
    """``NATIVE/source`` (and ``NATIVE/sources``, compiled with it) compiled by ``cc`` into
    the shared library ``dest``, or the program ``dest`` if ``executable`` (hidden
    visibility, -O2, ``flags`` and ``libraries`` added); returns ``dest``."""
    kind = [] if executable else ["-shared", "-fPIC"]
    # no path of this machine in the binary (__FILE__ in Python's headers and ours)
    prefix_maps = [f"-ffile-prefix-map={NATIVE}=fmus/native",
                   f"-ffile-prefix-map={sys.base_prefix}=python"]
    proc = subprocess.run([cc, *kind, "-O2", "-fvisibility=hidden", *prefix_maps,
                           "-Wall", "-Werror=implicit-function-declaration",
                           *flags, "-o", str(dest), str(NATIVE / source),
                           *(str(NATIVE / extra) for extra in sources), *libraries],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        errors = [line for line in proc.stderr.splitlines() if "error" in line]
        raise FmuBuildError(f"compiling {source} failed: "
                            f"{(errors or proc.stderr.strip().splitlines() or ['?'])[0]}")
    return dest


def find_cc() -> str:
    """The C compiler: ``$CC``, else ``cc`` or ``gcc`` on the PATH."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise FmuBuildError("no C compiler found (cc or $CC): the FMU binary is compiled "
                            "at build time; install one, e.g. 'apt-get install gcc'")
    return cc
