"""FMI 1.0 and 3.0 instances for ``auvtrack check``: the FMI 2.0 calls the checks make (fmpy's
``FMU2Slave`` and ``FMU2Model`` method names: ``doStep``, ``newDiscreteStates``,
``getDerivatives``, ``getFMUstate``, ...) over the master's adapters of the other versions
(``master.fmi.fmi1``, ``master.fmi.fmi3``, ``master.fmi.me_calls``), so each check runs the
same sequence on every version and is named the same way.

* co-simulation: ``master.fmi.fmi1.Fmi1Slave`` and ``master.fmi.fmi3.Fmi3Slave`` (FMI 3.0:
  with fmi3SerializeFMUState / fmi3DeserializeFMUState);
* Model Exchange: ``MeModel`` over ``master.fmi.me_calls`` (FMI 1.0: fmiInitialize,
  fmiEventUpdate, no modes; FMI 3.0: fmi3UpdateDiscreteStates, the continuous states and
  event indicators counted by the FMU, arrays included);
* ``standard_name``: how the FMU's standard names the call the checks made, for the report
  (fmiInitializeSlave, fmi3UpdateDiscreteStates, ...).

FMI 3.0 variables are seen through the master's scalar view (``master.fmi.fmi3``: Float32
and Float64 as Real, the Int types as Integer, Binary as hexadecimal text, arrays element by
element as ``v[1]``, ``v[2]``, ...).
"""
from __future__ import annotations

import math
from pathlib import Path

from master.fmi.adapter import Adapter, call_name
from master.fmi.fmi3 import Fmi3Slave
from master.fmi.model import read_extracted

# the checks' calls that master.fmi.adapter.call_name does not know, by version
_OWN = {"NewDiscreteStates": {"1.0": "fmiEventUpdate", "3.0": "fmi3UpdateDiscreteStates"},
        "GetDerivatives": {"1.0": "fmiGetDerivatives",
                           "3.0": "fmi3GetContinuousStateDerivatives"},
        "GetNominalsOfContinuousStates": {"1.0": "fmiGetNominalContinuousStates"},
        "SerializeFMUstate": {"3.0": "fmi3SerializeFMUState"},
        "DeSerializeFMUstate": {"3.0": "fmi3DeserializeFMUState"},
        "SetupExperiment": {"1.0": "fmiSetTime (start time)"}}
# the status names of each version (index: the status)
PREFIX = {"1.0": "fmi", "2.0": "fmi2", "3.0": "fmi3"}
IMPLEMENTATION = {"cs": "CoSimulation", "me": "ModelExchange"}


def load(fmu: str | Path, unzipped: str | Path, interface: str):
    """The master's model (``master.fmi.model.FmuModel``) of an extracted FMU through
    ``interface`` ("cs", "me"); ``master.errors.MasterError`` for what the master cannot
    run (FMI 3.0 clocks, arrays without a fixed shape)."""
    return read_extracted(Path(fmu), Path(fmu).name, Path(unzipped), IMPLEMENTATION[interface])


def standard_name(model, function: str, failed: str | None = None) -> str:
    """``function`` (fmpy's FMI 2.0 method name, e.g. ``doStep``) as the FMU's standard
    names the call; ``failed``: the FMU's own function fmpy saw fail, when known."""
    if failed and not (failed.startswith("fmi2") and model.fmi_version != "2.0"):
        return "fmi" + failed[4:] if failed.startswith("fmi1") else failed
    bare = function[:1].upper() + function[1:]
    own = _OWN.get(bare, {}).get(model.fmi_version)
    if own:
        return own
    if model.fmi_version == "1.0" and bare in ("EnterInitializationMode",
                                               "ExitInitializationMode"):
        return "fmiInitialize" + ("Slave" if model.interface == "CoSimulation" else "")
    return call_name(model, "fmi2" + bare)


