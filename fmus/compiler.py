"""The C step of the FMU build: where our C sources are (``NATIVE``), the system C compiler
(``find_cc``: ``$CC`` as a command line, e.g. ``ccache gcc``, else ``cc`` or ``gcc``) and a
shared library compiled from one of them (``compile_native``); a failure is an
``FmuBuildError`` saying why. ``run_tool`` runs
the build's tools (the compiler, the FMU builder) so that an interrupted build leaves none
of their temporary files.

Shared by the pythonfmu FMUs' build (``fmus.build``) and VehicleME's (``fmus.vehicle_me``).
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

NATIVE = Path(__file__).resolve().parent / "native"


class FmuBuildError(Exception):
    """The FMU build cannot go on; the message says why."""


def compile_native(cc: list[str], source: str, dest: Path, flags: list[str], libraries=(),
                   sources=(), executable: bool = False) -> Path:
    """``NATIVE/source`` (and ``NATIVE/sources``, compiled with it) compiled by the command
    line ``cc`` (``find_cc``) into the shared library ``dest``, or the program ``dest`` if
    ``executable`` (hidden visibility, -O2, ``flags`` and ``libraries`` added); returns
    ``dest``."""
    kind = [] if executable else ["-shared", "-fPIC"]
    # no path of this machine in the binary (__FILE__ in Python's headers and ours)
    prefix_maps = [f"-ffile-prefix-map={NATIVE}=fmus/native",
                   f"-ffile-prefix-map={sys.base_prefix}=python"]
    proc = run_tool([*cc, *kind, "-O2", "-fvisibility=hidden", *prefix_maps,
                     "-Wall", "-Werror=implicit-function-declaration",
                     *flags, "-o", str(dest), str(NATIVE / source),
                     *(str(NATIVE / extra) for extra in sources), *libraries])
    if proc.returncode != 0:
        errors = [line for line in proc.stderr.splitlines() if "error" in line]
        raise FmuBuildError(f"compiling {source} failed: "
                            f"{(errors or proc.stderr.strip().splitlines() or ['?'])[0]}")
    return dest


def run_tool(command: list[str], timeout: float | None = None, grace_s: float = 30.0,
             **popen) -> subprocess.CompletedProcess:
    """``subprocess.run(command, capture_output=True, text=True, timeout=timeout)``, but
    interrupted (a signal's KeyboardInterrupt, the timeout) the tool is asked to end
    (SIGTERM: a C compiler removes its temporary files, ``python -m fmus.build`` its
    folders) and killed only when it has not ended within ``grace_s``."""
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **popen)
    try:
        out, err = proc.communicate(timeout=timeout)
    except BaseException:
        proc.terminate()
        try:
            proc.communicate(timeout=grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
        raise
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


def find_cc() -> list[str]:
    """The C compiler's command line: ``$CC`` split as a shell splits it (``ccache gcc``,
    ``gcc -m64``; its program must be found), else ``cc`` or ``gcc`` on the PATH."""
    given = os.environ.get("CC", "").strip()
    if given:
        try:
            command = shlex.split(given)
        except ValueError as e:
            raise FmuBuildError(f"$CC={given!r} is not a command line ({e})") from None
        if not shutil.which(command[0]):
            raise FmuBuildError(f"the C compiler of $CC={given!r} is not found: "
                                f"{command[0]!r} is not a program on the PATH")
        return command
    cc = shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise FmuBuildError("no C compiler found (cc or $CC): the FMU binary is compiled "
                            "at build time; install one, e.g. 'apt-get install gcc'")
    return [cc]
