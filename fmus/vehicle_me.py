"""VehicleME: our Vehicle as an FMI 2.0 Model Exchange FMU (``python -m fmus.vehicle_me``).

pythonfmu builds co-simulation FMUs only. For a host that integrates the Vehicle with its
own solver, ``fmus/native/vehicle_me.c`` has the equations of ``components/vehicle.py`` in
C (eqs. (1)-(8), the same right-hand side), with the host's solver in place of our RK4
(docs/design.md, "VehicleME"). Its interface is the co-simulation Vehicle's, read from the
same sources, so that names, units and defaults cannot drift:

* the inputs and outputs of the contract's vehicle role (``fmus.contract.VEHICLE``); the
  continuous states are the outputs ``STATES``, in the order of the component's state, each
  with its derivative ``der(<name>)``;
* the parameters of the co-simulation Vehicle (``fmus.auvtrack_vehicle.Vehicle``), but
  ``EXCLUDED``; each one's check (> 0, >= 0 or any finite value) is the one the component
  applies, found by trying values on it;
* the ModelStructure (what each derivative and output depends on) found by perturbing the
  component's own functions.

Two files come from here: the C header of the variables (``LAYOUT``; committed, so that a
wheel compiles the binary without importing pythonfmu; this module's ``__main__`` rewrites
it and the FMU build refuses a stale one) and, at build time, the modelDescription.xml.
"""
from __future__ import annotations

import sys
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from fmus.auvtrack_vehicle import Vehicle
from fmus.compiler import NATIVE, FmuBuildError
from fmus.runtime import archive
from fmus.contract import VEHICLE
from fmus.units import DISPLAY, unit_definitions

MODEL = "VehicleME"
LAYOUT = NATIVE / "vehicle_me_layout.h"
STATES = ("x", "y", "psi", "u_r", "v_r", "r")
EXCLUDED = {"internal_step": "the co-simulation Vehicle's RK4 step; the host's solver "
                             "chooses the steps of a Model Exchange FMU"}
DERIVATIVE_UNITS = {"m": "m/s", "rad": "rad/s", "m/s": "m/s2", "rad/s": "rad/s2"}
KINDS = ("state", "derivative", "input", "output", "fixed", "tunable")
CHECKS = ("any", "non_negative", "positive")


@dataclass(frozen=True)
class MeVariable:
    """One variable of VehicleME; its value reference is its position in ``variables()``."""

    name: str
    kind: str                    # one of KINDS
    unit: str
    description: str
    start: float | None = None   # inputs and parameters
    check: str = "any"           # parameters: one of CHECKS
    of: str | None = None        # derivatives: the state

    @property
    def identifier(self) -> str:
        """The C name of its value reference: VR_<name>, der(x) -> VR_der_x."""
        return "VR_" + self.name.replace("der(", "der_").rstrip(")")


def _slave() -> Vehicle:
    return Vehicle(instance_name="vehicle_me")


def component(values: dict[str, float]):
    """The component the co-simulation Vehicle builds from these parameter values."""
    slave = _slave()
    for name, value in values.items():
        setattr(slave, name, value)
    slave.build()
    return slave.model


def _check(name: str) -> str:
    """What the component requires of parameter ``name``: > 0, >= 0 or any finite value."""
    def refused(value: float) -> bool:
        try:
            component({name: value})
        except ValueError:
            return True
        return False
    return "positive" if refused(0.0) else "non_negative" if refused(-1.0) else "any"


def variables() -> list[MeVariable]:
    """States, derivatives, inputs, the other outputs, parameters: value reference order."""
    outputs = {v.name: v for v in VEHICLE.outputs}
    parameters = [p for p in Vehicle.parameters if p.name not in EXCLUDED]
    _verify_states(outputs, {p.name for p in parameters})
    found = [MeVariable(n, "state", outputs[n].unit, outputs[n].description) for n in STATES]
    found += [MeVariable(f"der({n})", "derivative", DERIVATIVE_UNITS[outputs[n].unit],
                         f"time derivative of {n}", of=n) for n in STATES]
    found += [MeVariable(v.name, "input", v.unit, v.description, float(v.default))
              for v in VEHICLE.inputs]
    found += [MeVariable(v.name, "output", v.unit, v.description)
              for v in VEHICLE.outputs if v.name not in STATES]
    found += [MeVariable(p.name, "tunable" if p.tunable else "fixed", p.unit, p.description,
                         float(p.start), _check(p.name)) for p in parameters]
    return found


