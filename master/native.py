"""C sources of the master compiled once per machine into the user's cache, and loaded.

The master's hot loops that Python makes slow (a worker's macro steps,
``master.workers.native``; the serial exchange, ``master.run.native_exchange``) have C
twins that make the same FMI calls in the same order with the same values. Each source
is compiled with the system C compiler (``$CC``, a command line such as ``ccache gcc``,
else ``cc`` or ``gcc``) into ``<user cache>/auvtrack/native`` (``platformdirs``), named
after the SHA-256 of the source and the compiler's flags and after the machine, and
loaded by every later process. Two processes compiling at once each write their own file
and rename it into place; one killed meanwhile leaves its ``.part`` file, which a later
compilation removes once it is an hour old. Without a compiler, without a user cache
folder (``master.usercache``), or when the compilation fails, ``library`` returns None and
the caller uses its Python loop: the same results. A compiler's error is kept beside the
library's name (``.failed``, its first line the compiler's command line), and this source
is not compiled again with that compiler (another ``$CC``, or a compiler installed later,
tries again); a compilation that did not finish (killed by a signal, over ``_COMPILE_S``
on a busy machine, the disk full) is no verdict on the source and is tried again by the
next process.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from master.errors import MasterError

_COMPILE_S = 60.0
_STALE_S = 3600.0  # a .part file this old belongs to no compilation still running
# IEEE arithmetic exactly as written (no fused multiply-add): the C loops must give
# Python's floats bit for bit
_FLAGS = ("-shared", "-fPIC", "-O2", "-ffp-contract=off", "-fvisibility=hidden", "-pthread")


def cache_folder() -> Path:
    """Where the compiled libraries are kept."""
    from master import usercache  # noqa: PLC0415 - only when a library is looked for
    return usercache.folder() / "native"


def _remove_stale_parts(folder: Path) -> None:
    """Remove what compilations that were killed left half written, once ``_STALE_S`` old."""
    now = time.time()
    for part in folder.glob("*.part"):
        try:
            if now - part.stat().st_mtime > _STALE_S:
                if part.is_dir():   # a compiler's temporary folder
                    shutil.rmtree(part, ignore_errors=True)
                else:
                    part.unlink()
        except OSError:
            pass


def _compiler() -> list[str]:
    """The C compiler's command line: ``$CC`` (e.g. "ccache gcc"), else ``cc`` or ``gcc``
    on the PATH; [] when there is none."""
    try:
        given = shlex.split(os.environ.get("CC", ""))
    except ValueError:  # unbalanced quotes: taken as one program, which then fails
        given = [os.environ["CC"]]
    return given or [c for c in (shutil.which("cc") or shutil.which("gcc"),) if c]


def _failed_with(failed: Path) -> str | None:
    """The compiler command line that could not compile the library of ``failed``."""
    try:
        return failed.read_text().partition("\n")[0]
    except OSError:
        return None


def _compile(source: Path, dest: Path, cc: list[str]) -> None:
    """``source`` compiled by ``cc`` into the shared library ``dest`` (renamed into place);
    the compiler's error kept in ``dest.failed`` (its first line ``cc``) when it refuses
    the source; nothing kept when the compilation did not finish."""
    failed = dest.with_suffix(".failed")
    dest.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_parts(dest.parent)
    fd, part = tempfile.mkstemp(prefix=dest.name + ".", suffix=".part", dir=dest.parent)
    os.close(fd)
    command = " ".join(cc)
    # the compiler's own temporary files (gcc's cc*.s, cc*.o) in a folder beside the
    # library, removed however the compilation ends (and, should this process be killed,
    # by a later compilation once stale, as the .part files): subprocess.run kills a
    # compiler it times out or that a signal interrupts (SIGKILL: gcc cannot remove them),
    # which left them in $TMPDIR
    scratch = tempfile.mkdtemp(prefix=dest.name + ".", suffix=".tmp.part", dir=dest.parent)
    try:
        proc = subprocess.run([*cc, *_FLAGS, "-o", part, str(source)], capture_output=True,
                              text=True, timeout=_COMPILE_S, stdin=subprocess.DEVNULL,
                              env=dict(os.environ, TMPDIR=scratch))
        if proc.returncode > 0:   # the compiler's verdict (< 0: killed by a signal)
            failed.write_text(f"{command}\n"
                              f"{proc.stderr or f'{command} exited with {proc.returncode}'}")
        elif proc.returncode == 0:
            os.replace(part, dest)
    except FileNotFoundError as e:   # no such program: $CC names none
        try:
            failed.write_text(f"{command}\n{type(e).__name__}: {e}")
        except OSError:
            pass
    except (OSError, subprocess.SubprocessError):   # a timeout, a full disk: try again later
        pass
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        if os.path.exists(part):
            os.unlink(part)


def library(source: Path):
    """``source`` as a loaded ``ctypes.CDLL`` (compiled first if needed), or None (see the
    module docstring)."""
    try:
        digest = hashlib.sha256(source.read_bytes() + " ".join(_FLAGS).encode()).hexdigest()[:16]
        dest = cache_folder() / f"{source.stem}-{digest}-{platform.machine()}.so"
        if not dest.exists():
            cc = _compiler()
            if cc and _failed_with(dest.with_suffix(".failed")) != " ".join(cc):
                _compile(source, dest, cc)
        if not dest.exists():
            return None
        return ctypes.CDLL(str(dest))
    except (OSError, MasterError):   # MasterError: no user cache folder to keep it in
        return None


def address(obj) -> int | None:
    """The C address of a ctypes function, pointer value or buffer (None: not one)."""
    if obj is None:
        return None
    if isinstance(obj, int):
        return obj
    if isinstance(obj, ctypes.c_void_p):
        return obj.value
    if isinstance(obj, ctypes._CFuncPtr):  # noqa: SLF001 - fmpy's bound C functions
        return ctypes.cast(obj, ctypes.c_void_p).value
    if isinstance(obj, ctypes.Array):
        return ctypes.addressof(obj)
    return None
