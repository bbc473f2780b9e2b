"""FMUs of the other FMI versions and interfaces (issue 15), hand-written in C from the
standards (tests/c_fmu/fmi1, fmi3, me; fmu_kit compiles them against fmpy's copies of the
standards' headers), each checked against its analytic solution, both when fmpy runs it
(``fmpy.simulate_fmu``) and when fmpy's classes are called one by one, as a master calls
them (``FMU1Slave``, ``FMU3Slave``, ``FMU2Model`` with fmpy's ``CVodeSolver`` and
``ForwardEuler``: ``fmu_kit.step_model_exchange``):

* Ramp1, FMI 1.0 co-simulation: x' = k + u, Real/Integer/Boolean outputs;
* Types3, FMI 3.0 co-simulation: Float64, Float32, Int32, UInt64, Boolean, a Float64[3];
* Decay, FMI 2.0 Model Exchange: x' = -k x + u, a state event (a reset at a level) and
  time events (a sampled output).
"""
from __future__ import annotations

import ctypes
import math

import fmpy
import fmpy.validation
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException, FMU1Slave
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Slave

from fmu_kit import build_decay, build_ramp1, build_types3, step_model_exchange


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("other_fmi")
    return {"Ramp1": build_ramp1(folder), "Types3": build_types3(folder),
            "Decay": build_decay(folder)}


def loaded(fmu, cls, name="instance"):
    """(model description, an instance of fmpy's ``cls`` for the FMU, not yet instantiated)."""
    md = fmpy.read_model_description(str(fmu))
    interface = md.modelExchange if cls is FMU2Model else md.coSimulation
    return md, cls(guid=md.guid, modelIdentifier=interface.modelIdentifier,
                   unzipDirectory=fmpy.extract(str(fmu)), instanceName=name)


def test_each_is_valid_and_of_its_version_and_interface(fmus):
    kinds = {"Ramp1": ("1.0", True, False), "Types3": ("3.0", True, False),
             "Decay": ("2.0", False, True)}
    for model, (version, cs, me) in kinds.items():
        assert fmpy.validation.validate_fmu(str(fmus[model])) == [], model
        md = fmpy.read_model_description(str(fmus[model]))
        assert (md.fmiVersion, md.coSimulation is not None,
                md.modelExchange is not None) == (version, cs, me)


# -- FMI 1.0 co-simulation ------------------------------------------------------------------

def test_fmi1_ramp_in_simulate_fmu_is_the_analytic_ramp(fmus):
    # u steps from 0 to 1 at t = 1.5 (an input event); fmpy applies the inputs of t before
    # the step from t
    t0, x0, k = 0.5, -1.0, 0.5
    signal = np.array([(t0, 0.0), (1.5, 0.0), (1.5, 1.0), (2.5, 1.0)],
                      dtype=[("time", float), ("u", float)])
    result = fmpy.simulate_fmu(str(fmus["Ramp1"]), start_time=t0, stop_time=2.5,
                               output_interval=0.1, start_values={"x0": x0, "k": k},
                               input=signal, output=["x", "steps", "positive"])
    t = result["time"]
    x = x0 + k * (t - t0) + np.maximum(0.0, t - 1.5)
    assert len(t) == 21 and np.allclose(t, t0 + 0.1 * np.arange(21))
    assert np.abs(result["x"] - x).max() < 1e-12
    assert result["steps"].tolist() == list(range(21))
    assert result["positive"].tolist() == (x > 0).tolist()
    assert result["positive"].tolist().index(True) == 14       # x crosses 0 at t = 11/6


def fmi1_statuses(slave: FMU1Slave) -> FMU1Slave:
    """fmpy 0.3.32 declares the result of fmiInitializeSlave, fmiDoStep, fmiCancelStep,
    fmiSet/GetReal*Derivatives and fmiGet*Status as a char pointer: fmiOK is read as None and
    any other status as an address (a crash). Read them as the fmiStatus they are."""
    for name, function in slave._functions.items():
        if function.restype is ctypes.c_char_p and name not in ("fmi1GetTypesPlatform",
                                                                "fmi1GetVersion"):
            function.restype = ctypes.c_int
    return slave


