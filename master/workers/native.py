"""A worker's macro steps in C (``stepper.c``), where this machine can compile it.

A worker process (``master.workers.remote``) steps its FMU for the master: the pending
input sets, fmi2DoStep, the output gets, the hand-over through shared memory. In Python
the interpreter between those calls costs the paper's Estimator ~10 us per macro step
(docs/performance.md, "The worker's loop in C"), on the critical path of a parallel run.
``stepper.c`` makes the same FMI calls in the same order with the same values from C,
through the function pointers fmpy bound, and returns to Python for anything that is not a
step (requests).

The library is compiled once per machine with the system C compiler (``$CC``, else ``cc``
or ``gcc``) into ``<user cache>/auvtrack/native`` (``platformdirs``; named after the
source's SHA-256 and the machine), and loaded by every later worker; two workers compiling
at once each write their own file and rename it into place (one killed meanwhile leaves
its ``.part`` file: a later compilation removes it once it is an hour old). Without a
compiler, or when the compilation fails (its error is kept beside the library's name, and
it is not tried again for this source), or with ``AUVTRACK_WORKER_STEPS=python``, workers
step in Python: the same results.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import time
from ctypes import POINTER, Structure, c_double, c_int8, c_int32, c_size_t, c_void_p
from pathlib import Path

ENVIRONMENT = "AUVTRACK_WORKER_STEPS"  # "python": never the C loop
SOURCE = Path(__file__).resolve().parent / "stepper.c"
_COMPILE_S = 60.0
_STALE_S = 3600.0  # a .part file this old belongs to no compilation still running


class Group(Structure):
    """One set or get group: ``function(component, vrs, n, buffer)``."""
    _fields_ = [("function", c_void_p), ("component", c_void_p), ("vrs", c_void_p),
                ("n", c_size_t), ("buffer", c_void_p)]


class Stepper(Structure):
    """``stepper.c``'s Stepper: the shared words, the FMU's functions, the waiting policy."""
    _fields_ = [("time", POINTER(c_double)), ("control", POINTER(c_int32)),
                ("pending", POINTER(c_int8)), ("busy", POINTER(c_double)),
                ("go", c_void_p), ("done", c_void_p),
                ("do_step", c_void_p), ("component", c_void_p),
                ("sets", POINTER(Group)), ("n_sets", c_int32),
                ("gets", POINTER(Group)), ("n_gets", c_int32),
                ("spin", c_int32), ("parent", c_int32),
                ("spin_s", c_double), ("soon_s", c_double), ("poll_s", c_double),
                ("budget_s", c_double)]


def _cache_folder() -> Path:
    import platformdirs  # noqa: PLC0415 - only when the library is looked for
    return Path(platformdirs.user_cache_dir("auvtrack", appauthor=False)) / "native"


def _remove_stale_parts(folder: Path) -> None:
    """Remove what compilations that were killed (their worker with them) left half
    written, once they are ``_STALE_S`` old."""
    now = time.time()
    for part in folder.glob("*.part"):
        try:
            if now - part.stat().st_mtime > _STALE_S:
                part.unlink()
        except OSError:
            pass


def _compile(dest: Path) -> None:
    """``SOURCE`` compiled into the shared library ``dest`` (renamed into place); its
    error kept in ``dest.failed`` when it cannot be."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return
    failed = dest.with_suffix(".failed")
    dest.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_parts(dest.parent)
    fd, part = tempfile.mkstemp(prefix=dest.name + ".", suffix=".part", dir=dest.parent)
    os.close(fd)
    try:
        proc = subprocess.run([cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-o",
                               part, str(SOURCE), "-pthread"], capture_output=True,
                              text=True, timeout=_COMPILE_S, stdin=subprocess.DEVNULL)
        if proc.returncode != 0:
            failed.write_text(proc.stderr or f"{cc} exited with {proc.returncode}")
            return
        os.replace(part, dest)
    except (OSError, subprocess.SubprocessError) as e:
        try:
            failed.write_text(f"{type(e).__name__}: {e}")
        except OSError:
            pass
    finally:
        if os.path.exists(part):
            os.unlink(part)


