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
  state what each output depends on during initialization (pythonfmu writes neither).
"""
from __future__ import annotations

import inspect
from typing import ClassVar, Iterable
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real

from fmus.contract import BOOLEAN, INTEGER, REAL, ROLES, Role, Variable
from fmus.units import DISPLAY, unit_definitions

_PYTHONFMU_TYPES = {REAL: Real, INTEGER: Integer, BOOLEAN: Boolean}


def defaults_of(factory) -> dict[str, object]:
    """Keyword defaults of a component's constructor: the single source of default values."""
    return {name: p.default for name, p in inspect.signature(factory).parameters.items()
            if p.default is not inspect.Parameter.empty}


def _variability(var: Variable) -> Fmi2Variability:
    if var.causality == "parameter":
        return Fmi2Variability.tunable if var.tunable else Fmi2Variability.fixed
    return Fmi2Variability.continuous if var.type == REAL else Fmi2Variability.discrete


class ComponentSlave(Fmi2Slave):
    """Base of our five FMUs; see the module docstring."""

    role: ClassVar[str]
    parameters: ClassVar[tuple[Variable, ...]] = ()
    author = "auvtrack"
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1440.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        contract: Role = ROLES[self.role]
        self.description = contract.summary
        self._declared: list[Variable] = [*self.parameters, *contract.inputs, *contract.outputs]
        for var in self._declared:
            setattr(self, var.name, var.default)
            kind = _PYTHONFMU_TYPES[var.type]
            causality = Fmi2Causality[var.causality]
            start = var.default if var.causality != "output" else None
            self.register_variable(kind(var.name, start=start, causality=causality,
                                        variability=_variability(var),
                                        description=var.description))
        self.start_time = 0.0
        self._initializing = False
        self._stale = True

    # -- hooks for the concrete adapters --------------------------------------------------
    def build(self) -> None:
        """Create the component from the current parameter values."""
        raise NotImplementedError

    def refresh(self) -> None:
        """Set the outputs from the current inputs (initialization mode)."""
        raise NotImplementedError

    def finish_initialization(self) -> None:
        """Called once when initialization ends, after a last ``refresh``."""

    def step(self, t: float, h: float) -> None:
        """Advance the component from t to t + h [s] and set the outputs."""
        raise NotImplementedError

    def parameter_values(self) -> dict[str, object]:
        """The current values of this FMU's parameters, by name."""
        return {p.name: getattr(self, p.name) for p in self.parameters}

    def publish(self, **outputs) -> None:
        """Set output attributes by name."""
        for name, value in outputs.items():
            setattr(self, name, value)

    # -- FMI life cycle -------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = float(start_time)

    def enter_initialization_mode(self):
        self._initializing = True
        self._stale = True

    def exit_initialization_mode(self):
        self._refresh_if_stale()
        self.finish_initialization()
        self._initializing = False

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.step(current_time, step_size)
        return True

    def _refresh_if_stale(self) -> None:
        if self._stale:
            self.build()
            self.refresh()
            self._stale = False

    def _touched(self) -> None:
        if self._initializing:
            self._stale = True

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._touched()

    def set_integer(self, vrs, values):
        super().set_integer(vrs, values)
        self._touched()

    def set_boolean(self, vrs, values):
        super().set_boolean(vrs, values)
        self._touched()

    def get_real(self, vrs):
        if self._initializing:
            self._refresh_if_stale()
        return super().get_real(vrs)

    def get_integer(self, vrs):
        if self._initializing:
            self._refresh_if_stale()
        return super().get_integer(vrs)

    def get_boolean(self, vrs):
        if self._initializing:
            self._refresh_if_stale()
        return super().get_boolean(vrs)

    def log_error(self, message: str) -> None:
        """Queue an fmi2Error log message for the host."""
        self.log(message, Fmi2Status.error)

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

