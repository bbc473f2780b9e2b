"""The Model Exchange calls of each FMI version, as ``master.fmi.me.MeSlave`` makes them.

One interface over fmpy's ``FMU1Model``, ``FMU2Model`` and ``FMU3Model``:

* ``instantiate``, ``setup`` (tolerance, start and stop time), ``enter_initialization``,
  ``exit_initialization``;
* ``update()``, one event iteration: ``(more needed, terminate, next event time or inf)``
  (fmiEventUpdate, fmi2NewDiscreteStates, fmi3UpdateDiscreteStates: ``UPDATE``);
* ``enter_event_mode`` and ``enter_continuous_mode`` (FMI 1.0 has no modes: nothing);
* ``completed_step()``: ``(step event, terminate)``; ``functions()``: what fmpy's
  solvers take (get_x, set_x, get_dx, get_z, get_nominals, set_time), with the numbers
  of continuous states and event indicators;
* ``get``/``set`` of the FMI 2.0 families (FMI 3.0 through its scalar view,
  ``master.fmi.fmi3.Fmi3Values``), FMU state (FMI 2.0 and 3.0), ``terminate``, ``reset``.

FMI 1.0 is initialized by ``fmiInitialize`` with its inputs and start values set before
(as ``master.fmi.fmi1`` does for co-simulation): at the first get or when initialization ends.
It has no reset: the instance is freed and instantiated again.
"""

from __future__ import annotations

from fmpy.fmi1 import FMU1Model, fmi1False, fmi1True
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

INF = float("inf")


def calls_for(model, name: str, log, can_roll_back: bool):
    """The calls of ``model``'s FMI version for instance ``name``."""
    kind = {"1.0": Me1Calls, "2.0": Me2Calls, "3.0": Me3Calls}[model.fmi_version]
    return kind(model, name, log, can_roll_back)


class _Calls:
    """What the versions share: the fmpy instance and the setters of the experiment."""

    fmpy_class = None
    DERIVATIVES, NOMINALS = "getDerivatives", "getNominalsOfContinuousStates"  # fmpy's names

    def __init__(self, model, name: str, log, can_roll_back: bool):
        md = model.description
        self.fmu = self.fmpy_class(guid=md.guid, unzipDirectory=str(model.unzipdir),
                                   modelIdentifier=model.model_identifier, instanceName=name)
        self.name, self._log, self._model = name, log, model
        self._no_rollback = not can_roll_back  # completedIntegratorStep's promise
        self.tolerance, self.start_time, self.stop_time = None, 0.0, None
        self.nx, self.nz = md.numberOfContinuousStates, md.numberOfEventIndicators
        self.terminated = False  # fmiTerminate called since the instance was made or reset

    def setup(self, tolerance, start_time, stop_time) -> None:
        self.tolerance, self.start_time, self.stop_time = tolerance, start_time, stop_time

    def enter_event_mode(self) -> None:
        self.fmu.enterEventMode()

    def enter_continuous_mode(self) -> None:
        self.fmu.enterContinuousTimeMode()

    def get(self, family: str, vrs: list[int]) -> list:
        return getattr(self.fmu, f"get{family}")(vrs)

    def set(self, family: str, vrs: list[int], values: list) -> None:
        getattr(self.fmu, f"set{family}")(vrs, values)

    def functions(self) -> dict:
        f = self.fmu
        return dict(get_x=f.getContinuousStates, set_x=f.setContinuousStates,
                    get_dx=getattr(f, self.DERIVATIVES), get_z=f.getEventIndicators,
                    get_nominals=getattr(f, self.NOMINALS), set_time=f.setTime)

    def terminate(self) -> None:
        self.fmu.terminate()
        self.terminated = True

    def reset(self) -> None:
        self.fmu.reset()
        self.terminated = False


class _ModalCalls(_Calls):
    """FMI 2.0 and 3.0, which have modes: what they share but for fmpy's names
    (``_UPDATE``: the event iteration's method; ``_STATE``: FMUstate or FMUState)."""

    _UPDATE = _STATE = ""

    def exit_initialization(self):
        self.fmu.exitInitializationMode()  # now in event mode

    def update(self) -> tuple[bool, bool, float]:
        needed, terminate, _, _, defined, next_time = getattr(self.fmu, self._UPDATE)()
        return needed, terminate, next_time if defined else INF

    def completed_step(self) -> tuple[bool, bool]:
        return self.fmu.completedIntegratorStep(self._no_rollback)

    def get_state(self): return getattr(self.fmu, f"get{self._STATE}")()
    def set_state(self, state): getattr(self.fmu, f"set{self._STATE}")(state)
    def free_state(self, state): getattr(self.fmu, f"free{self._STATE}")(state)


