"""The C hosts ``auvtrack/check/hosts/fmi2_host.c``, ``fmi1_host.c`` and ``fmi3_host.c`` (one
per FMI version): hosts with no Python in them, compiled with the
machine's C compiler (``$CC``, else ``cc``) and run on an extracted FMU with an empty
environment in an empty working folder. ``auvtrack check`` uses it (check ``C host``), the
tests too; its command line is in the source and in docs/compliance.md.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

from auvtrack.check import child   # the host's process group is killed on a timeout

SOURCE = Path(__file__).resolve().parent / "hosts" / "fmi2_host.c"
# the host of each FMI version
SOURCES = {"1.0": SOURCE.with_name("fmi1_host.c"), "2.0": SOURCE,
           "3.0": SOURCE.with_name("fmi3_host.c")}
FLAGS = ("-std=c99", "-O1", "-Wall", "-Wextra", "-pthread")


class HostUnavailable(Exception):
    """No C compiler, or the host does not compile with it (the message says which)."""


def compiler() -> list[str] | None:
    """The compiler's command line: ``$CC`` when set and found, else ``cc``; None if none."""
    for command in (shlex.split(os.environ.get("CC", "")), ["cc"]):
        if command and shutil.which(command[0]):
            return command
    return None


def compile_host(dest: Path, flags=(), version: str = "2.0") -> Path:
    """``dest/fmi2_host`` (``fmi1_host``, ``fmi3_host`` for ``version`` "1.0", "3.0"), compiled
    from its source in ``SOURCES``; ``HostUnavailable`` if it cannot be. A host compiled
    before from the same sources, compiler and flags is taken from the per-user cache
    (``cache_root()/hosts``) instead: a hard link (a copy where links do not work), so that
    ``dest`` holds it whatever is hidden around it."""
    command = compiler()
    if command is None:
        raise HostUnavailable("no C compiler ($CC or cc on PATH)")
    source = SOURCES.get(version)
    if source is None:
        raise HostUnavailable(f"no C host for FMI {version} yet (auvtrack/check/hosts/ has "
                              f"{', '.join(f'FMI {v}' for v in SOURCES)})")
    exe = Path(dest) / source.stem
    cached = _cached(command, source, flags)
    if not cached.is_file():
        cached.parent.mkdir(parents=True, exist_ok=True)
        partial = str(cached.with_name(f".{source.stem}.{os.getpid()}.{os.urandom(4).hex()}"))
        try:
            proc = subprocess.run([*command, *FLAGS, *flags, "-o", partial, str(source), "-ldl"],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                first = (proc.stderr.strip().splitlines() or ["no output"])[0]
                raise HostUnavailable(f"the C host does not compile with {command[0]}: {first}")
            os.replace(partial, cached)
        finally:
            Path(partial).unlink(missing_ok=True)
    try:
        os.link(cached, exe)
    except OSError:
        shutil.copy2(cached, exe)
    return exe


def _cached(command: list[str], source: Path, flags) -> Path:
    """Where the host compiled from ``source`` (and the headers beside it) by ``command``
    with ``flags`` is kept: named by a digest of all of them and of the compiler's file
    (its path, size and time)."""
    import hashlib

    from auvtrack.paths import cache_root

    digest = hashlib.sha256()
    compiler_file = Path(shutil.which(command[0])).resolve()
    stat = compiler_file.stat()
    digest.update(repr((command, str(compiler_file), stat.st_size, stat.st_mtime_ns,
                        FLAGS, tuple(flags))).encode())
    for part in sorted(source.parent.glob("*.[ch]")):
        digest.update(part.name.encode() + b"\0" + part.read_bytes())
    return cache_root() / "hosts" / digest.hexdigest()[:16] / source.stem


def run_host(exe: Path, fmu_dirs, options=(), timeout: float | None = None,
             env: dict | None = None) -> subprocess.CompletedProcess:
    """``exe [options] FMU_DIR...`` with an empty environment (or only ``env``), in a new
    empty folder. ``subprocess.TimeoutExpired`` when it does not end within ``timeout`` s."""
    cmd = [str(exe), *map(str, options), *map(str, fmu_dirs)]
    with tempfile.TemporaryDirectory(prefix="auvtrack_host_cwd_") as cwd:
        stdout, stderr, code = child.run(cmd, timeout, env=env or {}, cwd=cwd)
    if code is None:
        raise subprocess.TimeoutExpired(cmd, timeout, stdout, stderr)
    return subprocess.CompletedProcess(cmd, code, stdout, stderr)
