"""fmpy's FMI 2.0 C functions as the hot path calls them: bound once, no per-call wrapper.

Used by the master's exchange (``master.run.execution``) and by worker processes
(``master.workers.remote``) alike: ``exchange_call`` gives a get/set function to call as
``function(component, vrs, n, buffer)`` returning the fmi2Status, ``raw_function`` the
doStep, ``buffer_of`` a ctypes array for values of an FMI type and ``values_of`` a fast
reader of such an array.
"""

from __future__ import annotations

from ctypes import CFUNCTYPE, c_int, c_int64, c_size_t, c_void_p, cast, py_object

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2String, fmi2ValueReference

CTYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean, "String": fmi2String}
# the adapters' (``master.fmi.adapter``): FMI 3.0 has UInt64, and Binary (Python objects)
WIDE = {**CTYPE, "Integer": c_int64, "Binary": py_object}
WARNING = 1  # fmi2Warning; statuses above it are failures


def raw_function(fmu, name: str):
    """The FMU's C function ``name`` as fmpy bound it (argument types set), returning the
    fmi2Status; fmpy's Python wrapper (call logging, raising) is skipped on the hot path,
    unless an FMI call logger is set."""
    functions = getattr(fmu, "_functions", None)
    if functions is None or name not in functions or getattr(fmu, "fmiCallLogger", None) is not None:
        wrapped = getattr(fmu, name)

        def call(*args):
            try:
                wrapped(*args)
                return 0
            except FMICallException as e:
                return e.status
        return call
    return functions[name]


_STATUS_OF_POINTER = CFUNCTYPE(c_int)  # no declared arguments: the caller converts them


def exchange_call(fmu, name: str, n: int):
    """(function, component, n) for calling the get/set ``name`` as ``function(component,
    vrs, n, buffer)`` on the hot path: fmpy's C function without its declared argument
    types, with the component pointer and count already converted (as ``c_void_p`` and
    ``c_size_t``), which saves ctypes a conversion per argument and call; ``raw_function``'s
    function and plain values when fmpy's wrapper is in use."""
    function = raw_function(fmu, name)
    if getattr(function, "argtypes", None) is None:
        return function, fmu.component, n
    return _STATUS_OF_POINTER(cast(function, c_void_p).value), c_void_p(fmu.component), c_size_t(n)


_MEMORY_FORMAT = {"Real": "d", "Integer": "i", "Boolean": "i"}


def values_of(buf, kind: str):
    """A function returning ``buf``'s values as a list (through a memoryview of the
    buffer's own element type, which converts them in one C loop; Strings element by
    element)."""
    if kind not in _MEMORY_FORMAT:
        return lambda: buf[:]
    return memoryview(buf).cast("B").cast(buf._type_._type_).tolist  # "d", "i"; "l": 64-bit


def buffer_of(kind: str, n: int, memory=None, offset: int = 0, types: dict = CTYPE):
    """A ctypes array of ``n`` values of FMI type ``kind`` (its ctype in ``types``: FMI
    2.0's, or ``WIDE``); inside ``memory`` (a writable buffer, e.g. shared memory) at byte
    ``offset`` when given."""
    array = types[kind] * n
    return array() if memory is None else array.from_buffer(memory, offset)


def value_references(vrs) -> "fmi2ValueReference * n":
    """``vrs`` as a ctypes array of fmi2ValueReference."""
    return (fmi2ValueReference * len(vrs))(*vrs)