class Me2Calls(_ModalCalls):
    """FMI 2.0 Model Exchange (fmpy's ``FMU2Model``)."""

    UPDATE, COMPLETED = "fmi2NewDiscreteStates", "fmi2CompletedIntegratorStep"  # the standard's
    fmpy_class = FMU2Model
    _UPDATE, _STATE = "newDiscreteStates", "FMUstate"

    def instantiate(self, callbacks, logging_on: bool) -> None:
        self.fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)

    def setup(self, tolerance, start_time, stop_time) -> None:
        super().setup(tolerance, start_time, stop_time)
        self.fmu.setupExperiment(tolerance, start_time, stop_time)

    def enter_initialization(self) -> None:
        self.fmu.enterInitializationMode()


class Me3Calls(_ModalCalls):
    """FMI 3.0 Model Exchange (fmpy's ``FMU3Model``) on the scalar view."""

    UPDATE, COMPLETED = "fmi3UpdateDiscreteStates", "fmi3CompletedIntegratorStep"
    fmpy_class = FMU3Model
    DERIVATIVES = "getContinuousStateDerivatives"
    _UPDATE, _STATE = "updateDiscreteStates", "FMUState"

    def __init__(self, model, name, log, can_roll_back):
        super().__init__(model, name, log, can_roll_back)
        from master.fmi.fmi3 import Fmi3Values

        values = Fmi3Values(self.fmu, model.scalars)
        self.get, self.set = values.get, values.set

    def instantiate(self, callbacks, logging_on: bool) -> None:
        from master.fmi.fmi3 import log_message

        self.fmu.instantiate(visible=False, loggingOn=logging_on,
                             logMessage=log_message(self._log, self.name))
        # FMI 3.0 counts array elements; fmpy's description counts the derivative variables
        self.nx = self.fmu.getNumberOfContinuousStates()
        self.nz = self.fmu.getNumberOfEventIndicators()

    def enter_initialization(self) -> None:
        self.fmu.enterInitializationMode(self.tolerance, self.start_time, self.stop_time)


class Me1Calls(_Calls):
    """FMI 1.0 Model Exchange (fmpy's ``FMU1Model``, its statuses read as statuses)."""

    UPDATE, COMPLETED = "fmiEventUpdate", "fmiCompletedIntegratorStep"
    fmpy_class = FMU1Model
    NOMINALS = "getNominalContinuousStates"

    def __init__(self, model, name, log, can_roll_back):
        from master.fmi.fmi1 import read_statuses

        super().__init__(model, name, log, can_roll_back)
        read_statuses(self.fmu)
        self._initialized = False
        self._pending = None  # fmiInitialize's event info, until the event iteration takes it
        self._logging_on = True

    def instantiate(self, callbacks, logging_on: bool) -> None:
        from master.fmi.fmi1 import callback_functions

        self._callbacks = callback_functions(self._log)  # kept alive with the instance
        self._logging_on = logging_on
        self.fmu.instantiate(functions=self._callbacks, loggingOn=logging_on)
        if not self.fmu.component:
            raise RuntimeError("fmiInstantiateModel returned NULL")
        self._initialized, self._pending = False, None

    def setup(self, tolerance, start_time, stop_time) -> None:
        super().setup(tolerance, start_time, stop_time)
        self.fmu.setTime(start_time)

    def enter_initialization(self) -> None:
        """Nothing yet: FMI 1.0 is initialized with its inputs set (``_initialize``)."""

    def _initialize(self) -> None:
        if not self._initialized:
            controlled = self.tolerance is not None
            self._pending = self.fmu.initialize(fmi1True if controlled else fmi1False,
                                                self.tolerance or 0.0)
            self._initialized = True

    def exit_initialization(self):
        self._initialize()

    def update(self) -> tuple[bool, bool, float]:
        info, self._pending = self._pending, None
        if info is None:
            info = self.fmu.eventUpdate()
        converged, _, _, terminate, upcoming, next_time = info
        return not converged, terminate, next_time if upcoming else INF

    def enter_event_mode(self) -> None:
        """FMI 1.0 has no event mode: fmiEventUpdate is called in continuous time."""

    def enter_continuous_mode(self) -> None:
        """FMI 1.0 has no continuous-time mode."""

    def completed_step(self) -> tuple[bool, bool]:
        return self.fmu.completedIntegratorStep(), False

    def get(self, family: str, vrs: list[int]) -> list:
        self._initialize()
        return super().get(family, vrs)

    def reset(self) -> None:
        """FMI 1.0 Model Exchange has no reset: a new instance of the loaded library."""
        f = self.fmu
        if not self.terminated and self._initialized:
            f.fmi1Terminate(f.component)
        f.fmi1FreeModelInstance(f.component)
        self.terminated = False
        self.instantiate(None, self._logging_on)
