"""The values of an FMU's inputs and outputs in C memory, shared with our FMI binary.

A ``Store`` holds every input and output of a slave in ctypes arrays (one per type: Reals
as double, Integers and Booleans as int, as in the FMI 2.0 C API), with the inputs and the
outputs of each type in contiguous slots. The slave's attributes for these variables are
properties over the arrays (``install_properties``), so the arrays are the variables'
only storage: whatever path reads or writes them, Python or C, sees the same values.

Our FMI binary (``fmus/native/fmi2_python.c``) asks a slave it has just constructed (in
``fmi2Instantiate`` and ``fmi2Reset``) for the store's address (``address``, through the
slave's ``_auvtrack_store``). While ``ready`` is 1 (Step mode, no error, set by the
slave), the binary answers ``fmi2Get*`` of these variables and ``fmi2Set*`` of inputs (finite Reals only)
from the arrays without calling Python, and ``fmi2DoStep`` calls the store's ``step``
function directly (not the slave's ``do_step``); any other call, or any call that names another
variable, goes to the slave's methods. Without our binary (pythonfmu's own, e.g. win64)
nobody asks for the store and the slave works the same, through Python.

Layout shared with ``fmi2_python.c``: per value reference ``vr`` < ``n_vr``, ``code[vr]``
is 0 (not in the store) or a type (1 Real, 2 Integer, 3 Boolean) plus 4 when the
variable is an input (settable), and ``slot[vr]`` its index in that type's array.
"""
from __future__ import annotations

import ctypes
from ctypes import POINTER, c_double, c_int, c_ubyte, c_uint

from fmus.contract import BOOLEAN, INTEGER, REAL, Variable

TYPE_CODE = {REAL: 1, INTEGER: 2, BOOLEAN: 3}
SETTABLE = 4
_CTYPE = {REAL: c_double, INTEGER: c_int, BOOLEAN: c_int}


class Store(ctypes.Structure):
    """The C view (``AuvtrackStore`` in fmi2_python.c); the arrays stay owned by Python."""

    _fields_ = [("ready", c_int), ("n_vr", c_uint), ("code", POINTER(c_ubyte)),
                ("slot", POINTER(c_uint)), ("real", POINTER(c_double)),
                ("integer", POINTER(c_int)), ("boolean", POINTER(c_int)),
                ("step", ctypes.py_object)]


def layout(inputs: tuple[Variable, ...], outputs: tuple[Variable, ...]
           ) -> dict[str, tuple[str, int]]:
    """name -> (type, slot): per type, the inputs first, then the outputs, in order."""
    slots: dict[str, tuple[str, int]] = {}
    count = dict.fromkeys(TYPE_CODE, 0)
    for var in (*inputs, *outputs):
        slots[var.name] = (var.type, count[var.type])
        count[var.type] += 1
    return slots


def install_properties(cls, slots: dict[str, tuple[str, int]]) -> None:
    """Make each variable in ``slots`` a property of ``cls`` over its store array
    (``self._real``, ``self._integer`` or ``self._boolean`` at its slot; Booleans read
    back as bool)."""
    for name, (kind, slot) in slots.items():
        setattr(cls, name, _property(kind, slot))


def _property(kind: str, slot: int) -> property:
    if kind == BOOLEAN:
        return property(lambda self: bool(self._boolean[slot]),
                        lambda self, v: self._boolean.__setitem__(slot, bool(v)))
    if kind == INTEGER:
        return property(lambda self: self._integer[slot],
                        lambda self, v: self._integer.__setitem__(slot, v))
    return property(lambda self: self._real[slot],
                    lambda self, v: self._real.__setitem__(slot, v))


def reader(cls, names: tuple[str, ...]):
    """A function ``self -> tuple`` of the variables ``names`` of a ``cls`` instance, each as
    its property gives it (``install_properties``), read from the store arrays in one Python
    call instead of one property call per variable (the adapters' inputs, every step)."""
    items = []
    for name in names:
        kind, slot = cls._slots[name]
        items.append({BOOLEAN: f"bool(s._boolean[{slot}])", INTEGER: f"s._integer[{slot}]",
                      REAL: f"s._real[{slot}]"}[kind])
    code = compile(f"lambda s: ({', '.join(items)},)", f"<reader of {cls.__name__}>", "eval")
    return eval(code)  # noqa: S307 - the source is built from slot numbers alone


class Values:
    """The arrays of one slave instance and the C ``Store`` describing them."""

    def __init__(self, slots: dict[str, tuple[str, int]], inputs: set[str],
                 vrs: dict[str, int]):
        sizes = dict.fromkeys(TYPE_CODE, 0)
        for kind, slot in slots.values():
            sizes[kind] = max(sizes[kind], slot + 1)
        self.arrays = {kind: (_CTYPE[kind] * max(n, 1))() for kind, n in sizes.items()}
        n_vr = max(vrs.values(), default=-1) + 1
        self._code = (c_ubyte * max(n_vr, 1))()
        self._slot = (c_uint * max(n_vr, 1))()
        for name, (kind, slot) in slots.items():
            vr = vrs[name]
            self._code[vr] = TYPE_CODE[kind] | (SETTABLE if name in inputs else 0)
            self._slot[vr] = slot
        self.slots = slots
        a = self.arrays
        self.store = Store(0, n_vr, self._code, self._slot, a[REAL], a[INTEGER], a[BOOLEAN])

    def set_step(self, step) -> None:
        """The function our binary's fmi2DoStep calls directly in Step mode:
        ``step(t, h) -> int``, 0 when done and nothing to report, 1 to have
        fmi2DoStep call the slave's ``do_step`` for the outcome, 2 the same after a
        KeyboardInterrupt (see fmi2_python.c)."""
        self.store.step = step

    def runs(self, names: list[str]) -> list[tuple[object, slice, slice]]:
        """(array, slots, positions) per run of ``names`` that are consecutive slots of one
        type: ``array[slots] = values[positions]`` sets them from ``values`` (in the order
        of ``names``)."""
        runs: list[list] = []
        for position, name in enumerate(names):
            kind, slot = self.slots[name]
            if runs and runs[-1][0] == kind and runs[-1][2] == slot and runs[-1][4] == position:
                runs[-1][2], runs[-1][4] = slot + 1, position + 1
            else:
                runs.append([kind, slot, slot + 1, position, position + 1])
        return [(self.arrays[kind], slice(lo, hi), slice(a, b)) for kind, lo, hi, a, b in runs]

    def set_ready(self, ready: bool) -> None:
        self.store.ready = 1 if ready else 0

    def address(self) -> int:
        """The address of the C ``Store``, which our FMI binary reads once the slave is
        constructed (``_auvtrack_store``); the arrays live as long as this object."""
        return ctypes.addressof(self.store)
