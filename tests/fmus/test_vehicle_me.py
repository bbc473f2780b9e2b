"""VehicleME (fmus/vehicle_me.py, fmus/native/vehicle_me.c): the Vehicle as an FMI 2.0 Model
Exchange FMU, built with the others. It is valid, it has the co-simulation Vehicle's
interface, its binary's signatures are the standard's, and integrated by CVode it agrees
with the co-simulation Vehicle: in fmpy.simulate_fmu with constant inputs, and stepped as a
master steps it with inputs that change at each communication point."""
from __future__ import annotations

import math
import subprocess

import fmpy
import fmpy.validation
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from shared import unzip
from fmu_kit import FMPY_HEADERS, cc, step_model_exchange
from test_fmu_matches_component import H, N, T, run_fmu, signals

from fmus import vehicle_me
from fmus.build import NATIVE
from fmus.contract import VEHICLE
from master.fmi.callbacks import callbacks_for

OUTPUTS = [v.name for v in VEHICLE.outputs]
START = {"x0": 270.0, "y0": 310.0, "psi0": -0.32, "u_r0": 0.5, "v_r0": -0.05, "r0": 0.02,
         "current_speed": 0.2, "current_direction": 1.0, "m11": 230.0}


@pytest.fixture(scope="module")
def fmus(build_dir):
    return build_dir / "fmus" / "VehicleME.fmu", build_dir / "fmus" / "Vehicle.fmu"


def interface(md, skip=()) -> dict:
    """name -> (causality, variability, type, unit, display unit, start) of the variables
    but derivatives."""
    return {v.name: (v.causality, v.variability, v.type, v.unit, v.displayUnit,
                     None if v.start is None else float(v.start))
            for v in md.modelVariables if v.derivative is None and v.name not in skip}


def test_valid_with_the_interface_of_the_co_simulation_vehicle(fmus):
    me, cs = fmus
    assert fmpy.validation.validate_fmu(str(me)) == []
    md, md_cs = fmpy.read_model_description(str(me)), fmpy.read_model_description(str(cs))
    assert md.modelExchange is not None and md.coSimulation is None
    assert md.modelExchange.modelIdentifier == "VehicleME"
    assert interface(md) == interface(md_cs, skip=vehicle_me.EXCLUDED)
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states == list(vehicle_me.STATES) and md.numberOfContinuousStates == 6
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in states]
    assert [d.variable.unit for d in md.derivatives] == ["m/s", "m/s", "rad/s", "m/s2",
                                                          "m/s2", "rad/s2"]
    # as the contract says: no output depends on an input within a step
    inputs = {v.name for v in VEHICLE.inputs}
    assert [u.variable.name for u in md.outputs] == OUTPUTS[:3] + ["u_r", "v_r", "r", "u", "v"]
    assert not any(inputs & {d.name for d in u.dependencies} for u in md.outputs)


def test_the_layout_header_is_current():
    assert vehicle_me.LAYOUT.read_text() == vehicle_me.layout(), \
        "run: python -m fmus.vehicle_me"


