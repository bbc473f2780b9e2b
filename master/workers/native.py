"""A worker's macro steps in C (``stepper.c``), where this machine can compile it.

A worker process (``master.workers.remote``) steps its FMU for the master: the pending
input sets, fmi2DoStep, the output gets, the hand-over through shared memory. In Python
the interpreter between those calls costs the paper's Estimator ~10 us per macro step
(docs/performance.md, "The worker's loop in C"), on the critical path of a parallel run.
``stepper.c`` makes the same FMI calls in the same order with the same values from C,
through the function pointers fmpy bound, and returns to Python for anything that is not a
step (requests).

The library is compiled once per machine into the user's cache (``master.native``) and
loaded by every later worker. Without a compiler, or when the compilation failed, or with
``AUVTRACK_WORKER_STEPS=python``, workers step in Python: the same results.
"""
from __future__ import annotations

import ctypes
import os
from ctypes import POINTER, Structure, c_double, c_int8, c_int32, c_size_t, c_void_p
from pathlib import Path

from master import native
from master.native import address

ENVIRONMENT = "AUVTRACK_WORKER_STEPS"  # "python": never the C loop
SOURCE = Path(__file__).resolve().parent / "stepper.c"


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


def library():
    """The loaded ``stepper.c`` (compiled first if needed, ``master.native``), or None (see
    the module docstring)."""
    if os.environ.get(ENVIRONMENT, "").strip().lower() == "python":
        return None
    lib = native.library(SOURCE)
    if lib is None:
        return None
    lib.stepper_run.argtypes = [POINTER(Stepper)]
    lib.stepper_run.restype = c_int32
    lib.stepper_sizes.argtypes = [c_int32]
    lib.stepper_sizes.restype = c_int32
    if (lib.stepper_sizes(0), lib.stepper_sizes(1)) != (ctypes.sizeof(Stepper),
                                                        ctypes.sizeof(Group)):
        return None
    return lib


def _groups(groups: list[tuple]):
    """A ``Group`` array of ``(function, component, vrs, n, buffer)`` tuples, or None when
    one is not made of C functions and buffers."""
    array = (Group * max(len(groups), 1))()
    for slot, (function, component, vrs, n, buffer) in zip(array, groups):
        parts = [address(function), address(component), address(vrs), address(buffer)]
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
    s.do_step, s.component = address(do_step), address(component)
    s.sets, s.n_sets = set_groups, len(sets)
    s.gets, s.n_gets = get_groups, len(gets)
    s.spin, s.parent = int(spin), parent
    s.spin_s, s.soon_s, s.poll_s = spin_s, soon_s, poll_s
    s.budget_s = spin_s
    run, keep = lib.stepper_run, (s, set_groups, get_groups)

    def steps() -> int:
        return run(keep[0])

    return steps
