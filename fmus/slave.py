"""Shared FMI glue: a pythonfmu slave declared from the interface contract.

A concrete adapter names its role (``fmus.contract.ROLES``), lists its parameters, and fills
four hooks: ``build`` (make the component from the parameter values), ``refresh`` (compute
the outputs from the inputs during initialization), ``finish_initialization`` (anything that
happens once at the initial time, e.g. the first sonar ping) and ``step``.

What this class adds to pythonfmu's ``Fmi2Slave``:

* outputs valid during and by the end of initialization: any set in initialization mode
  marks the outputs stale, and the next get recomputes them from the current inputs;
* a complete modelDescription.xml: units with UnitDefinitions (and degree display units),
  and a ModelStructure whose Outputs state no direct feedthrough and whose InitialUnknowns
  state what each output depends on during initialization (pythonfmu writes neither);
* a complete FMU state (``_get_fmu_state``/``_set_fmu_state``): every variable, the
  component's own state (``get_state``: RNG, UKF mean and covariance, integrator, PID
  integrals, ping counters) and the adapter's mode flags, as JSON-safe data;
* bad input never reaches the host as a crash or a NaN: pythonfmu 0.7.0 turns any Python
  exception into fmi2Fatal and then frees the instance twice, so no exception leaves this
  class. A non-finite Real, a set the FMI forbids, an invalid parameter (the components'
  ``ValueError`` names it) or a non-finite result is logged with status fmi2Error naming
  the variable, the value is not taken, and the instance refuses to step (``do_step``
  returns False: fmi2Discard) until it is reset or an earlier FMU state is set.
"""
from __future__ import annotations

import inspect
import json
import math
from operator import attrgetter
from typing import ClassVar, Iterable
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real

from fmus.contract import BOOLEAN, INTEGER, REAL, ROLES, Role, Variable
from fmus.store import Values, install_properties, layout, reader
from fmus.units import DISPLAY, unit_definitions

_PYTHONFMU_TYPES = {REAL: Real, INTEGER: Integer, BOOLEAN: Boolean}

# FMU life-cycle modes, as far as the adapter needs them
INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED = ("instantiated", "initialization",
                                                      "stepping", "terminated")
STATE_FORMAT = "auvtrack-fmu-state/1"


def defaults_of(factory) -> dict[str, object]:
    """Keyword defaults of a component's constructor: the single source of default values."""
    return {name: p.default for name, p in inspect.signature(factory).parameters.items()
            if p.default is not inspect.Parameter.empty}


def _variability(var: Variable) -> Fmi2Variability:
    if var.causality == "parameter":
        return Fmi2Variability.tunable if var.tunable else Fmi2Variability.fixed
    return Fmi2Variability.continuous if var.type == REAL else Fmi2Variability.discrete


_isfinite = math.isfinite


def _tuple_getter(names):
    """A function obj -> tuple of the attributes ``names`` (also for one or no name)."""
    if len(names) == 1:
        name = names[0]
        return lambda obj: (getattr(obj, name),)
    if not names:
        return lambda obj: ()
    return attrgetter(*names)


def _pythonfmu_accessor(fn) -> bool:
    """Whether ``fn`` is pythonfmu's own attribute getter/setter (``register_variable``)."""
    return getattr(fn, "__qualname__", "").startswith("Fmi2Slave.register_variable.")


class FmuInputError(Exception):
    """A value or call the FMU refuses; the message names the variable."""


def _failure(what: str, e: Exception) -> str:
    """The error message of a component's exception ``e`` during ``what``."""
    return (f"{what}: {e}" if isinstance(e, (ValueError, FmuInputError))
            else f"{what}: {type(e).__name__}: {e}")


def _finite(name: str, value) -> float:
    """``value`` as a float, or ``FmuInputError`` when it is NaN or infinite."""
    if not math.isfinite(value):
        raise FmuInputError(f"{name} must be finite (got {value!r})")
    return float(value)


