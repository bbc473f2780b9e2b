"""FMU instances whose calls report their status, for ``auvtrack check``'s child process
(``auvtrack.check.fmu_probe``) and the tests: FMI 2.0 through fmpy's classes, FMI 1.0 and 3.0
through ``auvtrack.check.other_versions`` with the same (FMI 2.0) method names.

``Instance`` is one ``fmpy.fmi2.FMU2Slave`` (co-simulation, ``interface="cs"``) or
``FMU2Model`` (Model Exchange, ``"me"``) with the statuses and log messages of its calls;
``Probe`` is the FMU under test, whose checks free every instance they create; the
experiments of the checks: ``default_step`` (co-simulation) and ``me_experiment``.
"""
from __future__ import annotations

import math
from ctypes import c_int
from dataclasses import dataclass, field

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2Terminated

from auvtrack.check import other_versions
from auvtrack.check.other_versions import PREFIX
from master.fmi.callbacks import callbacks_for

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
# the statuses a function may return, by version: fmiOK .. fmiPending (FMI 1.0), fmi2OK ..
# fmi2Pending (FMI 2.0 §2.1.3), fmi3OK .. fmi3Fatal (FMI 3.0 has no pending status)
STATUSES = {"1.0": range(6), "2.0": range(6), "3.0": range(5)}
# interface -> (fmpy class, the model description's attribute of that interface)
INTERFACES = {"cs": (FMU2Slave, "coSimulation"), "me": (FMU2Model, "modelExchange")}
NAMES = {"cs": "co-simulation", "me": "Model Exchange"}
ME_POINTS = 1000    # at most this many output points of a Model Exchange run


@dataclass
class Call:
    """One FMI call: its status and the messages it logged."""
    function: str
    status: int
    messages: list[tuple[int, str]] = field(default_factory=list)

    prefix: str = "fmi2"   # the version's status names: fmi, fmi2, fmi3

    @property
    def invalid(self) -> bool:
        """The call returned a value that is none of the version's statuses."""
        return self.status not in STATUSES[VERSION_OF_PREFIX.get(self.prefix, "2.0")]

    @property
    def failed(self) -> bool:
        """Neither OK nor Warning (a value that is no status at all included)."""
        return self.status not in (OK, WARNING)

    def __str__(self) -> str:
        text = "; ".join(m for _, m in self.messages)
        said = (f"{self.status}, which is not an {self.prefix}Status" if self.invalid
                else f"{self.prefix}{STATUS[self.status]}")
        return f"{self.function} returned {said}" + (f": {text}" if text else "")


VERSION_OF_PREFIX = {"fmi": "1.0", "fmi2": "2.0", "fmi3": "3.0"}


def strict_statuses(fmu, version: str) -> None:
    """Make fmpy's FMU object ``fmu`` raise ``FMICallException`` for a status-returning call
    whose result is not a status of ``version`` (fmpy raises only for values above
    fmi2Warning, so -1 passed as OK, and 7 was unnamed)."""
    if not hasattr(fmu, "_functions") or not hasattr(fmu, "_call"):
        return
    loose, valid = fmu._call, STATUSES[version]

    def call(fname, *args):
        function = fmu._functions[fname]
        if function.restype is not c_int:
            return loose(fname, *args)
        res = function(*args)
        if getattr(fmu, "fmiCallLogger", None) is not None:
            fmu._log_fmi_args(fname, function.argnames, function.argtypes, args,
                              function.restype, res)
        if res not in valid or res > WARNING:
            raise FMICallException(function=fname, status=res)
        return res
    fmu._call = call


class InstantiateError(Exception):
    """fmi2Instantiate returned NULL; the message holds what the FMU logged."""


class ProbeFailure(Exception):
    """The check fails; the message says why, ``kind`` what kind of finding it is
    (``auvtrack.check.rules``; None: the kind of the check it happened in)."""

    def __init__(self, message: str, kind: str | None = None):
        super().__init__(message)
        self.kind = kind