def test_the_binary_has_the_standards_signatures(tmp_path):
    # against fmpy's copy of fmi2Functions.h, whose prototypes then declare every function
    proc = subprocess.run([cc(), "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror",
                           "-fvisibility=hidden", "-DAUVTRACK_STANDARD_HEADERS",
                           "-I", str(FMPY_HEADERS), "-Wl,-z,defs", "-o", str(tmp_path / "v.so"),
                           str(NATIVE / "vehicle_me.c"), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


class Sink:
    """The log messages of an instance (master.fmi.callbacks' sink protocol)."""

    def __init__(self):
        self.messages: list[str] = []

    def add(self, instance_name, status, message) -> None:
        self.messages.append((message or b"").decode())


def instantiated(me, sink=None, guid=None) -> tuple[FMU2Model, dict]:
    md = fmpy.read_model_description(str(me))
    model = FMU2Model(guid=guid or md.guid, modelIdentifier="VehicleME",
                      unzipDirectory=unzip(me), instanceName="me")
    sink = sink or Sink()
    model.sink, model.callbacks_ = sink, callbacks_for(sink)
    model.instantiate(callbacks=model.callbacks_)
    return model, {v.name: v.valueReference for v in md.modelVariables}


def test_the_equations_are_the_components(fmus):
    """At random states, inputs and parameters, VehicleME's derivatives and outputs are the
    component's to rounding (the same expressions, in the same order)."""
    rng = np.random.default_rng(15)
    model, vr = instantiated(fmus[0])
    worst = 0.0
    for _ in range(20):
        values = {"x0": rng.uniform(-500, 500), "y0": rng.uniform(-500, 500),
                  "psi0": rng.uniform(-10, 10), "u_r0": rng.uniform(-2, 2),
                  "v_r0": rng.uniform(-1, 1), "r0": rng.uniform(-0.5, 0.5),
                  "current_speed": rng.uniform(0, 0.5), "current_direction": rng.uniform(-4, 4),
                  **{c: rng.uniform(20, 400) for c in ("m11", "m22", "m33", "X_u", "X_uu",
                                                       "Y_v", "Y_vv", "N_r", "N_rr")}}
        force, torque = rng.uniform(-500, 500), rng.uniform(-200, 200)
        model.reset()
        model.setReal([vr[n] for n in values], list(values.values()))
        model.setReal([vr["F"], vr["T"]], [force, torque])
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        model.exitInitializationMode()
        got = model.getReal([vr[f"der({s})"] for s in vehicle_me.STATES] + [vr[n] for n in OUTPUTS])
        component = vehicle_me.component(values)
        want = [*component.derivatives(component.state, force, torque), *component.outputs()]
        worst = max(worst, max(abs(g - w) / max(1.0, abs(w)) for g, w in zip(got, want)))
    model.freeInstance()
    assert worst < 1e-14, worst     # measured 0: bit-identical with this compiler and libm


# What CVode (rtol 1e-10; atol 1e-10, the nominals being 1) leaves of a 30 s run: its
# global error, some 10-1000 times its tolerance, on positions of 300 m, their heading and
# velocities; the co-simulation Vehicle's RK4 (0.05 s) adds some 1e-9 m.
BOUNDS = {"x": 2e-6, "y": 2e-6, "psi": 1.5e-7, "u": 6e-8, "v": 6e-8, "r": 6e-8, "u_r": 6e-8,
          "v_r": 6e-8}


def test_simulate_fmu_agrees_with_the_co_simulation_vehicle(fmus, tmp_path):
    """Constant F and T and a current, 30 s: VehicleME in fmpy.simulate_fmu (CVode) against
    the co-simulation Vehicle FMU stepped at 0.1 s."""
    me, cs = fmus
    force, torque = 150.0, -8.0
    reference = run_fmu(cs, tmp_path, signals(F=np.full(N + 1, force), T=np.full(N + 1, torque)),
                        START)

    def difference(rtol: float) -> dict[str, float]:
        result = fmpy.simulate_fmu(str(me), stop_time=N * H, output_interval=H,
                                   relative_tolerance=rtol,
                                   start_values={**START, "F": force, "T": torque})
        assert np.allclose(result["time"], T)
        return {n: float(np.abs(result[n] - reference[n]).max()) for n in OUTPUTS}

    tight, loose = difference(1e-10), difference(1e-8)
    assert all(tight[n] < BOUNDS[n] for n in OUTPUTS), tight   # measured x 4.5e-7, psi 3.1e-8
    # a tighter tolerance, a closer agreement: what is left is the solver's error
    assert loose["x"] > 10 * tight["x"], (loose, tight)


def test_stepped_as_a_master_steps_it_agrees_with_the_co_simulation_vehicle(fmus, tmp_path):
    """Inputs that change at every communication point (0.1 s), held over each step as the
    co-simulation Vehicle holds them, CVode reset at each (fmu_kit.step_model_exchange)."""
    me, cs = fmus
    force, torque = 100.0 + 50.0 * np.sin(0.05 * T), 20.0 * np.sin(0.3 * T)
    reference = run_fmu(cs, tmp_path, signals(F=force, T=torque), START)
    rows = step_model_exchange(me, N * H, H, start=START, outputs=OUTPUTS,
                               inputs=lambda t: {"F": force[round(t / H)],
                                                 "T": torque[round(t / H)]})
    assert np.allclose(rows[:, 0], T)
    difference = {n: float(np.abs(rows[:, i + 1] - reference[n]).max())
                  for i, n in enumerate(OUTPUTS)}
    assert all(difference[n] < BOUNDS[n] for n in OUTPUTS), difference   # x 1.7e-7


def test_bad_input_is_one_error_naming_it(fmus):
    me = fmus[0]
    sink = Sink()
    with pytest.raises(Exception, match="Failed to instantiate"):
        instantiated(me, sink, guid="{00000000-0000-0000-0000-000000000000}")
    assert "wrong GUID {00000000-0000-0000-0000-000000000000}" in sink.messages[-1]

    model, vr = instantiated(me)

    def refused(call, *args) -> str:
        with pytest.raises(FMICallException, match="status 3"):
            call(*args)
        return model.sink.messages[-1]

    assert refused(model.setReal, [vr["x"]], [1.0]) == ("fmi2SetReal: x is a continuous state "
        "(set its start parameter before initialization, or fmi2SetContinuousStates)")
    assert refused(model.setReal, [vr["u"]], [1.0]) == "fmi2SetReal: u is calculated and cannot be set"
    assert refused(model.setReal, [vr["F"]], [math.nan]) == "fmi2SetReal: F must be finite (got nan)"
    assert "value reference 99" in refused(model.setReal, [99], [1.0])
    model.setReal([vr["m11"]], [-1.0])
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    assert refused(model.exitInitializationMode) == \
        "fmi2ExitInitializationMode: m11 must be > 0 (got -1)"
    model.setReal([vr["m11"]], [215.0])
    model.exitInitializationMode()
    assert refused(model.setReal, [vr["m22"]], [1.0]) == \
        "fmi2SetReal: m22 is a fixed parameter: set it before initialization"
    model.enterContinuousTimeMode()
    assert refused(model.setReal, [vr["current_speed"]], [0.3]) == ("fmi2SetReal: current_speed "
        "is a tunable parameter: set it in event mode (fmi2EnterEventMode)")
    assert "not allowed in continuous-time mode" in refused(model.newDiscreteStates)
    model.enterEventMode()
    assert refused(model.setReal, [vr["current_speed"]], [-0.1]) == \
        "fmi2SetReal: current_speed must be >= 0 (got -0.10000000000000001)"
    model.freeInstance()


def test_a_tunable_current_set_in_event_mode_acts_at_once(fmus):
    model, vr = instantiated(fmus[0])
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()            # at rest, heading 0, the default current
    model.setReal([vr["current_speed"], vr["current_direction"]], [0.3, math.pi / 2])
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    assert model.getReal([vr["der(x)"], vr["der(y)"], vr["u"], vr["v"]]) == \
        pytest.approx([0.0, 0.3, 0.0, 0.3], abs=1e-16)
    model.freeInstance()