def _verify_states(outputs: dict, parameters: set[str]) -> None:
    """STATES are outputs, in the component's state order, each started from <name>0."""
    starts = {f"{n}0": float(i + 1) for i, n in enumerate(STATES)}
    if not (set(STATES) <= set(outputs) and set(starts) <= parameters
            and component(starts).state == tuple(starts.values())):
        raise FmuBuildError(f"fmus/vehicle_me.py: STATES {STATES} are not the Vehicle's state "
                            "(outputs started from <name>0, in the component's order)")


# -- ModelStructure -------------------------------------------------------------------------

# a point where no term of the right-hand side vanishes
_GENERIC = {"x0": 11.0, "y0": -7.0, "psi0": 0.7, "u_r0": 0.9, "v_r0": -0.4, "r0": 0.3,
            "current_speed": 0.2, "current_direction": 1.1}
_INPUTS = {"F": 120.0, "T": 15.0}


def _evaluate(parameters: dict, state=None, inputs=None) -> dict[str, float]:
    """The derivatives and outputs of the component at ``state`` (default: its initial one)."""
    model = component(parameters)
    if state is not None:
        model.state = tuple(state)
    inputs = {**_INPUTS, **(inputs or {})}
    rates = model.derivatives(model.state, inputs["F"], inputs["T"])
    return {**{f"der({n})": r for n, r in zip(STATES, rates)},
            **model.outputs()._asdict()}


def structure(found: list[MeVariable]) -> dict[str, dict[str, list[str]]]:
    """{"Outputs"|"Derivatives"|"InitialUnknowns": {unknown: [what it depends on]}}: during
    a run, the states and inputs whose change changes an output or derivative; at
    initialization, the parameters and inputs (the states start from parameters)."""
    state0 = [_GENERIC[f"{n}0"] for n in STATES]
    running, initial = _evaluate(_GENERIC, state0), _evaluate(_GENERIC)
    depends: dict[str, dict[str, set[str]]] = {"run": {n: set() for n in running},
                                               "init": {n: set() for n in running}}

    def note(when: str, base: dict, moved: dict, name: str) -> None:
        for unknown, value in base.items():
            if moved[unknown] != value:
                depends[when][unknown].add(name)

    for var in found:
        if var.kind == "state":
            moved = list(state0)
            moved[STATES.index(var.name)] += 1e-3
            note("run", running, _evaluate(_GENERIC, moved), var.name)
        elif var.kind == "input":
            bumped = {var.name: _INPUTS[var.name] + 1.0}
            note("run", running, _evaluate(_GENERIC, state0, bumped), var.name)
            note("init", initial, _evaluate(_GENERIC, inputs=bumped), var.name)
        elif var.kind in ("fixed", "tunable"):
            value = _GENERIC.get(var.name, var.start) * (1.0 + 1e-3)
            note("init", initial, _evaluate({**_GENERIC, var.name: value}), var.name)
    order = [v.name for v in found]

    def listed(when: str, kinds: tuple[str, ...]) -> dict[str, list[str]]:
        return {v.name: sorted(depends[when][v.name], key=order.index)
                for v in found if v.kind in kinds}
    return {"Outputs": listed("run", ("state", "output")),
            "Derivatives": listed("run", ("derivative",)),
            "InitialUnknowns": listed("init", ("state", "derivative", "output"))}


# -- the C header ---------------------------------------------------------------------------

def _c_number(value: float | None) -> str:
    return repr(float(value or 0.0))


def _layout_body(found: list[MeVariable]) -> list[str]:
    states = [v for v in found if v.kind == "state"]
    lines = [f"#define VME_NX {len(states)}", f"#define VME_NV {len(found)}",
             "enum { " + ", ".join(f"VME_{k.upper()}" for k in KINDS) + " };",
             "enum { " + ", ".join(f"VME_{c.upper()}" for c in CHECKS) + " };", ""]
    lines += [f"#define {v.identifier} {vr}" for vr, v in enumerate(found)]
    lines += ["", "/* name, kind, check, start (inputs and parameters) */",
              "static const struct { const char *name; int kind, check; double start; } "
              "VME[VME_NV] = {"]
    lines += [f'    {{"{v.name}", VME_{v.kind.upper()}, VME_{v.check.upper()}, '
              f"{_c_number(v.start)}}}," for v in found]
    lines += ["};", "", "/* the parameter each state starts from */",
              "static const unsigned VME_INITIAL[VME_NX] = {"
              + ", ".join(f"VR_{v.name}0" for v in states) + "};"]
    return lines


def guid(found: list[MeVariable]) -> str:
    """The GUID: a digest of the variables (the interface the binary and the XML share)."""
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL,
                                "auvtrack:VehicleME:" + "\n".join(_layout_body(found)))) + "}"