def value_type(variable) -> str:
    """The FMI 2.0 get/set function family of a variable: Enumerations are Integers."""
    return "Integer" if variable.type == "Enumeration" else variable.type


def interface_of(md, interface: str):
    """The model description's ``<CoSimulation>`` or ``<ModelExchange>`` (None if absent)."""
    return getattr(md, INTERFACES[interface][1])


def binary_of(md, interface: str) -> str:
    """The path in the archive of the interface's binary for this platform (FMI 1.0 and 2.0:
    ``binaries/linux64``, FMI 3.0: ``binaries/x86_64-linux``)."""
    platform = "x86_64-linux" if md.fmiVersion == "3.0" else "linux64"
    return f"binaries/{platform}/{interface_of(md, interface).modelIdentifier}.so"


class Instance:
    """An FMU instance whose calls return their status instead of raising."""

    def __init__(self, unzipped: str, model_description, name: str = "probe",
                 logging_on: bool = True, interface: str = "cs", model=None):
        self.md = model_description
        self.model = model   # FMI 1.0 and 3.0: the master's (auvtrack.check.other_versions)
        self.version = model_description.fmiVersion
        self.name = name
        self.interface = interface
        self.vr = {v.name: v.valueReference for v in model_description.modelVariables}
        self.variables = {v.name: v for v in model_description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.fatal = self.freed = False
        self.states: list = []   # FMU states got, freed before the instance
        self.terminated_at: float | None = None  # when the FMU asked to terminate
        self.callbacks = callbacks_for(self)
        if self.version != "2.0":
            self.fmu = other_versions.instance(model, name, self, interface)
        else:
            kind = INTERFACES[interface][0]
            self.fmu = kind(guid=model_description.guid, unzipDirectory=unzipped,
                            modelIdentifier=interface_of(model_description,
                                                         interface).modelIdentifier,
                            instanceName=name)
        # FMI 1.0 and 3.0: fmpy's object is the adapter's
        strict_statuses(getattr(self.fmu, "_slave", self.fmu), self.version)
        try:
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        except Exception:
            self.fmu.freeLibrary()
            logged = "; ".join(m for _, m in self.messages)
            raise InstantiateError(f"{self.name_of('instantiate')} (loggingOn="
                                   f"{str(logging_on).lower()}) returned NULL"
                                   + (f": {logged}" if logged else "")) from None
        self.sizes = other_versions.sizes(self.fmu, model_description)

    def name_of(self, function: str, failed: str | None = None) -> str:
        """How the report names the call ``function`` (fmpy's FMI 2.0 method name): as
        today for FMI 2.0, as the FMU's standard spells it for FMI 1.0 and 3.0."""
        if self.version == "2.0":
            return "fmi2Instantiate" if function == "instantiate" else function
        return other_versions.standard_name(self.model, function, failed)

    def add(self, instance_name, status: int, message) -> None:
        """Log sink (``master.fmi.callbacks``): keep every message of this instance."""
        self.messages.append((status, message.decode("utf-8", "replace") if message else ""))

    def call(self, function: str, *args) -> Call:
        """``<fmpy FMU>.<function>(*args)``; the status and new log messages."""
        start = len(self.messages)
        status, self.result, failed = OK, None, None
        try:
            self.result = getattr(self.fmu, function)(*args)
        except FMICallException as e:
            status, failed = e.status, getattr(e, "function", None)
        self.fatal |= status == FATAL
        name = function if status == OK else self.name_of(function, failed)
        return Call(name, status, self.messages[start:], other_versions.PREFIX[self.version])

    def initialize(self, start_time: float = 0.0, values: dict | None = None) -> Call:
        """setupExperiment, start values, enter and exit initialization mode."""
        for call in (self.call("setupExperiment", None, start_time),
                     *(self.set(name, value) for name, value in (values or {}).items()),
                     self.call("enterInitializationMode"),
                     self.call("exitInitializationMode")):
            if call.failed:
                return call
        return call

    def set(self, name: str, value) -> Call:
        kind = value_type(self.variables[name])
        return self.call(f"set{kind}", [self.vr[name]], [value])

    def get(self, names) -> dict:
        """Current values by name (raises FMICallException on a failed get)."""
        values = {}
        for name in names:
            kind = value_type(self.variables[name])
            values[name] = getattr(self.fmu, f"get{kind}")([self.vr[name]])[0]
        return values

    def asks_to_terminate(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated): after an fmi2Discard of fmi2DoStep, the FMU
        asks the master to end the simulation."""
        try:
            return self.fmu.getBooleanStatus(fmi2Terminated)
        except FMICallException:
            return False

    def free_states(self) -> None:
        """fmi2FreeFMUstate of every state got (FMI 2.0 §2.1.8: before fmi2FreeInstance;
        a state that fails to free is left to fmi2FreeInstance, which frees all)."""
        for state in self.states:
            self.call("freeFMUstate", state)
        self.states = []

    def free(self) -> None:
        """The states got, then fmi2FreeInstance (fmpy also closes its handle of the
        library)."""
        if not self.fatal:
            self.free_states()
        self.freed = True
        self.fmu.freeInstance()


def open_fmu(path: str, folder: str):
    """(model description, unzip folder) of an FMU file, extracted into ``folder`` (which
    the caller owns and removes)."""
    return read_model_description(path), extract(path, unzipdir=folder)


def outputs_of(md) -> list[str]:
    return [v.name for v in md.modelVariables if v.causality == "output"]


def ensure_ok(call: Call, context: str = "") -> Call:
    """The call, if it returned fmi2OK or fmi2Warning; else ``ProbeFailure`` (of the kind
    "status" when what it returned is no status at all)."""
    if call.failed:
        raise ProbeFailure(f"{context}{call}", "status" if call.invalid else None)
    return call


def default_step(md) -> float:
    """The default experiment's step size, 0.1 s without one."""
    experiment = md.defaultExperiment
    return float(experiment.stepSize) if experiment and experiment.stepSize else 0.1


@dataclass(frozen=True)
class MeExperiment:
    """What the Model Exchange checks run: from t = 0 to ``stop`` (the default experiment's
    stop time, 1 s without one); ``step``, the default experiment's step size (stop / 500
    without one), is the C host's Euler step; the outputs are read every ``interval`` (the
    step doubled until at most ME_POINTS points); ``rtol`` is CVode's relative tolerance
    (the default experiment's, 1e-5 without one, as ``fmpy.simulate_fmu``)."""
    stop: float
    step: float
    interval: float
    rtol: float

    @property
    def points(self) -> int:
        """The output points after t = 0 (the last one at ``stop``)."""
        return max(1, math.ceil(self.stop / self.interval - 1e-9))

    def time(self, k: int) -> float:
        return min(k * self.interval, self.stop)


def me_experiment(md) -> MeExperiment:
    experiment = md.defaultExperiment
    stop = float(experiment.stopTime) if experiment and experiment.stopTime else 0.0
    stop = stop if stop > 0 else 1.0
    step = float(experiment.stepSize) if experiment and experiment.stepSize else stop / 500
    interval = step
    while stop / interval > ME_POINTS:
        interval *= 2
    rtol = float(experiment.tolerance) if experiment and experiment.tolerance else 1e-5
    return MeExperiment(stop, step, interval, rtol)


class Probe:
    """One FMU under test through one interface: its folder, model description, steps and
    step size (co-simulation) or experiment (Model Exchange: ``me``). Every instance a check
    creates is freed when the check ends (after fmi2Fatal none is: FMI 2.0 allows no
    further call)."""

    def __init__(self, unzipped: str, md, steps: int, h: float, interface: str = "cs",
                 model=None):
        self.unzipped, self.md, self.n, self.h = unzipped, md, steps, h
        self.interface, self.model = interface, model   # model: FMI 1.0 and 3.0
        self.flags = interface_of(md, interface)   # canGetAndSetFMUstate, ...
        self.me = me_experiment(md) if interface == "me" else None
        self.outputs = outputs_of(md)
        self.live: list[Instance] = []
        self.steps_taken: int | None = None  # by the simulation check
        # canBeInstantiatedOnlyOncePerProcess: this process makes one instance only
        self.only_once_per_process = False

    def started(self, name: str, logging_on: bool = True, context: str = "") -> Instance:
        """A new instance after initialization."""
        inst = Instance(self.unzipped, self.md, name, logging_on, self.interface, self.model)
        self.live.append(inst)
        ensure_ok(inst.initialize(), context)
        return inst

    def finish(self, inst: Instance) -> None:
        """fmi2Terminate (it must succeed), fmi2FreeInstance."""
        ensure_ok(inst.call("terminate"))
        inst.free()

    def declares(self, capability: str) -> bool:
        """Whether the interface's element declares ``capability`` true (an attribute the
        version does not have is false: FMI 1.0 has no FMU state)."""
        if self.version == "1.0" and self.interface == "cs":
            return other_versions.fmi1_capability(self.unzipped, capability)
        return bool(getattr(self.flags, capability, False))

    def only_once(self) -> tuple[str, str] | None:
        """The ``two instances`` checks' skip where the FMU declares it can be instantiated
        only once per process (a second instance is outside what it promises)."""
        if self.declares("canBeInstantiatedOnlyOncePerProcess"):
            return "skip", "canBeInstantiatedOnlyOncePerProcess is declared"
        return None

    @property
    def version(self) -> str:
        return self.md.fmiVersion

    @property
    def reset_name(self) -> str:
        """fmi2Reset, fmi3Reset, fmiResetSlave (FMI 1.0 Model Exchange has none)."""
        if self.version == "2.0":
            return "fmi2Reset"
        return other_versions.standard_name(self.model, "reset")

    def no_state(self) -> str:
        """Why the FMU state check does not run."""
        if self.version == "1.0":
            return "FMI 1.0 has no FMU state (fmiGetFMUstate is FMI 2.0's)"
        attribute = "canGetAndSetFMUState" if self.version == "3.0" else "canGetAndSetFMUstate"
        return f"{attribute} is not declared"

    def before_reset(self, inst: "Instance") -> None:
        """FMI 1.0 resets a slave "after a simulation run" (FMI 1.0 CS, 3.3): terminated."""
        if self.version == "1.0":
            ensure_ok(inst.call("terminate"))

    def release(self) -> None:
        for inst in self.live:
            if not (inst.freed or inst.fatal):
                inst.free()
        self.live = []


def differ(names, first: list[dict], again: list[dict]) -> list[str]:
    """What differs between two runs (rows of values by name): the number of rows, else the
    names whose values differ in any row."""
    if len(first) != len(again):
        return [f"the number of steps ({len(first)}, then {len(again)})"]
    return [name for name in names
            if not all(same(a[name], b[name]) for a, b in zip(first, again))]


def same(a, b) -> bool:
    """Equal values, a NaN equal to a NaN (the same calls giving NaN both times repeat
    each other), element by element for sequences."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(map(same, a, b))
    return a == b or (isinstance(a, float) and isinstance(b, float) and a != a and b != b)


def chatter(inst: Instance) -> str:
    """A warning for the messages other than errors an instance logged (with logging off)."""
    said = [(status, m) for status, m in inst.messages if status < ERROR]
    if not said:
        return ""
    status, text = said[0]
    return (f"{len(said)} message(s) other than errors logged with logging off, "
            f"e.g. {PREFIX[inst.version]}{STATUS[status]} '{text}'")