def test_fmi1_slave_by_hand(fmus):
    md, slave = loaded(fmus["Ramp1"], FMU1Slave)
    declared = {n for n, f in slave._functions.items() if f.restype is ctypes.c_char_p}
    assert {"fmi1InitializeSlave", "fmi1DoStep"} <= declared, \
        "fmpy now reads FMI 1.0 statuses as statuses: fmi1_statuses() may go"
    fmi1_statuses(slave)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave.instantiate()
    slave.setReal([vr["k"]], [2.0])
    slave.initialize(tStart=1.0)
    with pytest.raises(FMICallException, match="status 3"):   # a parameter, now fixed
        slave.setReal([vr["k"]], [3.0])
    slave.setReal([vr["u"]], [0.25])
    for i in range(4):
        slave.doStep(1.0 + 0.5 * i, 0.5)
    with pytest.raises(FMICallException, match="status 3"):   # not where the last one ended
        slave.doStep(2.0, 0.5)
    with pytest.raises(FMICallException, match="status 3"):
        slave.setReal([vr["u"]], [math.nan])
    assert slave.getReal([vr["x"]]) == [1.0 + 2.25 * 2.0]
    assert slave.getInteger([vr["steps"]]) == [4]
    assert slave.getBoolean([vr["positive"]]) == [1]           # fmi1Boolean is a char
    assert slave.getRealStatus(2).value == 3.0                 # fmiLastSuccessfulTime
    slave.terminate()
    slave.freeInstance()


def test_fmi1_wrong_guid_gives_no_instance(fmus):
    md, slave = loaded(fmus["Ramp1"], FMU1Slave)
    slave.guid = "{00000000-0000-0000-0000-000000000000}"
    slave.instantiate()                 # fmpy does not raise for FMI 1.0
    assert slave.component is None


# -- FMI 3.0 co-simulation ------------------------------------------------------------------

TICK = 2 ** 58 + 1      # count * TICK needs all 64 bits of a UInt64 and is no float


def test_fmi3_types_in_simulate_fmu_are_the_analytic_values(fmus):
    start = {"x0": 0.5, "k": 1.5, "u": 0.25, "increment": 3, "gain": 0.25, "tick": TICK}
    enable = np.array([(0.0, True), (1.0, False), (2.0, False)],
                      dtype=[("time", float), ("enable", np.bool_)])
    result = fmpy.simulate_fmu(str(fmus["Types3"]), stop_time=2.0, output_interval=0.1,
                               start_values=start, input=enable,
                               output=["x", "count", "v", "y", "ticks"])
    dtype = result.dtype
    assert (dtype["x"], dtype["y"], dtype["count"], dtype["ticks"]) == \
        (np.float64, np.float32, np.int32, np.uint64)
    assert dtype["v"].shape == (3,)
    t = result["time"]
    x = 0.5 + 1.5 * np.minimum(t, 1.0) + 0.25 * t
    assert np.abs(result["x"] - x).max() < 1e-12
    assert np.array_equal(result["v"], np.outer(result["x"], [1.0, 2.0, 3.0]))
    assert np.array_equal(result["y"], np.float32(0.25) * result["x"].astype(np.float32))
    n = np.arange(len(t))
    assert result["count"].tolist() == (3 * n).tolist()
    assert [int(v) for v in result["ticks"]] == [3 * i * TICK for i in range(len(t))]
    assert int(result["ticks"][-1]) > 2 ** 63


def test_fmi3_slave_by_hand(fmus):
    md, slave = loaded(fmus["Types3"], FMU3Slave)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    assert [v.shape for v in md.modelVariables if v.name == "v"] == [(3,)]
    slave.instantiate()
    slave.setUInt64([vr["tick"]], [TICK])
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    with pytest.raises(FMICallException, match="status 3"):   # fixed after initialization
        slave.setFloat64([vr["k"]], [1.0])
    slave.setInt32([vr["increment"]], [2])
    slave.setFloat32([vr["gain"]], [0.5])
    assert slave.doStep(0.0, 0.5) == (False, False, False, 0.5)
    # an array counts its elements: nValues = 1 + 3 for x and v
    assert slave.getFloat64([vr["x"], vr["v"]], nValues=4) == [2.0, 2.0, 4.0, 6.0]
    with pytest.raises(FMICallException, match="status 3"):   # nValues defaults to len(vr)
        slave.getFloat64([vr["v"]])
    state = slave.getFMUState()
    data = slave.serializeFMUState(state)
    slave.setBoolean([vr["enable"]], [False])
    slave.doStep(0.5, 0.5)
    after = (slave.getFloat64([vr["x"]]), slave.getInt32([vr["count"]]),
             slave.getUInt64([vr["ticks"]]), slave.getBoolean([vr["enable"]]))
    assert after == ([2.0], [4], [4 * TICK], [False])
    slave.setFMUState(state)
    assert slave.getFloat64([vr["x"]]) == [2.0] and slave.getInt32([vr["count"]]) == [2]
    slave.doStep(0.5, 0.5)
    restored = slave.deserializeFMUState(data)
    slave.setFMUState(restored)
    assert slave.getFloat64([vr["time"], vr["x"]]) == [0.5, 2.0]
    assert slave.getFloat32([vr["y"]]) == [1.0] and slave.getBoolean([vr["enable"]]) == [True]
    slave.freeFMUState(state)
    slave.freeFMUState(restored)
    slave.terminate()
    slave.freeInstance()