class ComponentSlave(Fmi2Slave):
    """Base of our five FMUs; see the module docstring."""

    role: ClassVar[str]
    parameters: ClassVar[tuple[Variable, ...]] = ()
    # method name -> the inputs it returns, as a tuple (``fmus.store.reader``): one call per
    # step instead of one property call per input
    readers: ClassVar[dict[str, tuple[str, ...]]] = {}
    author = "auvtrack"
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1440.0, step_size=0.1)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "role" in cls.__dict__:  # inputs and outputs live in a Store (fmus/store.py)
            contract = ROLES[cls.role]
            cls._slots = layout(contract.inputs, contract.outputs)
            install_properties(cls, cls._slots)
        for method, names in cls.__dict__.get("readers", {}).items():
            setattr(cls, method, reader(cls, names))  # self.method() -> the values of names

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        contract: Role = ROLES[self.role]
        self.description = contract.summary
        self._declared: list[Variable] = [*self.parameters, *contract.inputs, *contract.outputs]
        self._by_name = {var.name: var for var in self._declared}
        first = len(self.vars)  # pythonfmu numbers the variables in registration order
        vrs = {var.name: first + i for i, var in enumerate(self._declared)}
        self._values = Values(self._slots, {v.name for v in contract.inputs}, vrs)
        self._real, self._integer, self._boolean = (self._values.arrays[t]
                                                     for t in (REAL, INTEGER, BOOLEAN))
        self._output_runs = self._values.runs([v.name for v in contract.outputs])
        outputs = [self._slots[v.name][1] for v in contract.outputs if v.type == REAL]
        self._real_out = slice(min(outputs, default=0), max(outputs, default=-1) + 1)
        for var in self._declared:
            setattr(self, var.name, var.default)
            kind = _PYTHONFMU_TYPES[var.type]
            causality = Fmi2Causality[var.causality]
            start = var.default if var.causality != "output" else None
            self.register_variable(kind(var.name, start=start, causality=causality,
                                        variability=_variability(var),
                                        description=var.description))
        assert all(self.vars[vrs[v.name]].name == v.name for v in self._declared)
        self._real_outputs = [v.name for v in contract.outputs if v.type == REAL]
        self._fast_tables()
        self.model = None
        self.start_time = 0.0
        self.time = 0.0             # the current communication point [s]
        self._mode = INSTANTIATED
        self._stale = True
        self._error: str | None = None
        self._pending_step: bool | None = None
        self._interrupted = False
        self._values.set_step(self._direct_step)

    def _auvtrack_store(self) -> int:
        """The address of this slave's store, for our FMI binary (fmus/store.py)."""
        return self._values.address()

    # -- hooks for the concrete adapters --------------------------------------------------
    def build(self) -> None:
        """Create the component (``self.model``) from the current parameter values."""
        raise NotImplementedError

    def refresh(self) -> None:
        """Set the outputs from the current inputs (initialization mode)."""
        raise NotImplementedError

    def finish_initialization(self) -> None:
        """Called once when initialization ends, after a last ``refresh``."""

    def tune(self, names: set[str]) -> None:
        """Apply tunable parameters ``names`` (already set as attributes) to the running
        component; only adapters that declare tunable parameters override this."""
        raise NotImplementedError(f"no tunable parameters: {', '.join(sorted(names))}")

    def step(self, t: float, h: float) -> None:
        """Advance the component from t to t + h [s] and set the outputs."""
        raise NotImplementedError

    def parameter_values(self) -> dict[str, object]:
        """The current values of this FMU's parameters, by name."""
        return {p.name: getattr(self, p.name) for p in self.parameters}

    def publish(self, outputs) -> None:
        """Set every output from ``outputs``, a sequence in the role's contract order (e.g.
        a component's NamedTuple with those fields), one slice of the store per run of
        outputs of one type."""
        for array, slots, positions in self._output_runs:
            array[slots] = outputs[positions]

    # -- errors ---------------------------------------------------------------------------
    def log_error(self, message: str) -> None:
        """Queue an fmi2Error log message for the host."""
        self.log(message, Fmi2Status.error)

    def _fail(self, message: str) -> None:
        """Enter the error state: log the reason; no step until reset or set FMU state."""
        if self._error is None:
            self._error = message
            self._sync_ready()
        self.log_error(message)

    def _sync_ready(self) -> None:
        """Let our FMI binary answer gets and sets of inputs and outputs from the store
        (fmus/store.py) only while stepping without error; every other call comes here."""
        self._values.set_ready(self._mode == STEPPING and self._error is None
                               and self.model is not None)

    # -- FMI life cycle -------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        try:
            self.start_time = self.time = _finite("startTime", start_time)
        except FmuInputError as e:
            self._fail(f"setupExperiment: {e}")

    def enter_initialization_mode(self):
        self._mode = INITIALIZATION
        self._stale = True
        self._sync_ready()

    def exit_initialization_mode(self):
        self._refresh_if_stale()
        if self._error is None:
            self._guard("exitInitializationMode", self.finish_initialization)
        self._mode = STEPPING
        self._sync_ready()

    def terminate(self):
        self._mode = TERMINATED
        self._sync_ready()

    def _direct_step(self, current_time: float, step_size: float) -> int:
        """``do_step`` as our FMI binary calls it through the store (fmus/store.py), on an
        interval it has checked (finite, step size > 0), holding the Real outputs of before
        (``fmi2_python.c``: ``direct_step``): 0 (``STEP_DONE``) when the step succeeded and
        logged nothing, and the binary then checks the Real outputs (``_outputs_refused``);
        otherwise the outcome waits for the ``do_step`` call that the binary makes next,
        which delivers the status (the log messages stay queued for it): 1; 3 when the
        component failed, and the binary first puts the outputs of before back; 2 as 1,
        after a KeyboardInterrupt (Ctrl-C, or a stop signal the host's handler turned into
        one) that interrupted the step: the binary then hands the interrupt back to the
        host's Python code (a Python master), once per instance."""
        try:  # in Step mode without error (the store's ready): no outcome is pending
            self.step(current_time, step_size)
        except KeyboardInterrupt:
            self._fail(f"doStep({current_time!r}, {step_size!r}) interrupted (KeyboardInterrupt)")
            self._pending_step = False
            code = 1 if self._interrupted else 2
            self._interrupted = True
            return code
        except Exception as e:  # noqa: BLE001 - no exception may reach pythonfmu
            self._fail(_failure("doStep", e))
            self._pending_step = False
            return 3
        except BaseException as e:  # noqa: BLE001 - do_step catches the components' errors
            self._fail(f"doStep: {type(e).__name__}: {e}")
            self._pending_step = False
            return 1
        self.time = current_time + step_size
        if self.log_queue:
            self._pending_step = True
            return 1
        return 0

    def _outputs_refused(self, current_time: float, step_size: float, values) -> None:
        """Our binary's report of a direct step that left a Real output not finite (``values``:
        the Real outputs it left, in the contract's order); the binary has put the outputs
        of before back. The step is refused: the FMU stays at ``current_time``."""
        self.time = current_time
        self._refuse_outputs(current_time, step_size, zip(self._real_outputs, values))
        self._pending_step = False

    def _refuse_outputs(self, current_time: float, step_size: float, outputs) -> None:
        """Enter the error state for a step whose Real outputs (``outputs``: (name, value)
        pairs) are not all finite."""
        values = ", ".join(f"{n} = {v!r}" for n, v in outputs if not math.isfinite(v))
        self._fail(f"doStep({current_time!r}, {step_size!r}): output {values} is not "
                   "finite; the outputs keep their previous values")

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._pending_step is not None:  # the outcome of a direct step (above)
            done, self._pending_step = self._pending_step, None
            return done
        if self._error is not None:
            self.log_error(f"doStep refused: the FMU is in an error state ({self._error}); "
                           "reset it or set an earlier FMU state")
            return False
        return self._advance(current_time, step_size)

    def _advance(self, current_time: float, step_size: float) -> bool:
        """``do_step`` once no outcome is pending and the FMU is not in an error state:
        check the interval, step (a component's exception as ``_guard`` reports it), check
        the Real outputs; a refused step keeps the outputs of before. (Our binary's direct
        step does the same in ``_direct_step`` and in C.)"""
        if not (_isfinite(current_time) and 0.0 < step_size < math.inf):
            self._fail(f"doStep: communication step size must be > 0 and finite "
                       f"(got t = {current_time!r}, h = {step_size!r})")
            return False
        real, outputs = self._real, self._real_out
        held = real[outputs]
        try:
            self.step(current_time, step_size)
        except Exception as e:  # noqa: BLE001 - no exception may reach pythonfmu
            self._fail(_failure("doStep", e))
            real[outputs] = held
            return False
        if not all(map(_isfinite, real[outputs])):
            left = real[outputs]
            real[outputs] = held
            self._refuse_outputs(current_time, step_size, zip(self._real_outputs, left))
            return False
        self.time = current_time + step_size
        return True

    def _guard(self, what: str, fn, *args) -> bool:
        """Run ``fn``; a component's ``ValueError`` (or any exception) becomes an error."""
        try:
            fn(*args)
            return True
        except Exception as e:  # noqa: BLE001 - no exception may reach pythonfmu
            self._fail(_failure(what, e))
            return False

    def _refresh_if_stale(self) -> None:
        if self._stale and self._error is None:
            self._stale = False
            if not self._guard("invalid parameter", self.build):
                self.model = None
                return
            self._guard("initialization", self.refresh)

    # -- variable access ------------------------------------------------------------------
    def _check_set(self, vrs, values) -> list[tuple[str, object]]:
        """The (name, value) pairs of a set, or ``FmuInputError`` naming what is refused."""
        pairs = []
        for vr, value in zip(vrs, values):
            var = self.vars.get(vr)
            if var is None:
                raise FmuInputError(f"unknown value reference {vr}")
            spec = self._by_name[var.name]
            if spec.causality == "output":
                raise FmuInputError(f"{var.name} is an output and cannot be set")
            if (spec.causality == "parameter" and not spec.tunable
                    and self._mode not in (INSTANTIATED, INITIALIZATION)):
                raise FmuInputError(f"parameter {var.name} is fixed and cannot be set after "
                                    "initialization")
            if spec.type == REAL:
                _finite(f"{spec.causality} {var.name}", value)
            pairs.append((var.name, value))
        return pairs

    def _set(self, kind, setter, vrs, values) -> None:
        try:
            pairs = self._check_set(vrs, values)
            setter(vrs, values)
        except (FmuInputError, TypeError) as e:
            self._fail(f"set{kind}: {e}; no value was set")
            return
        except Exception as e:  # noqa: BLE001
            self._fail(f"set{kind}: {type(e).__name__}: {e}")
            return
        if self._mode == INITIALIZATION:
            self._stale = True
        elif self._mode == STEPPING and self.model is not None:
            tuned = {n for n, _ in pairs if self._by_name[n].causality == "parameter"}
            if tuned:
                self._guard("tunable parameter", self.tune, tuned)

    def _get(self, kind, getter, vrs, fallback):
        if self._mode == INITIALIZATION:
            self._refresh_if_stale()
        try:
            return getter(vrs)
        except Exception as e:  # noqa: BLE001
            self._fail(f"get{kind}: {type(e).__name__}: {e}")
            return [fallback] * len(vrs)

    # Fast paths (the master calls these every step). They do what pythonfmu's loops over
    # ``self.vars`` and the checks above do, for the common case only: a set of inputs
    # (finite Reals), a get of variables with pythonfmu's own attribute getters. Anything
    # else (parameters, outputs, unknown references, non-finite values, custom getters)
    # takes the general path, which reports it.
    def _fast_tables(self) -> None:
        self._fast_inputs = {Real: {}, Integer: {}, Boolean: {}}
        self._fast_vars = {Real: {}, Integer: {}, Boolean: {}}
        for vr, var in self.vars.items():
            kind = type(var)
            if kind not in self._fast_vars or "." in var.name:
                continue
            if _pythonfmu_accessor(var.getter):
                self._fast_vars[kind][vr] = var.local_name
            if (self._by_name.get(var.name) is not None
                    and self._by_name[var.name].causality == "input"
                    and _pythonfmu_accessor(var.setter)):
                self._fast_inputs[kind][vr] = var.local_name
        self._getters: dict = {}

    def _fast_set(self, kind, vrs, values) -> bool:
        table = self._fast_inputs[kind]
        try:
            names = [table[vr] for vr in vrs]
        except (KeyError, TypeError):
            return False
        if kind is Real and not all(map(_isfinite, values)):
            return False
        for name, value in zip(names, values):
            setattr(self, name, value)
        if self._mode == INITIALIZATION:
            self._stale = True
        return True

    def _fast_get(self, kind, convert, vrs):
        key = (kind, tuple(vrs))
        getter = self._getters.get(key)
        if getter is None:
            table = self._fast_vars[kind]
            if not all(vr in table for vr in key[1]) or len(self._getters) >= 64:
                return None
            getter = self._getters[key] = _tuple_getter([table[vr] for vr in key[1]])
        if self._mode == INITIALIZATION:
            self._refresh_if_stale()
        try:
            return list(map(convert, getter(self)))
        except Exception:  # noqa: BLE001 - the general path reports it
            return None

    def set_real(self, vrs, values):
        if not self._fast_set(Real, vrs, values):
            self._set("Real", super().set_real, vrs, values)

    def set_integer(self, vrs, values):
        if not self._fast_set(Integer, vrs, values):
            self._set("Integer", super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        if not self._fast_set(Boolean, vrs, values):
            self._set("Boolean", super().set_boolean, vrs, values)

    def get_real(self, vrs):
        got = self._fast_get(Real, float, vrs)
        return got if got is not None else self._get("Real", super().get_real, vrs, 0.0)

    def get_integer(self, vrs):
        got = self._fast_get(Integer, int, vrs)
        return got if got is not None else self._get("Integer", super().get_integer, vrs, 0)

    def get_boolean(self, vrs):
        got = self._fast_get(Boolean, bool, vrs)
        return got if got is not None else self._get("Boolean", super().get_boolean, vrs, False)

    # -- FMU state ------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict:
        """Everything a later ``_set_fmu_state`` needs, as a fresh JSON-safe dict."""
        try:
            component = None
            if self.model is not None:
                get_state = getattr(self.model, "get_state", None)
                component = get_state() if get_state is not None else {}
            state = {
                "format": STATE_FORMAT, "model": self.modelName,
                "variables": {v.name: getattr(self, v.name) for v in self._declared},
                "adapter": {"mode": self._mode, "stale": self._stale,
                            "start_time": self.start_time, "time": self.time,
                            "error": self._error},
                "component": component,
            }
            return json.loads(json.dumps(state))
        except Exception as e:  # noqa: BLE001
            self._fail(f"getFMUstate: {type(e).__name__}: {e}")
            return {"format": "invalid", "reason": str(e)}

    def _set_fmu_state(self, state) -> None:
        try:
            if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
                reason = state.get("reason") if isinstance(state, dict) else None
                raise FmuInputError(f"not an FMU state of this FMU ({reason or 'unknown format'})")
            if state["model"] != self.modelName:
                raise FmuInputError(f"the state is of model {state['model']!r}, "
                                    f"not {self.modelName!r}")
            values = state["variables"]
            if set(values) != set(self._by_name):
                raise FmuInputError("the state's variables do not match this FMU's")
            for name, value in values.items():
                setattr(self, name, value)
            adapter = state["adapter"]
            self._mode = adapter["mode"]
            self._stale = adapter["stale"]
            self.start_time = adapter["start_time"]
            self.time = adapter["time"]
            self._error = adapter["error"]
            self.model = None
            if state["component"] is not None:
                self.build()
                set_state = getattr(self.model, "set_state", None)
                if set_state is not None:
                    set_state(state["component"])
        except Exception as e:  # noqa: BLE001
            self._error = None
            self._fail(f"setFMUstate: {e}" if isinstance(e, FmuInputError)
                       else f"setFMUstate: {type(e).__name__}: {e}")
        self._sync_ready()

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return json.dumps(state, separators=(",", ":")).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        try:
            return json.loads(bytes(data).decode("utf-8"))
        except Exception as e:  # noqa: BLE001 - set_fmu_state reports it
            return {"format": "invalid", "reason": f"malformed serialized state: {e}"}

    # -- modelDescription.xml -------------------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        by_name = {v.name: v for v in self._declared}
        elements = root.find("ModelVariables").findall("ScalarVariable")
        index = {el.get("name"): i + 1 for i, el in enumerate(elements)}
        units = set()
        for el in elements:
            var = by_name[el.get("name")]
            real = el.find("Real")
            if real is not None and var.unit:
                real.set("unit", var.unit)
                units.add(var.unit)
                if var.unit in DISPLAY:
                    real.set("displayUnit", DISPLAY[var.unit][0])
        if units:
            position = list(root).index(root.find("CoSimulation")) + 1
            root.insert(position, unit_definitions(units))
        root.remove(root.find("ModelStructure"))
        root.append(self._model_structure(index))
        return root

    def _model_structure(self, index: dict[str, int]) -> Element:
        contract = ROLES[self.role]
        structure = Element("ModelStructure")
        outputs = SubElement(structure, "Outputs")
        for var in contract.outputs:
            SubElement(outputs, "Unknown", index=str(index[var.name]), dependencies="")
        initial = SubElement(structure, "InitialUnknowns")
        sources: Iterable[Variable] = list(self.parameters)
        if contract.init_feedthrough:
            sources = [*contract.inputs, *self.parameters]
        deps = " ".join(str(i) for i in sorted(index[v.name] for v in sources))
        for var in contract.outputs:
            SubElement(initial, "Unknown", index=str(index[var.name]), dependencies=deps)
        return structure

