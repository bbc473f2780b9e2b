"""Each of our five FMUs as a clean FMI 2.0 co-simulation FMU (issue 3): XSD-valid, units on
every Real, a complete FMU state, fmi2Reset, independent instances, fmi2Error with a log
message naming the variable for bad input, and a run in a C host with an empty environment.

The FMUs are driven in this process through ``auvtrack.check.fmu_probe.Instance`` (fmpy).
"""
from __future__ import annotations

import math
import zipfile

import fmpy
import fmu_kit
import pytest
from shared import unzip
from lxml import etree

from auvtrack.check import compliance
from auvtrack.check.fmu_probe import DISCARD, ERROR, OK, Instance
from components.target import CircularTarget
from components.vehicle import Vehicle
from fmus.build import SLAVES, model_role
from fmus.contract import ROLES

H = 0.1
INSTANCES = list(SLAVES)          # every FMU model we build


def stimulus(model: str, t: float) -> dict:
    """Inputs at time t that make every part of the FMU's state move."""
    k = round(t / H)
    role = model_role(model)
    return {
        "target": {},
        "vehicle": {"F": 100.0 + 50.0 * math.sin(0.3 * t), "T": 20.0 * math.sin(t)},
        "sonar": {"auv_x": 270.0 + t, "auv_y": 310.0, "auv_psi": -0.3 + 0.01 * t,
                  "target_x": 300.0 + 0.5 * t, "target_y": 300.0},
        "estimator": {"range": 30.0 + math.sin(t), "bearing": 0.2 * math.cos(t),
                      "valid": True, "ping_count": k + 1, "sensor_x": 270.0 + t,
                      "sensor_y": 310.0, "sensor_psi": -0.3},
        "controller": {"target_x": 300.0 + 0.5 * t, "target_y": 300.0, "target_valid": True,
                       "x": 270.0 + t, "y": 310.0, "psi": -0.3, "r": 0.01},
    }[role]


@pytest.fixture(scope="session")
def unzipped(build_dir):
    """model -> (model description, unzip folder) of the built FMUs."""
    return {m: (fmpy.read_model_description(str(build_dir / "fmus" / f"{m}.fmu")),
                unzip(build_dir / "fmus" / f"{m}.fmu")) for m in INSTANCES}


def new(unzipped, model, name="a") -> Instance:
    md, folder = unzipped[model]
    return Instance(folder, md, name)


def outputs(model):
    return [v.name for v in ROLES[model_role(model)].outputs]


def run(inst: Instance, model: str, t0: float, n: int) -> list[dict]:
    rows = []
    for k in range(n):
        t = t0 + k * H
        for name, value in stimulus(model, t).items():
            assert inst.set(name, value).status == OK
        call = inst.call("doStep", t, H)
        assert call.status == OK, str(call)
        rows.append(inst.get(outputs(model)))
    return rows


def started(unzipped, model, name="a", values=None) -> Instance:
    inst = new(unzipped, model, name)
    inputs = stimulus(model, 0.0)
    call = inst.initialize(0.0, {**inputs, **(values or {})})
    assert call.status == OK, str(call)
    return inst


@pytest.mark.parametrize("model", INSTANCES)
def test_model_description_is_valid_against_the_fmi_2_0_xsd(build_dir, model):
    schema = etree.XMLSchema(etree.parse(str(compliance.XSD)))
    with zipfile.ZipFile(build_dir / "fmus" / f"{model}.fmu") as zf:
        doc = etree.fromstring(zf.read("modelDescription.xml"))
    assert schema.validate(doc), schema.error_log
    assert "inf" not in {e.get("start") for e in doc.iter("Real")}


@pytest.mark.parametrize("model", INSTANCES)
def test_every_real_has_a_defined_unit_and_state_is_declared(unzipped, model):
    md, _ = unzipped[model]
    result = compliance.check_units(md, required=True)
    assert result.status == compliance.PASS and "warning" not in result.detail
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


@pytest.mark.parametrize("model", INSTANCES)
def test_state_round_trip_get_set_and_serialized(unzipped, model):
    a = started(unzipped, model)
    run(a, model, 0.0, 20)
    assert a.call("getFMUstate").status == OK
    state = a.result
    first = run(a, model, 2.0, 15)
    assert a.call("setFMUstate", state).status == OK
    assert run(a, model, 2.0, 15) == first
    assert a.call("serializeFMUstate", state).status == OK
    data = a.result
    # the serialized state restores a fresh instance, too
    b = new(unzipped, model, "b")
    assert b.call("deSerializeFMUstate", data).status == OK
    assert b.call("setFMUstate", b.result).status == OK
    assert run(b, model, 2.0, 15) == first
    assert a.call("freeFMUstate", state).status == OK
    for inst in (a, b):
        inst.call("terminate")
        inst.free()


