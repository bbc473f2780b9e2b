"""FMI 3.0 co-simulation FMUs (fmpy's ``FMU3Slave``) in the master.

The scalar view (``scalar_description``): the master connects, sets and records FMI 2.0
families, so each FMI 3.0 variable is shown as one of them: Float32/Float64 -> Real,
Int8..UInt64 -> Integer (64-bit buffers), Boolean, String, Enumeration (through Integer),
and Binary, a family of its own whose values the master holds, connects and records as
hexadecimal text (as FMI 3.0 writes a Binary's start value; NUL bytes included); an
array ``v`` of shape (n1, n2, ...) as one scalar per element, ``v[i]`` or ``v[i,j]``
(1-based, row-major, as FMI 3.0 serializes arrays), with value references of their own
past the FMU's largest. Refused in one line: Clock variables, arrays without a fixed
shape.

``Fmi3Slave``: ``FMU2Slave``'s calls (``master.fmi.adapter``) on an ``FMU3Slave``,
instantiated without event mode and without early return; fmi3DoStep's
``terminateSimulation`` reads as FMI 2.0's discard with fmi2Terminated true (the run ends);
an early return is refused. FMU state: fmi3Get/Set/FreeFMUState.
"""

from __future__ import annotations

import copy
import math
from ctypes import byref
from itertools import product

from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3LogMessageCallback

from master.errors import MasterError
from master.fmi.adapter import Adapter

FAMILY = {"Float32": "Real", "Float64": "Real", "Boolean": "Boolean", "String": "String",
          "Enumeration": "Enumeration", "Binary": "Binary",
          **{t: "Integer" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                                    "Int64", "UInt64")}}
_CALL = {"Enumeration": "Int64"}  # FMI 3.0 gets and sets enumerations as Int64


def _elements(shape) -> list[tuple[int, str]]:
    """(flat index, ``[i,j,...]`` suffix) of every element, row-major, 1-based."""
    return [(k, "[" + ",".join(str(i + 1) for i in idx) + "]")
            for k, idx in enumerate(product(*(range(n) for n in shape)))]


def scalar_description(description, display: str):
    """(a copy of ``description`` whose modelVariables and initialUnknowns are the scalar
    view, {view value reference: (FMI 3.0 type, value reference, flat index or None,
    element count)})."""
    view, where, of = [], {}, {}
    next_vr = 1 + max((v.valueReference for v in description.modelVariables), default=0)
    for v in description.modelVariables:
        if v.type == "Clock" or getattr(v, "clocks", None):
            raise MasterError(f"{display}: FMI 3.0 clocks are not supported (variable '{v.name}')")
        shape = tuple(getattr(v, "shape", None) or ()) if v.dimensions else ()
        if v.dimensions and (not shape or any(n is None for n in shape)):
            raise MasterError(f"{display}: FMI 3.0 array '{v.name}' without a fixed shape is "
                              "not supported")
        family = FAMILY[v.type]
        if not shape:
            scalar = copy.copy(v)
            scalar.type = family
            view.append(scalar)
            where[v.valueReference] = (v.type, v.valueReference, None, 1)
            of[id(v)] = [scalar]
            continue
        starts = str(v.start).split() if v.start is not None else None
        count = math.prod(shape)
        of[id(v)] = []
        for k, suffix in _elements(shape):
            element = copy.copy(v)
            element.name, element.type, element.valueReference = v.name + suffix, family, next_vr
            element.dimensions = []
            element.start = starts[k] if starts and len(starts) == count else (
                starts[0] if starts else None)
            where[next_vr] = (v.type, v.valueReference, k, count)
            next_vr += 1
            view.append(element)
            of[id(v)].append(element)
    unknowns = []
    for u in description.initialUnknowns:
        deps = None if u.dependencies is None else [
            e for d in u.dependencies for e in of.get(id(d), [])]
        for element in of.get(id(u.variable), []):
            entry = copy.copy(u)
            entry.variable, entry.dependencies = element, deps
            unknowns.append(entry)
    scalar = copy.copy(description)
    scalar.modelVariables, scalar.initialUnknowns = view, unknowns
    return scalar, where


