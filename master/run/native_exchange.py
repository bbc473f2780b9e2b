"""The macro step of a serial Jacobi run in C (``exchange.c``), where it can be.

``Execution.step_all``, ``read`` and ``write`` make 21 ctypes calls per macro step in the
paper's system (5 doSteps, 9 gets, 7 sets), each with its argument conversion and its
release and retaking of the GIL, plus the Python that copies values between buffers and
slots (docs/performance.md, "The serial exchange in C"). ``exchange_step`` makes the same
calls in the same order with the same values through the FMUs' C function pointers, in
one ctypes call. The slots of ``Execution.values`` are then filled from the buffers only
when somebody looks at them (``Exchange.fill``: a recorded row, an event).

It is used when every FMU is an FMI 2.0 co-simulation FMU stepped in the master's process
through fmpy's C functions (not adapted from FMI 1.0 or 3.0, not Model Exchange, no FMI
call logger, no worker process), the exchanged values are Reals, Integers or Booleans
and only Reals convert (factor and offset: the unit conversions and linear
transformations; an Integer or Enumeration mapping keeps the Python path), and the
algorithm steps every FMU every macro step without rollback (``Jacobi``). Elsewhere, with
``AUVTRACK_EXCHANGE=python``, or where the library cannot be compiled
(``master.native``), the Python path runs: the same results.
"""
from __future__ import annotations

import ctypes
import os
from ctypes import POINTER, Structure, c_double, c_int, c_int8, c_int32, c_size_t, c_void_p
from pathlib import Path

from master import native
from master.fmi.fmicall import values_of
from master.native import address

ENVIRONMENT = "AUVTRACK_EXCHANGE"  # "python": never the C step
SOURCE = Path(__file__).resolve().parent / "exchange.c"
DONE, FAILED_STEP, FAILED_GET, FAILED_SET = 0, 1, 2, 3
_ELEMENT = {"Real": c_double, "Integer": c_int, "Boolean": c_int}


class _Step(Structure):
    _fields_ = [("do_step", c_void_p), ("component", c_void_p)]


class _Call(Structure):
    _fields_ = [("function", c_void_p), ("component", c_void_p), ("vrs", c_void_p),
                ("n", c_size_t), ("buffer", c_void_p), ("real", c_int32),
                ("sources", POINTER(c_void_p)), ("converts", POINTER(c_int8)),
                ("factors", POINTER(c_double)), ("offsets", POINTER(c_double))]


class _Exchange(Structure):
    _fields_ = [("steps", POINTER(_Step)), ("n_steps", c_int32),
                ("gets", POINTER(_Call)), ("n_gets", c_int32),
                ("sets", POINTER(_Call)), ("n_sets", c_int32),
                ("failed", c_int32), ("status", c_int32)]


_loaded: list = []  # [library or None], once per process


def library():
    """The loaded ``exchange.c`` (compiled first if needed), or None."""
    if os.environ.get(ENVIRONMENT, "").strip().lower() == "python":
        return None
    if not _loaded:
        lib = native.library(SOURCE)
        if lib is not None:
            lib.exchange_step.argtypes = [POINTER(_Exchange), c_double, c_double]
            lib.exchange_step.restype = c_int32
            lib.exchange_sizes.argtypes = [c_int32]
            lib.exchange_sizes.restype = c_int32
            sizes = tuple(lib.exchange_sizes(i) for i in range(3))
            if sizes != tuple(ctypes.sizeof(t) for t in (_Exchange, _Call, _Step)):
                lib = None
        _loaded.append(lib)
    return _loaded[0]


def _c_function(obj) -> int | None:
    """The address of a C function (None: a Python function, e.g. fmpy's logging wrapper)."""
    return address(obj) if isinstance(obj, ctypes._CFuncPtr) else None  # noqa: SLF001


def _bound(call: _Call, function, component, vrs, n, buffer, kind: str) -> bool:
    """Fill ``call`` with ``function(component, vrs, n, buffer)``; False when it is not a
    C call on a Real, Integer or Boolean buffer."""
    element = _ELEMENT.get(kind)
    parts = (_c_function(function), address(component), address(vrs), address(buffer))
    if element is None or None in parts or getattr(buffer, "_type_", None) is not element:
        return False
    call.function, call.component, call.vrs, call.buffer = parts
    call.n = n.value if isinstance(n, c_size_t) else int(n)
    call.real = int(kind == "Real")
    return True