@pytest.mark.parametrize("model", INSTANCES)
def test_reset_returns_to_the_instantiated_state(unzipped, model):
    md, _ = unzipped[model]
    param = next(v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real")
    fresh = started(unzipped, model, "fresh")
    expected = run(fresh, model, 0.0, 10)
    inst = started(unzipped, model, values={param.name: float(param.start) * 1.5 + 0.1})
    changed = run(inst, model, 0.0, 10)
    assert inst.call("reset").status == OK
    assert inst.get([param.name]) == {param.name: float(param.start)}   # the default again
    assert inst.initialize(0.0, stimulus(model, 0.0)).status == OK
    assert run(inst, model, 0.0, 10) == expected
    assert changed != expected or model == "Controller"
    for i in (fresh, inst):
        i.free()


@pytest.mark.parametrize("model", INSTANCES)
def test_two_instances_are_independent(unzipped, model):
    alone = run(started(unzipped, model, "alone"), model, 0.0, 10)
    a, b = started(unzipped, model, "a"), started(unzipped, model, "b")
    rows = []
    for k in range(10):
        rows += run(a, model, k * H, 1)
        run(b, model, 5.0 + k * H, 1)      # b gets other inputs, interleaved with a
    assert rows == alone
    a.free()
    b.free()


INPUTS = [(m, next(v.name for v in ROLES[model_role(m)].inputs if v.type == "Real"))
          for m in INSTANCES if ROLES[model_role(m)].inputs]


@pytest.mark.parametrize("model, name", INPUTS)
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input_is_an_error_naming_the_variable(unzipped, model, name, bad):
    inst = started(unzipped, model)
    before = run(inst, model, 0.0, 3)[-1]
    assert inst.call("getFMUstate").status == OK
    state = inst.result
    call = inst.set(name, bad)
    assert call.status == ERROR, str(call)
    assert any(status == ERROR and f"input {name} must be finite" in text
               for status, text in call.messages), call.messages
    assert inst.get(outputs(model)) == before            # the value was not taken
    step = inst.call("doStep", 0.3, H)
    assert step.status == ERROR and "error state" in str(step)
    assert inst.call("setFMUstate", state).status == OK  # recovery from a saved state
    assert len(run(inst, model, 0.3, 2)) == 2
    inst.free()


INVALID = [("Vehicle", "m11", -1.0, "m11 must be > 0"),
           ("Vehicle", "internal_step", 0.0, "internal_step must be > 0"),
           ("Sonar", "sigma_range", -0.5, "sigma_range must be >= 0"),
           ("Estimator", "sigma_bearing", -0.01, "sigma_bearing must be > 0"),
           ("EkfEstimator", "sigma_range", 0.0, "sigma_range must be > 0"),
           ("Controller", "limit_distance", 40.0, "desired_distance must be > limit_distance"),
           ("Target", "radius", math.nan, "parameter radius must be finite")]


@pytest.mark.parametrize("model, name, value, message", INVALID)
def test_invalid_parameter_is_an_error_naming_it(unzipped, model, name, value, message):
    inst = new(unzipped, model)
    calls = [inst.call("setupExperiment", None, 0.0), inst.set(name, value),
             inst.call("enterInitializationMode"), inst.call("exitInitializationMode")]
    failed = next(c for c in calls if c.status != OK)
    assert failed.status == ERROR and message in str(failed), [str(c) for c in calls]
    step = inst.call("doStep", 0.0, H)
    assert step.status == ERROR
    assert all(math.isfinite(v) for v in inst.get(
        [v for v in outputs(model) if inst.variables[v].type == "Real"]).values())
    inst.free()                                           # no crash after the error


def test_non_finite_result_is_an_error_and_outputs_stay_finite(unzipped):
    inst = started(unzipped, "Vehicle")
    before = inst.get(outputs("Vehicle"))
    assert inst.set("F", 1e308).status == OK
    call = inst.call("doStep", 0.0, 10.0)
    assert call.status == ERROR and "is not finite" in str(call)
    assert inst.get(outputs("Vehicle")) == before
    inst.free()


@pytest.fixture(scope="session")
def c_host(tmp_path_factory):
    return fmu_kit.compile_c_host(tmp_path_factory.mktemp("c_host"))


@pytest.mark.parametrize("model", INSTANCES)
def test_c_host_runs_the_fmu_with_an_empty_environment(unzipped, c_host, model):
    """No LD_PRELOAD, no PYTHONHOME/PYTHONPATH, no PATH: the binary loads libpython and the
    embedded interpreter finds its standard library and the build's site-packages; then
    terminate, free, dlclose and the end of main, with no crash."""
    md, folder = unzipped[model]
    names = [v.name for v in ROLES[model_role(model)].outputs if v.type == "Real"]
    vrs = {v.name: v.valueReference for v in md.modelVariables if v.name in names}
    proc = fmu_kit.run_c_host(c_host, [folder], "--steps", 100, "--step-size", repr(H),
                              "--real", ",".join(map(str, vrs.values())))
    instance = f"{model}_1"
    lines = dict(line.split("=", 1) for line in proc.stdout.splitlines()
                 if line.startswith(f"{instance} "))
    assert float(lines[f"{instance} t"]) == pytest.approx(10.0), (proc.stdout, proc.stderr)
    got = {name: float(lines[f"{instance} vr{vr}"]) for name, vr in vrs.items()}
    assert all(math.isfinite(x) for x in got.values())
    if model == "Target":   # eq. (21) at t = 10 s
        assert got["x"] == pytest.approx(300 + 100 * math.sin(10 * math.pi / 720), abs=1e-12)
        assert got["y"] == pytest.approx(200 + 100 * math.cos(10 * math.pi / 720), abs=1e-12)
        assert got["x"] == pytest.approx(CircularTarget().state(10.0).x, abs=1e-12)
    if model == "Vehicle":  # no force: drifts with the current, as the component does
        vehicle = Vehicle()
        for _ in range(100):
            vehicle.step(H, 0.0, 0.0)
        assert got["x"] == pytest.approx(vehicle.outputs().x, abs=1e-9)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
