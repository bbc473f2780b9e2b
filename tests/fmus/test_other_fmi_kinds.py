"""FMUs of the other FMI versions and interfaces (issue 15), hand-written in C from the
standards (tests/c_fmu/fmi1, fmi3, me; fmu_kit compiles them against fmpy's copies of the
standards' headers), each checked against its analytic solution, both when fmpy runs it
(``fmpy.simulate_fmu``) and when fmpy's classes are called one by one, as a master calls
them (``FMU1Slave``, ``FMU3Slave``, ``FMU2Model`` with fmpy's ``CVodeSolver`` and
``ForwardEuler``: ``fmu_kit.step_model_exchange``):

* Ramp1, FMI 1.0 co-simulation: x' = k + u, Real/Integer/Boolean outputs;
* Types3, FMI 3.0 co-simulation: Float64, Float32, Int32, UInt64, Boolean, a Float64[3],
  and an input and an output of every other type but Clock (Int8, UInt8, Int16, UInt16,
  UInt32, Int64, an Enumeration, String, Binary, an Int32[2]);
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
from fmpy.fmi3 import FMU3Slave, fmi3Binary, fmi3String, fmi3ValueReference

from shared import unzip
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
                   unzipDirectory=unzip(fmu), instanceName=name)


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


# The inputs of Types3 of the types besides its first ones, and their outputs
# (tests/c_fmu/fmi3/types3.c): x_out = x + count at the end of the step, in x's width
# (wrapping); mode_out the item after mode; greeting = "hello, " + label + "#" + count;
# blob_out = blob reversed; pair_out = pair + count, each element.
INTEGERS = {"i8": (8, True), "u8": (8, False), "i16": (16, True), "u16": (16, False),
            "u32": (32, False), "i64": (64, True)}     # name -> (bits, signed)
START = {"i8": 120, "u8": 250, "i16": 32760, "u16": 65530, "u32": 2 ** 32 - 6,
         "i64": 2 ** 53 + 1, "mode": 2, "label": "world", "blob": bytes.fromhex("ca00feed"),
         "pair": [2 ** 31 - 1, -7]}                    # modelDescription.xml's starts
OUTPUTS = [f"{name}_out" for name in (*INTEGERS, "mode", "blob", "pair")] + ["greeting"]
OFF, SLOW, FAST = 1, 2, 5                              # the items of Mode


def wrap(value: int, bits: int, signed: bool) -> int:
    """``value`` as an integer of ``bits`` bits (two's complement if ``signed``) holds it."""
    value %= 2 ** bits
    return value - 2 ** bits if signed and value >= 2 ** (bits - 1) else value


def computed(inputs: dict, count: int) -> dict:
    """The outputs Types3 computes of ``inputs`` (START's names) and ``count``."""
    out = {f"{name}_out": wrap(inputs[name] + count, bits, signed)
           for name, (bits, signed) in INTEGERS.items()}
    out["mode_out"] = {OFF: SLOW, SLOW: FAST, FAST: OFF}[inputs["mode"]]
    out["blob_out"] = inputs["blob"][::-1]
    out["pair_out"] = [wrap(p + count, 32, True) for p in inputs["pair"]]
    out["greeting"] = f"hello, {inputs['label']}#{count}"
    return out


def accessors(md, slave: FMU3Slave):
    """(get(name), put(name, value)) of the variables of ``md`` through the FMU3Slave
    getter and setter of each one's type (an Enumeration's: Int64); an array's value is a
    list."""
    var = {v.name: v for v in md.modelVariables}

    def call(prefix, name, *args):
        kind = "Int64" if var[name].type == "Enumeration" else var[name].type
        return getattr(slave, prefix + kind)([var[name].valueReference], *args)

    def get(name):
        shape = var[name].shape
        values = call("get", name, int(np.prod(shape)) if shape else 1)
        return values if shape else values[0]

    def put(name, value):
        call("set", name, value if var[name].shape else [value])

    return get, put


def set_all(put, values: dict):
    for name, value in values.items():
        put(name, value)


def get_all(get, names) -> dict:
    return {name: get(name) for name in names}


def test_fmi3_every_type_by_hand(fmus):
    md, slave = loaded(fmus["Types3"], FMU3Slave)
    get, put = accessors(md, slave)
    slave.instantiate()
    assert get_all(get, START) == START   # the 00 byte of blob too
    slave.enterInitializationMode(startTime=0.0)
    # the initial unknowns, of the inputs as they are and count 0
    assert get_all(get, OUTPUTS) == computed(START, 0)
    assert get("i64_out") == 2 ** 53 + 1 != int(float(2 ** 53 + 1))   # no double on the way
    slave.exitInitializationMode()
    inputs = {"i8": 125, "u8": 255, "i16": 32767, "u16": 65535, "u32": 2 ** 32 - 1,
              "i64": 2 ** 63 - 3, "mode": FAST, "label": "Zürich", "blob": b"\0\1\0\xff",
              "pair": [2 ** 31 - 1, -2 ** 31]}
    set_all(put, inputs)
    put("increment", 7)
    assert get("i8_out") == 120 and get("greeting") == "hello, world#0"   # until a step
    slave.doStep(0.0, 0.5)
    assert get_all(get, OUTPUTS) == computed(inputs, 7)
    assert (get("i8_out"), get("u8_out"), get("i16_out"), get("u16_out"), get("u32_out")) == \
        (-124, 6, -32762, 6, 6)                               # each wrapped in its width
    assert get("i64_out") == -2 ** 63 + 4 and get("pair_out") == [-2 ** 31 + 6, -2 ** 31 + 7]
    assert (get("mode_out"), get("greeting"), get("blob_out")) == \
        (OFF, "hello, Zürich#7", b"\xff\0\1\0")
    # count < 0 subtracts; an empty blob; the longest label (127 bytes)
    inputs.update(u8=5, i64=-2 ** 63 + 5, mode=OFF, label="é" * 63 + "!", blob=b"")
    set_all(put, inputs)
    put("increment", -20)
    slave.doStep(0.5, 0.5)
    assert get_all(get, OUTPUTS) == computed(inputs, -13)
    assert (get("u8_out"), get("i64_out"), get("mode_out")) == (248, 2 ** 63 - 8, SLOW)
    slave.terminate()
    slave.freeInstance()


def test_fmi3_strings_and_binaries_are_the_instances_memory(fmus):
    """A set String or Binary is copied (the caller's buffer may change after the call); a
    got one is the instance's memory, which stays as it is over other calls (FMI 3.0: valid
    until the next call at least)."""
    md, slave = loaded(fmus["Types3"], FMU3Slave)
    vr = {v.name: (fmi3ValueReference * 1)(v.valueReference) for v in md.modelVariables}
    slave.instantiate()
    text, data = ctypes.create_string_buffer(b"abc"), (ctypes.c_uint8 * 3)(1, 0, 2)
    slave.fmi3SetString(slave.component, vr["label"], 1,
                        (fmi3String * 1)(ctypes.cast(text, fmi3String)), 1)
    slave.fmi3SetBinary(slave.component, vr["blob"], 1, (ctypes.c_size_t * 1)(3),
                        (fmi3Binary * 1)(ctypes.cast(data, fmi3Binary)), 1)
    text.value, data[1] = b"xyz", 9
    greeting, size, blob = (ctypes.c_void_p * 1)(), (ctypes.c_size_t * 1)(), (fmi3Binary * 1)()
    slave.fmi3GetString(slave.component, vr["greeting"], 1,
                        ctypes.cast(greeting, ctypes.POINTER(fmi3String)), 1)
    slave.fmi3GetBinary(slave.component, vr["blob_out"], 1, size, blob, 1)
    assert slave.getString([vr["label"][0]]) == ["abc"]
    assert slave.getBinary([vr["blob"][0]]) == [b"\1\0\2"]
    assert slave.getInt8([vr["i8_out"][0]]) == [120]
    assert ctypes.string_at(greeting[0]) == b"hello, abc#0"
    assert ctypes.string_at(blob[0], size[0]) == b"\2\0\1"
    slave.freeInstance()


def test_fmi3_every_new_type_refuses_a_wrong_value_reference(fmus):
    md, slave = loaded(fmus["Types3"], FMU3Slave)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave.instantiate()
    # each type with the value reference of another type's input, an unknown one, x's
    value = {"Int8": 1, "UInt8": 1, "Int16": 1, "UInt16": 1, "UInt32": 1, "Int64": 1,
             "String": "a", "Binary": b"a"}
    names = ["i8", "u8", "i16", "u16", "u32", "i64", "label", "blob"]
    for kind, other in zip(value, names[1:] + names[:1]):
        for wrong in (vr[other], 99, vr["x"]):
            with pytest.raises(FMICallException, match="status 3"):
                getattr(slave, "get" + kind)([wrong])
            with pytest.raises(FMICallException, match="status 3"):
                getattr(slave, "set" + kind)([wrong], [value[kind]])
    refused = [("Int8", "i8_out", 1), ("Int64", "mode_out", OFF), ("Int64", "mode", 3),
               ("String", "greeting", "a"), ("String", "label", "a" * 128),
               ("String", "label", None), ("Binary", "blob", bytes(17)),
               ("Binary", "blob_out", b"a"), ("Int32", "pair_out", [1, 2])]
    for kind, name, wrong in refused:       # an output, no item of Mode, too long, NULL
        with pytest.raises(FMICallException, match="status 3"):
            getattr(slave, "set" + kind)([vr[name]], wrong if kind == "Int32" else [wrong])
    with pytest.raises(FMICallException, match="status 3"):   # nValues: 2 for pair
        slave.getInt32([vr["pair"]])
    assert slave.getInt64([vr["mode"]]) == [SLOW] and slave.getString([vr["label"]]) == ["world"]
    slave.freeInstance()


def test_fmi3_fmu_state_restores_every_type(fmus):
    md, slave = loaded(fmus["Types3"], FMU3Slave)
    get, put = accessors(md, slave)
    slave.instantiate()
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    first = {**START, "i64": 2 ** 62 + 1, "label": "first", "blob": b"\0a\0"}
    set_all(put, first)
    slave.doStep(0.0, 0.5)
    saved = get_all(get, [*START, *OUTPUTS])
    assert saved == {**first, **computed(first, 1)}
    state = slave.getFMUState()
    data = slave.serializeFMUState(state)
    later = {"i8": -1, "u8": 1, "i16": -1, "u16": 1, "u32": 1, "i64": -1, "mode": OFF,
             "label": "second, longer", "blob": b"\xff" * 16, "pair": [0, 0]}
    for again in range(2):
        set_all(put, later)
        slave.doStep(0.5, 0.5)
        assert get_all(get, OUTPUTS) == computed(later, 2)
        restored = state if again == 0 else slave.deserializeFMUState(data)
        slave.setFMUState(restored)         # the strings and bytes are copies in the state
        assert get_all(get, [*START, *OUTPUTS]) == saved
    slave.freeFMUState(state)
    slave.freeFMUState(restored)
    slave.terminate()
    slave.freeInstance()


def test_fmi3_every_type_in_simulate_fmu(fmus):
    # i16 steps from 100 to -100 at t = 0.45: fmpy steps to that time too (a communication
    # point of its own) and sets the inputs of t before the step from t; the outputs of row
    # n (count n) are of the inputs held over the step to it
    i16 = np.array([(0.0, 100), (0.45, 100), (0.45, -100), (1.0, -100)],
                   dtype=[("time", float), ("i16", np.int16)])
    start = {"i8": 127, "u8": 0, "u16": 0, "u32": 2 ** 32 - 1, "i64": 2 ** 63 - 1,
             "mode": FAST, "label": "sim", "blob": "00ff", "pair": "5 -2147483648"}
    result = fmpy.simulate_fmu(str(fmus["Types3"]), stop_time=1.0, output_interval=0.1,
                               start_values=start, input=i16, output=OUTPUTS)
    dtypes = {name: result.dtype[name] for name in result.dtype.names}
    assert dtypes == {"time": np.float64, "i8_out": np.int8, "u8_out": np.uint8,
                      "i16_out": np.int16, "u16_out": np.uint16, "u32_out": np.uint32,
                      "i64_out": np.int64, "mode_out": np.int64,
                      "pair_out": np.dtype((np.int32, (2,)))}   # no String, no Binary
    n = np.arange(12)
    assert np.allclose(result["time"], sorted([0.1 * i for i in range(11)] + [0.45]))
    held = [100 if i <= 5 else -100 for i in n]         # i16 over the step to row n
    assert result["i16_out"].tolist() == [h + i for h, i in zip(held, n)]
    inputs = {**START, **start, "blob": b"\0\xff", "pair": [5, -2 ** 31]}
    recorded = [name for name in dtypes if name not in ("time", "i16_out")]
    for i in n:
        expected = computed(inputs, int(i))
        assert {name: result[name][i].tolist() for name in recorded} == \
            {name: expected[name] for name in recorded}, i
    assert result["i8_out"][1] == -128 and result["i64_out"][1] == -2 ** 63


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