class Fmi3Values:
    """Get and set on the scalar view of an FMI 3.0 instance (``scalar_description``): a
    call of a family's view references becomes one fmi3Get/Set call per FMI 3.0 type, of
    whole arrays (an element set writes the array back with the others unchanged)."""

    def __init__(self, instance, where: dict):
        self._slave = instance  # fmpy's FMU3Slave or FMU3Model
        self._where = where
        self._plans: dict = {}

    def _plan(self, vrs: list[int]):
        """[(FMI 3.0 type, its value references, element count, [(position, offset)])]."""
        key = tuple(vrs)
        if key not in self._plans:
            groups: dict[str, tuple[list, list, list]] = {}
            for pos, vr in enumerate(vrs):
                kind, real, k, count = self._where[vr]
                real_vrs, offsets, picks = groups.setdefault(kind, ([], [0], []))
                if real not in real_vrs:
                    real_vrs.append(real)
                    offsets.append(offsets[-1] + count)
                picks.append((pos, offsets[real_vrs.index(real)] + (k or 0)))
            self._plans[key] = [(kind, r, o[-1], p) for kind, (r, o, p) in groups.items()]
        return self._plans[key]

    def _read(self, kind: str, real_vrs: list[int], n: int) -> list:
        values = getattr(self._slave, f"get{_CALL.get(kind, kind)}")(real_vrs, n)
        if kind == "String":
            return [v.encode() for v in values]  # as FMI 2.0's
        if kind == "Binary":
            return [(v or b"").hex() for v in values]  # as FMI 3.0 writes a Binary's start
        return values

    def get(self, family: str, vrs: list[int]) -> list:
        out = [None] * len(vrs)
        for kind, real_vrs, n, picks in self._plan(vrs):
            values = self._read(kind, real_vrs, n)
            for pos, offset in picks:
                out[pos] = values[offset]
        return out

    def set(self, family: str, vrs: list[int], values: list) -> None:
        for kind, real_vrs, n, picks in self._plan(vrs):
            if n == len(real_vrs):  # scalars only
                new = [None] * n
            else:  # array elements: the others keep their values
                new = self._read(kind, real_vrs, n)
            for pos, offset in picks:
                new[offset] = values[pos]
            if kind == "String":  # fmpy encodes str
                new = [v.decode() if isinstance(v, bytes) else v for v in new]
            elif kind == "Binary":
                new = [bytes.fromhex(v) for v in new]
            getattr(self._slave, f"set{_CALL.get(kind, kind)}")(real_vrs, new)


def log_message(log, name: str):
    """fmpy's FMI 3.0 logMessage callback, into ``log`` (``master.run.slave.FmuLog``)."""
    instance = name.encode()

    def message(_env, status, _category, text):
        log.add(instance, status, text)
    return message


class Fmi3Slave(Adapter):
    """An FMI 3.0 co-simulation instance behind ``FMU2Slave``'s calls."""

    ended_by = "its fmi3DoStep returned terminateSimulation = true"

    def __init__(self, model, name: str, log):
        md = model.description
        super().__init__(name, FMU3Slave(guid=md.guid, unzipDirectory=str(model.unzipdir),
                                         modelIdentifier=model.model_identifier,
                                         instanceName=name))
        self._log = log
        self._values = Fmi3Values(self._slave, model.scalars)
        self.get, self.set = self._values.get, self._values.set
        self._can_state = bool(md.coSimulation.canGetAndSetFMUstate)
        self._flags = [fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()]
        self._refs = [byref(f) for f in self._flags]
        self.terminated = False

    def instantiate(self, callbacks=None, loggingOn=True):
        self._slave.instantiate(visible=False, loggingOn=loggingOn, eventModeUsed=False,
                                earlyReturnAllowed=False,
                                logMessage=log_message(self._log, self.name))

    def enterInitializationMode(self):
        self._slave.enterInitializationMode(self.tolerance, self.start_time, self.stop_time)

    def exitInitializationMode(self):
        self._slave.exitInitializationMode()

    def fmi2DoStep(self, _c, t, h, _new_step):
        """fmi3DoStep(t, h); ``terminateSimulation`` -> discard, with ``terminated`` set."""
        s = self._slave
        try:
            s.fmi3DoStep(s.component, t, h, fmi3Boolean(not self._can_state), *self._refs)
        except FMICallException as e:
            self.terminated, self.failed_call = bool(self._flags[1].value), e.function
            return e.status
        if self._flags[2].value:
            raise MasterError(f"component '{self.name}': FMI 3.0 early return is not supported "
                              f"(at t={t!r})")
        if self._flags[1].value:
            self.terminated = True
            return 2
        return 0

    def getBooleanStatus(self, _kind):
        return self.terminated

    def getRealStatus(self, _kind):
        """fmi3DoStep's lastSuccessfulTime of the last step (FMI 2.0's fmi2LastSuccessfulTime)."""
        return self._flags[3].value

    def getFMUstate(self): return self._slave.getFMUState()
    def setFMUstate(self, state): self._slave.setFMUState(state)
    def freeFMUstate(self, state): self._slave.freeFMUState(state)

    def restarted(self):
        self.terminated = False
