"""FMI 1.0 co-simulation FMUs (fmpy's ``FMU1Slave``) in the master.

``Fmi1Slave``: ``FMU2Slave``'s calls (``master.fmi.adapter``) on an ``FMU1Slave``. FMI 1.0
has no initialization mode: start values and inputs are set on the instantiated slave,
then ``fmiInitializeSlave(tStart, stopTime)``; so the instance is initialized by the
first get (the master's initialization sets an FMU's inputs before it reads the outputs
that depend on them; an FMI 1.0 FMU has no InitialUnknowns, so each output depends on
every input) or at the latest when initialization mode ends. No FMU state (rollback is
refused for it, as for any FMU that cannot get its state), no terminate request.

fmpy 0.3.32 declares the status of nine FMI 1.0 functions as a char pointer (a non-OK
status would be read as an address); they are read as the ``fmiStatus`` they are.
"""

from __future__ import annotations

import ctypes
from ctypes import byref

from fmpy import calloc, free
from fmpy.fmi1 import (FMU1Slave, fmi1CallbackAllocateMemoryTYPE, fmi1CallbackFreeMemoryTYPE,
                       fmi1CallbackFunctions, fmi1CallbackLoggerTYPE, fmi1True)

from master.fmi.adapter import Adapter

_STATUS_FUNCTIONS = ("fmi1InitializeSlave", "fmi1DoStep", "fmi1CancelStep",
                     "fmi1SetRealInputDerivatives", "fmi1GetRealOutputDerivatives",
                     "fmi1GetStatus", "fmi1GetRealStatus", "fmi1GetIntegerStatus",
                     "fmi1GetBooleanStatus", "fmi1GetStringStatus")


def read_statuses(slave: FMU1Slave) -> FMU1Slave:
    """``slave`` with its status-returning functions read as ``int`` (see the module)."""
    for name in _STATUS_FUNCTIONS:
        function = slave._functions.get(name)
        if function is not None and function.restype is ctypes.c_char_p:
            function.restype = ctypes.c_int
    return slave


def callback_functions(log) -> fmi1CallbackFunctions:
    """FMI 1.0's callback functions, the logger into ``log`` (``master.run.slave.FmuLog``; the
    variadic message formatted by fmpy's logger proxy where fmpy has it)."""
    def logger(_c, instance_name, status, _category, message):
        log.add(instance_name, status, message)
    functions = fmi1CallbackFunctions()
    functions.logger = fmi1CallbackLoggerTYPE(logger)
    functions.allocateMemory = fmi1CallbackAllocateMemoryTYPE(calloc)
    functions.freeMemory = fmi1CallbackFreeMemoryTYPE(free)
    functions.stepFinished = None
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(functions))
    except Exception:
        pass
    return functions


class Fmi1Slave(Adapter):
    """An FMI 1.0 co-simulation instance behind ``FMU2Slave``'s calls."""

    def __init__(self, model, name: str, log):
        md = model.description
        super().__init__(name, read_statuses(FMU1Slave(
            guid=md.guid, unzipDirectory=str(model.unzipdir),
            modelIdentifier=model.model_identifier, instanceName=name)))
        self._log = log
        self.initialized = False

    def instantiate(self, callbacks=None, loggingOn=True):
        self._callbacks = callback_functions(self._log)  # kept alive with the instance
        self._slave.instantiate(functions=self._callbacks, loggingOn=loggingOn)
        if not self._slave.component:
            raise RuntimeError("fmiInstantiateSlave returned NULL")

    def enterInitializationMode(self):
        self.initialized = False

    def _initialize(self):
        if not self.initialized:
            self._slave.initialize(self.start_time, self.stop_time)
            self.initialized = True

    def exitInitializationMode(self):
        self._initialize()

    def get(self, family, vrs):
        self._initialize()
        return getattr(self._slave, f"get{family}")(vrs)

    def set(self, family, vrs, values):
        getattr(self._slave, f"set{family}")(vrs, values)

    def fmi2DoStep(self, _c, t, h, _new_step):
        return self._slave._functions["fmi1DoStep"](self._slave.component, t, h, fmi1True)

    def getBooleanStatus(self, _kind):
        return False  # FMI 1.0 has no fmiTerminated status

    def restarted(self):
        self.initialized = False
