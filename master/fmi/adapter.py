"""FMU2Slave's interface, as the master calls it, over an FMU of another FMI version.

The master's code paths are written for fmpy's ``FMU2Slave`` (``master.run.execution``,
``master.run.initialization``); an FMI 1.0 or 3.0 co-simulation FMU or a Model Exchange FMU
takes part through an adapter that offers the same calls (``master.fmi.fmi1``,
``master.fmi.fmi3``, ``master.fmi.me``), in the master's process or a worker's
(``master.workers.remote``), so the FMI 2.0 path stays as it is. What an adapter gives:

* ``get<Family>(vrs)`` / ``set<Family>(vrs, values)`` for the FMI 2.0 families Real,
  Integer, Boolean, String (``master.run.wiring``), on the model's scalar view
  (``master.fmi.model``: FMI 3.0 types and array elements mapped onto those families);
* ``exchange(direction, family, vrs)``: the hot-path call ``(function, None, n, buffer)``
  as ``Slave.exchange`` returns it (Integers in 64-bit buffers: FMI 3.0 has UInt64);
* ``fmi2DoStep(component, t, h, new_step)`` returning the status (``raw_function`` calls
  it like fmpy's C function) and the life-cycle calls (``setupExperiment``,
  ``enterInitializationMode``, ...). A failure raises fmpy's ``FMICallException``.
"""

from __future__ import annotations

from fmpy.fmi1 import FMICallException

from master.fmi.fmicall import WIDE, buffer_of


class Adapter:
    """The shared part: the per-family get/set and the hot-path exchange."""

    component = None  # the adapters' own functions ignore the component argument
    failed_call = None  # the FMU's own function that failed last (its name), if known
    ended_by = "it returned terminateSimulation = true"  # how it asked to end the run

    @property
    def _functions(self) -> dict:
        """What ``master.fmi.fmicall.raw_function`` takes as the C functions: fmi2DoStep,
        returning the status."""
        return {"fmi2DoStep": self.fmi2DoStep}

    def __init__(self, name: str, slave):
        self.name = name
        self._slave = slave  # fmpy's FMU1Slave or FMU3Slave
        self.start_time, self.stop_time, self.tolerance = 0.0, None, None

    # --- to be given by a version --------------------------------------------------------
    def get(self, family: str, vrs: list[int]) -> list: raise NotImplementedError
    def set(self, family: str, vrs: list[int], values: list) -> None: raise NotImplementedError
    def restarted(self) -> None: """After a reset: the version's own flags back to new."""

    # --- life cycle, alike in fmpy's classes -------------------------------------------------
    def reset(self):
        self._slave.reset()
        self.restarted()

    def terminate(self): self._slave.terminate()
    def freeInstance(self): self._slave.freeInstance()
    def freeLibrary(self): self._slave.freeLibrary()

    # --- FMU2Slave's calls -----------------------------------------------------------------
    def doStep(self, currentCommunicationPoint, communicationStepSize,
               noSetFMUStatePriorToCurrentPoint=True):
        status = self.fmi2DoStep(None, currentCommunicationPoint, communicationStepSize, True)
        if status > 1:
            raise FMICallException(function=self.failed_call or "fmi2DoStep", status=status)
        return status

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
        self.tolerance, self.start_time, self.stop_time = tolerance, startTime, stopTime

    def getReal(self, vrs): return self.get("Real", list(vrs))
    def getInteger(self, vrs): return self.get("Integer", list(vrs))
    def getBoolean(self, vrs): return self.get("Boolean", list(vrs))
    def getString(self, vrs): return self.get("String", list(vrs))
    def setReal(self, vrs, values): self.set("Real", list(vrs), list(values))
    def setInteger(self, vrs, values): self.set("Integer", list(vrs), list(values))
    def setBoolean(self, vrs, values): self.set("Boolean", list(vrs), list(values))
    def setString(self, vrs, values): self.set("String", list(vrs), list(values))
    def getBinary(self, vrs): return self.get("Binary", list(vrs))
    def setBinary(self, vrs, values): self.set("Binary", list(vrs), list(values))

    def exchange(self, direction: str, family: str, vrs, buf=None):
        """``(function, None, n, buffer)``: ``function(None, vrs, n, buffer)`` gets or sets
        ``vrs`` through ``buffer`` (``buf``, e.g. in a worker's shared memory, or a new one
        of ``master.fmi.fmicall.WIDE``'s types) and returns the status (0, or the failure's)."""
        vrs = list(vrs)
        buf = buffer_of(family, len(vrs), types=WIDE) if buf is None else buf
        get, put = self.get, self.set

        def read(_c, _vrs, _n, buffer):
            try:
                buffer[:] = get(family, vrs)
                return 0
            except FMICallException as e:
                self.failed_call = e.function
                return e.status

        def write(_c, _vrs, _n, buffer):
            try:
                put(family, vrs, buffer[:])
                return 0
            except FMICallException as e:
                self.failed_call = e.function
                return e.status
        return (read if direction == "Get" else write), None, len(vrs), buf


_FMI1 = {"CoSimulation": {"Instantiate": "InstantiateSlave", "EnterInitializationMode":
                          "InitializeSlave", "ExitInitializationMode": "InitializeSlave",
                          "Terminate": "TerminateSlave", "Reset": "ResetSlave",
                          "FreeInstance": "FreeSlaveInstance"},
         "ModelExchange": {"Instantiate": "InstantiateModel", "EnterInitializationMode":
                           "Initialize", "ExitInitializationMode": "Initialize",
                           "FreeInstance": "FreeModelInstance"}}
_FMI3 = {"Instantiate": {"CoSimulation": "InstantiateCoSimulation",
                         "ModelExchange": "InstantiateModelExchange"},
         "SetupExperiment": "EnterInitializationMode", "GetFMUstate": "GetFMUState",
         "SetFMUstate": "SetFMUState", "FreeFMUstate": "FreeFMUState"}


def call_name(model, function: str, failed: str | None = None) -> str:
    """The name, as ``model``'s standard spells it, of the call the master made as FMI
    2.0's ``function``: ``failed`` (the FMU's own function that failed, as fmpy names it)
    when known, else the version's counterpart (a Model Exchange step: the integration)."""
    if failed:
        return "fmi" + failed[4:] if failed.startswith("fmi1") else failed
    if model.fmi_version == "2.0" and model.interface == "CoSimulation":
        return function
    bare = function[4:]
    if function == "fmi2DoStep" and model.interface == "ModelExchange":
        return f"the integration by the master (FMI {model.fmi_version} Model Exchange)"
    if model.fmi_version == "1.0":
        return "fmi" + _FMI1[model.interface].get(bare, bare)
    if model.fmi_version == "3.0":
        own = _FMI3.get(bare, bare)
        return "fmi3" + (own[model.interface] if isinstance(own, dict) else own)
    return function