def instance(model, name: str, log, interface: str):
    """An instance (not yet instantiated) of ``model`` named ``name``, its messages into
    ``log.add``: the FMI 2.0 calls of ``interface`` over the model's version."""
    if interface == "me":
        return MeModel(model, name, log)
    if model.fmi_version == "1.0":
        from master.fmi.fmi1 import Fmi1Slave
        return Fmi1Slave(model, name, log)
    return Cs3Slave(model, name, log)


def fmi1_capability(unzipped: str | Path, name: str) -> bool:
    """An attribute of an FMI 1.0 co-simulation FMU's ``<Implementation>/.../<Capabilities>``
    (fmpy reads none of them), e.g. canBeInstantiatedOnlyOncePerProcess."""
    from lxml import etree
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    root = etree.parse(str(Path(unzipped, "modelDescription.xml")), parser).getroot()
    found = root.find(".//Implementation//Capabilities")
    return found is not None and found.get(name) in ("true", "1")


def sizes(fmu, md) -> tuple[int, int]:
    """(continuous states, event indicators): FMI 3.0 counts array elements (the FMU
    says), the others as the model description."""
    if isinstance(fmu, MeModel):
        return fmu.counts()
    return md.numberOfContinuousStates, md.numberOfEventIndicators


class Cs3Slave(Fmi3Slave):
    """``Fmi3Slave`` with the serialized FMU state (fmi3SerializeFMUState, ...)."""

    def serializeFMUstate(self, state):
        return self._slave.serializeFMUState(state)

    def deSerializeFMUstate(self, data):
        return self._slave.deserializeFMUState(data)


class MeModel(Adapter):
    """``FMU2Model``'s calls over the master's Model Exchange calls of FMI 1.0 or 3.0
    (``master.fmi.me_calls``)."""

    def __init__(self, model, name: str, log):
        from master.fmi.me_calls import calls_for
        calls = calls_for(model, name, log, can_roll_back=model.can_get_state)
        super().__init__(name, calls.fmu)
        self._calls, self.version = calls, model.fmi_version
        self.get, self.set = calls.get, calls.set
        self._functions_of = None

    def _f(self, key: str):
        if self._functions_of is None:
            self._functions_of = self._calls.functions()
        return self._functions_of[key]

    # life cycle
    def instantiate(self, callbacks=None, loggingOn=True):
        self._calls.instantiate(callbacks, loggingOn)
        self._functions_of = None

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
        super().setupExperiment(tolerance, startTime, stopTime)
        self._calls.setup(tolerance, startTime, stopTime)

    def enterInitializationMode(self): self._calls.enter_initialization()
    def exitInitializationMode(self): self._calls.exit_initialization()
    def enterEventMode(self): self._calls.enter_event_mode()
    def enterContinuousTimeMode(self): self._calls.enter_continuous_mode()
    def terminate(self): self._calls.terminate()
    def reset(self): self._calls.reset()

    def counts(self) -> tuple[int, int]:
        return self._calls.nx, self._calls.nz

    def newDiscreteStates(self):
        """fmi2NewDiscreteStates' six results (the two "changed" flags unknown: False)."""
        needed, terminate, next_time = self._calls.update()
        return needed, terminate, False, False, math.isfinite(next_time), next_time

    def completedIntegratorStep(self, noSetFMUStatePriorToCurrentPoint=True):
        return self._calls.completed_step()

    # the continuous part
    def setTime(self, t): self._f("set_time")(t)
    def getContinuousStates(self, x, n): self._f("get_x")(x, n)
    def setContinuousStates(self, x, n): self._f("set_x")(x, n)
    def getDerivatives(self, dx, n): self._f("get_dx")(dx, n)
    def getEventIndicators(self, z, n): self._f("get_z")(z, n)
    def getNominalsOfContinuousStates(self, x, n): self._f("get_nominals")(x, n)

    # FMU state (FMI 3.0)
    def getFMUstate(self): return self._calls.get_state()
    def setFMUstate(self, state): self._calls.set_state(state)
    def freeFMUstate(self, state): self._calls.free_state(state)
    def serializeFMUstate(self, state): return self._slave.serializeFMUState(state)
    def deSerializeFMUstate(self, data): return self._slave.deserializeFMUState(data)