class Exchange:
    """``exchange.c``'s step over bound operations (``bind``): ``function(plan, t, h)``
    makes macro step (t, h) and returns ``DONE`` or the stage of the call that failed
    (``failed``)."""

    def __init__(self, lib, x: _Exchange, keep: list, fills: list):
        self.function, self.plan, self._keep = lib.exchange_step, x, keep
        self._fills = self._watched = fills

    def watch(self, slots) -> None:
        """Let ``fill(watched=True)`` fill only the groups that hold one of ``slots`` (None:
        every group)."""
        if slots is None:
            self._watched = self._fills
            return
        wanted = set(slots)
        self._watched = [(at, of) for at, of in self._fills if not wanted.isdisjoint(
            range(at.start, at.stop) if type(at) is slice else at)]

    def failed(self) -> tuple[int, int]:
        """After a failed step: the index of the failed call among the steps, gets or
        sets of its stage, and its status."""
        return self.plan.failed, self.plan.status

    def fill(self, values: list, watched: bool = False) -> None:
        """Every exchanged slot of ``values`` (``watched``: those of the groups ``watch``
        named) from the buffers, as ``read`` and ``write`` would have left it."""
        for slots, of in (self._watched if watched else self._fills):
            if type(slots) is slice:
                values[slots] = of()
            else:
                for j, v in zip(slots, of()):
                    values[j] = v


def bind(lib, do_steps: list, reads: list, writes: list, groups: list) -> Exchange | None:
    """An ``Exchange`` over ``Execution``'s operations, or None when one of them is not a C
    call on a Real, Integer or Boolean buffer or converts otherwise than by factor and
    offset. ``do_steps``: (index, fmi2DoStep, component) per FMU; ``reads``: the read
    operations; ``writes``: the write operations of ``groups`` (``WriteGroup``), in order.
    The C step uses their buffers and value references (and keeps them alive)."""
    keep: list = [do_steps, reads, writes]
    steps = (_Step * max(len(do_steps), 1))()
    for slot, (_index, do_step, component) in zip(steps, do_steps):
        slot.do_step, slot.component = _c_function(do_step), address(component)
        if slot.do_step is None or slot.component is None:
            return None
    source_of: dict[int, int] = {}  # slot -> address of its element in a get buffer
    gets = (_Call * max(len(reads), 1))()
    fills = []
    for slot, (get, c, vrs, n, buf, of, first, end, _slave, kind) in zip(gets, reads):
        if not _bound(slot, get, c, vrs, n, buf, kind):
            return None
        size = ctypes.sizeof(buf._type_)
        source_of.update({first + j: ctypes.addressof(buf) + j * size for j in range(end - first)})
        fills.append((slice(first, end), of))
    sets = (_Call * max(len(writes), 1))()
    for call, op, group in zip(sets, writes, groups):
        put, c, vrs, n, buf, _sources, converts, slots, _slave, kind = op
        if not _bound(call, put, c, vrs, n, buf, kind) or any(
                s not in source_of for s in group.sources):
            return None
        sources = (c_void_p * len(group.sources))(*(source_of[s] for s in group.sources))
        call.sources = ctypes.cast(sources, POINTER(c_void_p))
        keep.append(sources)
        if converts is not None:
            if kind != "Real" or not all(f is None or type(f) is tuple for f in converts):
                return None
            flags = (c_int8 * len(converts))(*(f is not None for f in converts))
            factors = (c_double * len(converts))(*(f[0] if f else 1.0 for f in converts))
            offsets = (c_double * len(converts))(*(f[1] if f else 0.0 for f in converts))
            call.converts = ctypes.cast(flags, POINTER(c_int8))
            call.factors = ctypes.cast(factors, POINTER(c_double))
            call.offsets = ctypes.cast(offsets, POINTER(c_double))
            keep.extend((flags, factors, offsets))
        fills.append((slots, values_of(buf, kind)))
    x = _Exchange()
    x.steps, x.n_steps = ctypes.cast(steps, POINTER(_Step)), len(do_steps)
    x.gets, x.n_gets = ctypes.cast(gets, POINTER(_Call)), len(reads)
    x.sets, x.n_sets = ctypes.cast(sets, POINTER(_Call)), len(writes)
    keep.extend((steps, gets, sets))
    return Exchange(lib, x, keep, fills)