def library():
    """The loaded ``stepper.c`` (compiled first if needed), or None (see the module
    docstring)."""
    if os.environ.get(ENVIRONMENT, "").strip().lower() == "python":
        return None
    try:
        digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]
        dest = _cache_folder() / f"stepper-{digest}-{platform.machine()}.so"
        if not dest.exists() and not dest.with_suffix(".failed").exists():
            _compile(dest)
        if not dest.exists():
            return None
        lib = ctypes.CDLL(str(dest))
        lib.stepper_run.argtypes = [POINTER(Stepper)]
        lib.stepper_run.restype = c_int32
        lib.stepper_sizes.argtypes = [c_int32]
        lib.stepper_sizes.restype = c_int32
        if (lib.stepper_sizes(0), lib.stepper_sizes(1)) != (ctypes.sizeof(Stepper),
                                                            ctypes.sizeof(Group)):
            return None
        return lib
    except OSError:
        return None


def _address(obj) -> int | None:
    """The C address of a ctypes function, pointer value or buffer (None: not one)."""
    if obj is None:
        return None
    if isinstance(obj, int):
        return obj
    if isinstance(obj, c_void_p):
        return obj.value
    if isinstance(obj, ctypes._CFuncPtr):  # noqa: SLF001 - fmpy's bound C functions
        return ctypes.cast(obj, c_void_p).value
    if isinstance(obj, ctypes.Array):
        return ctypes.addressof(obj)
    return None


def _groups(groups: list[tuple]):
    """A ``Group`` array of ``(function, component, vrs, n, buffer)`` tuples, or None when
    one is not made of C functions and buffers."""
    array = (Group * max(len(groups), 1))()
    for slot, (function, component, vrs, n, buffer) in zip(array, groups):
        parts = [_address(function), _address(component), _address(vrs), _address(buffer)]
        if None in parts or not isinstance(function, ctypes._CFuncPtr):  # noqa: SLF001
            return None
        slot.function, slot.component, slot.vrs, slot.buffer = parts
        slot.n = n.value if isinstance(n, c_size_t) else int(n)
    return array


def stepper(lib, shared, do_step, component, sets: list[tuple], gets: list[tuple], *,
            spin: bool, parent: int, spin_s: float, soon_s: float, poll_s: float):
    """A function ``run() -> int`` that makes the posted step and every further one in C
    (``stepper_run``: 1 when a request came, 0 when the master is gone), or None when the
    FMU's functions are not all C functions (an adapter's, fmpy's logging wrappers)."""
    if not isinstance(do_step, ctypes._CFuncPtr):  # noqa: SLF001
        return None
    set_groups, get_groups = _groups(sets), _groups(gets)
    if set_groups is None or get_groups is None:
        return None
    s = Stepper()
    s.time = ctypes.cast(ctypes.addressof(shared.time), POINTER(c_double))
    s.control = ctypes.cast(ctypes.addressof(shared.control), POINTER(c_int32))
    s.pending = ctypes.cast(ctypes.addressof(shared.pending), POINTER(c_int8))
    s.busy = ctypes.pointer(shared.busy)
    s.go, s.done = shared.go.address(), shared.done.address()
    s.do_step, s.component = _address(do_step), _address(component)
    s.sets, s.n_sets = set_groups, len(sets)
    s.gets, s.n_gets = get_groups, len(gets)
    s.spin, s.parent = int(spin), parent
    s.spin_s, s.soon_s, s.poll_s = spin_s, soon_s, poll_s
    s.budget_s = spin_s
    run, keep = lib.stepper_run, (s, set_groups, get_groups)

    def steps() -> int:
        return run(keep[0])

    return steps