def test_fmi3_wrong_token_fails_to_instantiate(fmus):
    md, slave = loaded(fmus["Types3"], FMU3Slave)
    slave.guid = "{00000000-0000-0000-0000-000000000000}"
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate()


# -- FMI 2.0 Model Exchange -----------------------------------------------------------------

K, U, LEVEL, X_RESET, PERIOD = 2.0, 0.1, 0.5, 1.0, 0.25
# x(t) = U/K + (X_RESET - U/K) exp(-K (t - t_n)) after each reset at t_n = n * CYCLE
CYCLE = math.log((X_RESET - U / K) / (LEVEL - U / K)) / K


def decay(t):
    """(x, resets) of Decay at times t, x(0) = X_RESET, between events."""
    n = np.floor(t / CYCLE)
    return U / K + (X_RESET - U / K) * np.exp(-K * (t - n * CYCLE)), n


def test_me_decay_in_simulate_fmu_is_the_analytic_solution(fmus):
    start = {"k": K, "u": U}
    grid = fmpy.simulate_fmu(str(fmus["Decay"]), stop_time=3.0, output_interval=0.05,
                             relative_tolerance=1e-10, start_values=start,
                             record_events=False, output=["x", "sample", "resets"])
    t = grid["time"]
    assert len(t) == 61 and np.allclose(t, 0.05 * np.arange(61))
    x, n = decay(t)
    # CVode's global error is some 10-100 times its tolerance (rtol 1e-10, atol 1e-10 x
    # the nominal 1), plus the event times' error times |x'| <= 1: measured 8.2e-9
    assert np.abs(grid["x"] - x).max() < 3e-8
    assert grid["resets"].tolist() == n.astype(int).tolist()
    sampled = np.floor(t / PERIOD + 1e-9) * PERIOD      # the time event's x, held
    assert np.abs(grid["sample"] - decay(sampled)[0]).max() < 3e-8
    # with the events: a row before and after each, at the event time
    events = fmpy.simulate_fmu(str(fmus["Decay"]), stop_time=3.0, output_interval=0.05,
                               relative_tolerance=1e-10, start_values=start,
                               output=["x", "resets"])
    jumps = np.flatnonzero(np.diff(events["resets"]))
    assert len(jumps) == int(3.0 / CYCLE) == 8
    t_event = events["time"][jumps + 1]
    assert np.array_equal(events["time"][jumps], t_event)
    assert np.abs(t_event - CYCLE * np.arange(1, 9)).max() < 2e-8   # measured 4.2e-9
    assert np.abs(events["x"][jumps] - LEVEL).max() < 1e-12     # the root: 2e-14
    assert events["x"][jumps + 1].tolist() == [X_RESET] * 8


def test_me_decay_by_hand_with_cvode_and_euler(fmus):
    """Stepped as a master steps it (fmu_kit.step_model_exchange): u = 0 until t = 1, then U,
    set at the communication points; level 0.1 and a long period: no event."""
    def error(**solver):
        rows = step_model_exchange(fmus["Decay"], 3.0, 0.1, start={"level": 0.1, "period": 100.0},
                                   inputs=lambda t: {"u": 0.0 if t < 1.0 - 1e-9 else U},
                                   outputs=["x"], **solver)
        t = rows[:, 0]
        exact = np.where(t < 1.0, np.exp(-t), U + (math.exp(-1.0) - U) * np.exp(-(t - 1.0)))
        return np.abs(rows[:, 1] - exact).max()

    assert error() < 2e-8                                  # CVode: measured 2.3e-9
    euler10, euler100 = error(solver="euler", substeps=10), error(solver="euler", substeps=100)
    assert 1e-3 < euler10 < 3e-3 and 9 < euler10 / euler100 < 11   # first order: 1.8e-3


def test_me_decay_by_hand_with_its_events(fmus):
    rows = step_model_exchange(fmus["Decay"], 3.0, 0.05, start={"k": K},
                               inputs=lambda t: {"u": U}, outputs=["x", "sample", "resets"])
    t = rows[:, 0]
    x, n = decay(t)
    assert np.abs(rows[:, 1] - x).max() < 3e-8                # measured 1.9e-9
    assert rows[:, 3].tolist() == n.tolist()
    sampled = np.floor(t / PERIOD + 1e-9) * PERIOD
    assert np.abs(rows[:, 2] - decay(sampled)[0]).max() < 3e-8


def test_me_refusals(fmus):
    md, model = loaded(fmus["Decay"], FMU2Model)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    model.instantiate()
    with pytest.raises(FMICallException, match="status 3"):
        model.setReal([vr["u"]], [math.inf])
    with pytest.raises(FMICallException, match="status 3"):   # calculated
        model.setReal([vr["der(x)"]], [1.0])
    model.setReal([vr["k"]], [-1.0])
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    with pytest.raises(FMICallException, match="status 3"):   # k must be >= 0
        model.exitInitializationMode()
    model.freeInstance()