def layout(found: list[MeVariable] | None = None) -> str:
    """The text of ``LAYOUT``."""
    found = found if found is not None else variables()
    head = ["/* Generated by `python -m fmus.vehicle_me` from fmus/contract.py (the vehicle role),",
            " * fmus/auvtrack_vehicle.py (its parameters) and components/vehicle.py (their",
            " * checks); do not edit. VehicleME's variables (vehicle_me.c): a variable's value",
            " * reference is its position, as in the model description. */",
            "#ifndef AUVTRACK_VEHICLE_ME_LAYOUT_H", "#define AUVTRACK_VEHICLE_ME_LAYOUT_H", "",
            f'#define VME_GUID "{guid(found)}"']
    return "\n".join(head + _layout_body(found) + ["", "#endif", ""])


def check_layout(found: list[MeVariable]) -> None:
    """``FmuBuildError`` unless ``LAYOUT`` is what the sources give now."""
    if not LAYOUT.is_file() or LAYOUT.read_text() != layout(found):
        raise FmuBuildError(f"{LAYOUT} does not match fmus/contract.py and "
                            "fmus/auvtrack_vehicle.py: run 'python -m fmus.vehicle_me'")


# -- the model description ------------------------------------------------------------------

def _number(value: float) -> str:
    return repr(float(value))


def model_description(found: list[MeVariable] | None = None) -> bytes:
    """modelDescription.xml of VehicleME (FMI 2.0, Model Exchange)."""
    found = found if found is not None else variables()
    root = Element("fmiModelDescription", fmiVersion="2.0", modelName=MODEL,
                   guid=guid(found), description=f"{VEHICLE.summary} Model Exchange: the "
                   "host's solver integrates the same equations.", author=Vehicle.author,
                   version=Vehicle.version, license=Vehicle.license, generationTool="auvtrack",
                   variableNamingConvention="flat", numberOfEventIndicators="0")
    SubElement(root, "ModelExchange", modelIdentifier=MODEL, needsExecutionTool="false",
               completedIntegratorStepNotNeeded="true", canBeInstantiatedOnlyOncePerProcess=
               "false", canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="false",
               canSerializeFMUstate="false", providesDirectionalDerivative="false")
    root.append(unit_definitions({v.unit for v in found if v.unit}))
    experiment = Vehicle.default_experiment
    SubElement(root, "DefaultExperiment", startTime=_number(experiment.start_time),
               stopTime=_number(experiment.stop_time), stepSize=_number(experiment.step_size))
    variables_ = SubElement(root, "ModelVariables")
    index = {v.name: i + 1 for i, v in enumerate(found)}
    for vr, var in enumerate(found):
        causality, variability, initial = {
            "state": ("output", "continuous", "calculated"),
            "derivative": ("local", "continuous", "calculated"),
            "input": ("input", "continuous", None),
            "output": ("output", "continuous", "calculated"),
            "fixed": ("parameter", "fixed", "exact"),
            "tunable": ("parameter", "tunable", "exact")}[var.kind]
        element = SubElement(variables_, "ScalarVariable", name=var.name,
                             valueReference=str(vr), causality=causality,
                             variability=variability, description=var.description)
        if initial:
            element.set("initial", initial)
        real = SubElement(element, "Real")
        if var.unit:
            real.set("unit", var.unit)
            if var.unit in DISPLAY:
                real.set("displayUnit", DISPLAY[var.unit][0])
        if var.of:
            real.set("derivative", str(index[var.of]))
        if var.start is not None:
            real.set("start", _number(var.start))
    structure_ = SubElement(root, "ModelStructure")
    for kind, unknowns in structure(found).items():
        group = SubElement(structure_, kind)
        for name, deps in unknowns.items():
            SubElement(group, "Unknown", index=str(index[name]),
                       dependencies=" ".join(str(index[d]) for d in deps))
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def build_fmu(dest: Path, binary: Path) -> Path:
    """Write ``dest`` (VehicleME.fmu) with the compiled ``binary``; refuses a stale LAYOUT."""
    found = variables()
    check_layout(found)
    partial = dest.with_suffix(".fmu.part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(archive.member("modelDescription.xml"), model_description(found))
        zf.write(binary, f"binaries/linux64/{MODEL}.so")
    partial.replace(dest)
    return dest


if __name__ == "__main__":
    if len(sys.argv) != 1:
        sys.exit("usage: python -m fmus.vehicle_me   (rewrites fmus/native/vehicle_me_layout.h)")
    LAYOUT.write_text(layout())
    print(LAYOUT)
