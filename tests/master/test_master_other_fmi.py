"""FMI 1.0 and FMI 3.0 co-simulation FMUs in the master (issue 15), checked against their
analytic solutions: Types3 (FMI 3.0: Float64, Float32, Int32, UInt64, Boolean, a
Float64[3] array, FMU state) and Ramp1 (FMI 1.0), built by ``fmu_kit``, in SSP systems
of their own, beside each other and beside FMI 2.0 FMUs, under Jacobi and Gauss-Seidel.

With the inputs held over each step of h: Types3 integrates x' = k * enable + u exactly,
Ramp1 x' = k + u. A (Types3, k = 2, x0 = 1, u = 0): x_A(t) = 1 + 2 t, v = (x, 2x, 3x),
y = float32(0.5 x), count = n, ticks = n (2^32 + 1). B (Types3, enable false, x0 = 0.5)
is fed u = x_A, increment = count_A, gain = v_A[3]: under Jacobi (inputs of t_k)
x_B(t_n) = 0.5 + sum_k h x_A(t_k) = 0.5 + t_n + t_n (t_n - h), count_B = n (n - 1) / 2;
under Gauss-Seidel (A steps first, inputs of t_k+1) x_B = 0.5 + t_n + t_n (t_n + h),
count_B = n (n + 1) / 2.
"""
from __future__ import annotations

import shutil

import numpy as np
import pytest

import fmu_kit
import master
from master.errors import MasterError
from master.session import Session
from mastertest_kit import component, connection, read_csv, ssd

H, STOP = 0.1, 1.0
N = np.arange(11)
T = N * H

A = [("x", "output", "Real"), ("count", "output", "Integer"), ("v[1]", "output", "Real"),
     ("v[2]", "output", "Real"), ("v[3]", "output", "Real"), ("y", "output", "Real"),
     ("ticks", "output", "Integer")]
B = [("u", "input", "Real"), ("increment", "input", "Integer"), ("gain", "input", "Real"),
     ("x", "output", "Real"), ("count", "output", "Integer"), ("y", "output", "Real")]
R = [("u", "input", "Real"), ("x", "output", "Real"), ("steps", "output", "Integer"),
     ("positive", "output", "Boolean")]


def conn(start: str, end: str, suppress: bool = False) -> str:
    return connection(start, end, suppress=suppress)


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("other_fmi_fmus")
    return {"Types3": fmu_kit.build_types3(folder), "Ramp1": fmu_kit.build_ramp1(folder),
            "Ramp1_x_start": fmu_kit.build_ramp1(folder, "x_start")}


def folder_with(tmp_path, kit, components, connections, name="sys"):
    folder = tmp_path / name
    folder.mkdir()
    for fmu in kit.values():
        shutil.copy(fmu, folder)
    (folder / "SystemStructure.ssd").write_text(
        ssd(components, connections, stop=str(STOP), step=str(H)))
    return folder / "SystemStructure.ssd"


@pytest.fixture
def types3_system(tmp_path, kit):
    return folder_with(tmp_path, kit, [
        component("A", "", "Types3.fmu", connectors=A),
        component("B", "", "Types3.fmu", connectors=B,
                  inline=[("enable", "Boolean", "false"), ("x0", "Real", "0.5")])],
        [conn("A.x", "B.u", suppress=True), conn("A.count", "B.increment"),
         conn("A.v[3]", "B.gain")])


def check_types3(data, algorithm):
    xa = 1 + 2 * T
    np.testing.assert_allclose(data["A.x"], xa, rtol=1e-15, atol=1e-15)
    for i in (1, 2, 3):  # one column per array element
        np.testing.assert_allclose(data[f"A.v[{i}]"], i * xa, rtol=1e-15)
    np.testing.assert_array_equal(data["A.y"], np.float32(0.5) * xa.astype(np.float32))
    assert data["A.count"].tolist() == N.tolist()
    assert [int(v) for v in data["A.ticks"]] == [n * (2 ** 32 + 1) for n in N]  # UInt64
    lead = -H if algorithm == "jacobi" else H
    np.testing.assert_allclose(data["B.x"], 0.5 + T + T * (T + lead), rtol=1e-14)
    count = N * (N - 1) // 2 if algorithm == "jacobi" else N * (N + 1) // 2
    assert data["B.count"].tolist() == count.tolist()
    # y = gain x in single precision (gain: Float64 -> Float32), read before the new gain
    # is set under Jacobi (gain = 3 x_A(t_n-1)), after it under Gauss-Seidel (3 x_A(t_n))
    gain = np.float32(3 * (np.concatenate([[xa[0]], xa[:-1]]) if algorithm == "jacobi" else xa))
    np.testing.assert_array_equal(data["B.y"], gain * data["B.x"].astype(np.float32))


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi3_types_arrays_and_algorithms_against_analytic(types3_system, algorithm):
    result = master.simulate(types3_system, algorithm=algorithm)
    check_types3(result.data, algorithm)


def test_fmi3_rollback_saves_state_and_keeps_the_result(types3_system):
    plain = master.simulate(types3_system).data
    saved = master.simulate(types3_system, rollback=True).data   # FMU state every step
    for name in plain:
        np.testing.assert_array_equal(saved[name], plain[name], err_msg=name)


def test_fmi3_step_multiples(types3_system):
    # B steps every 2 macro steps over 2h, from the inputs of that moment
    data = master.simulate(types3_system, step_multiples={"B": 2}).data
    even = T[::2]
    expected = 0.5 + np.concatenate([[0.0], np.cumsum(2 * H * (1 + 2 * even[:-1]))])
    np.testing.assert_allclose(data["B.x"][::2], expected, rtol=1e-14)
    np.testing.assert_allclose(data["B.x"][1::2], expected[:-1], rtol=1e-14)  # held


def test_fmi3_results_file_names_array_elements(types3_system, tmp_path):
    out = tmp_path / "out"
    master.simulate(types3_system, out)
    header, rows = read_csv(out / "results.csv")
    assert header[:8] == ["time", "A.x", "A.count", "A.v[1]", "A.v[2]", "A.v[3]", "A.y",
                          "A.ticks"]
    assert rows[-1][header.index("A.ticks")] == str(10 * (2 ** 32 + 1))


def test_fmi3_uint64_above_the_int64_range_is_recorded_unsigned(types3_system, tmp_path):
    # ticks = n * tick passes 2^63 at n = 6 and ends at 2^64 - 6: its 64 bits, unsigned, in
    # CSV text, Parquet (uint64) and a session's columns (uint64), also from a worker
    tick = (2 ** 64 - 1) // 10
    want = [n * tick for n in range(11)]
    options = {"parameters": {"A.tick": str(tick)}, "warn": lambda w: None}
    for parallel in ((), ["A"]):
        run = master.simulate(types3_system, tmp_path / f"csv{len(parallel)}", parallel=parallel,
                              **options)
        header, rows = read_csv(run.results_path)
        assert [int(r[header.index("A.ticks")]) for r in rows] == want, parallel
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pq.read_table(master.simulate(types3_system, tmp_path / "parquet",
                                          results_format="parquet", **options).results_path)
    assert table.schema.field("A.ticks").type == pa.uint64()
    assert table.column("A.ticks").to_pylist() == want
    with Session(types3_system) as session:
        ticks = session.run(parameters={"A.tick": str(tick)}).columns["A.ticks"]
    assert ticks.dtype == np.uint64 and ticks.tolist() == want


def test_fmi3_in_a_session_runs_twice_alike(types3_system):
    with Session(types3_system) as session:
        first, second = session.run(), session.run()
    for name in first.columns:
        np.testing.assert_array_equal(first.columns[name], second.columns[name], err_msg=name)
    check_types3(first.columns, "jacobi")


def test_fmi3_events_change_an_input_and_an_array_element_reads_after(types3_system, tmp_path):
    # A.u (unconnected) = 1 from t = 0.5 and A.enable false from then: x_A' = 2 then 1
    events = tmp_path / "events.toml"
    events.write_text('[[event]]\ntime = 0.5\nset = { "A.u" = 1.0, "A.enable" = false }\n')
    data = master.simulate(types3_system, events=events, warn=lambda w: None).data
    expected = np.where(T <= 0.5, 1 + 2 * T, 2.0 + (T - 0.5))
    np.testing.assert_allclose(data["A.x"], expected, rtol=1e-14)
    np.testing.assert_allclose(data["A.v[2]"], 2 * expected, rtol=1e-14)


def same_in_a_worker(path, names, **options):
    """The run with ``names`` in worker processes of their own equals the serial run."""
    serial = master.simulate(path, parallel=(), warn=lambda w: None, **options)
    remote = master.simulate(path, parallel=names, warn=lambda w: None, **options)
    assert remote.parallel == names and serial.parallel == []
    for name, values in serial.data.items():
        np.testing.assert_array_equal(remote.data[name], values, err_msg=name)
    return remote


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi3_in_a_worker_process_as_in_the_master(types3_system, algorithm):
    remote = same_in_a_worker(types3_system, ["B"], algorithm=algorithm)
    check_types3(remote.data, algorithm)


def test_fmi3_every_type_in_a_worker_process_as_in_the_master(all_types_system):
    # B's Integers through the worker's 64-bit shared buffers, its Strings and Binaries
    # by requests
    remote = same_in_a_worker(all_types_system, ["B"])
    assert list(remote.data["B.blob_out"]) == ["ca00feed"] * 11


# -- FMI 1.0 ------------------------------------------------------------------------------

@pytest.fixture
def ramp_system(tmp_path, kit):
    # R1 (k = 0.5, x0 = 1): x = 1 + 0.5 t; R2 (k = 1, x0 = 0) fed u = x_R1; T3 (Types3,
    # k = 0, enable true) fed u = x_R1 too: FMI 1.0 -> FMI 1.0 and FMI 1.0 -> FMI 3.0
    return folder_with(tmp_path, kit, [
        component("R1", "", "Ramp1.fmu", connectors=R[1:]),
        component("R2", "", "Ramp1.fmu", connectors=R, inline=[("k", "Real", "1"),
                                                               ("x0", "Real", "0")]),
        component("T3", "", "Types3.fmu", connectors=[("u", "input", "Real"),
                                                       ("x", "output", "Real")],
                  inline=[("k", "Real", "0"), ("x0", "Real", "0")])],
        [conn("R1.x", "R2.u"), conn("R1.x", "T3.u", suppress=True)], name="ramps")


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi1_ramps_against_analytic(ramp_system, algorithm):
    data = master.simulate(ramp_system, algorithm=algorithm).data
    x1 = 1 + 0.5 * T
    np.testing.assert_allclose(data["R1.x"], x1, rtol=1e-15)
    assert data["R1.steps"].tolist() == N.tolist()
    assert data["R1.positive"].tolist() == [True] * len(N)
    # sum over the steps of h (u held): sum_k h (1 + 0.5 t_k') with t_k' = t_k (Jacobi) or
    # t_k+1 (Gauss-Seidel): T + 0.25 T (T -+ h)
    lead = -H if algorithm == "jacobi" else H
    integral = T + 0.25 * T * (T + lead)
    np.testing.assert_allclose(data["R2.x"], T + integral, rtol=1e-14)   # k t + integral
    np.testing.assert_allclose(data["T3.x"], integral, rtol=1e-14, atol=1e-15)


def test_fmi1_in_a_session_runs_twice_alike(ramp_system):
    with Session(ramp_system) as session:   # fmiResetSlave between the runs
        first, second = session.run(), session.run()
    for name in first.columns:
        np.testing.assert_array_equal(first.columns[name], second.columns[name], err_msg=name)
    np.testing.assert_allclose(first.columns["R1.x"], 1 + 0.5 * T, rtol=1e-15)


def test_fmi1_in_a_worker_process_as_in_the_master(ramp_system):
    same_in_a_worker(ramp_system, ["R2"])


def test_fmi1_rollback_asked_for_runs_without_fmu_state(ramp_system):
    # no FMU state in FMI 1.0: rollback is off for the system, the run itself goes on
    data = master.simulate(ramp_system, rollback=True).data
    np.testing.assert_allclose(data["R1.x"], 1 + 0.5 * T, rtol=1e-15)


def test_fmi1_a_variable_with_a_start_value_is_set_before_initialization(tmp_path, kit):
    """FMI 1.0 lets a master set any variable with a start value before fmiInitializeSlave
    (as Vico's BouncingBall SSP binds the ball's output h, start="1" fixed="true"):
    Ramp1_x_start's output x (start="1" fixed="true") bound to 5, or set by --param, starts
    there; the plain Ramp1's x has no start value and is refused, as an FMI 2.0 output is."""
    bound = folder_with(tmp_path, kit, [component("R", "", "Ramp1_x_start.fmu", connectors=R[1:],
                                                  inline=[("x", "Real", "5")])], [], name="bound")
    np.testing.assert_allclose(master.simulate(bound).data["R.x"], 5 + 0.5 * T, rtol=1e-15)
    data = master.simulate(bound, parameters={"R.x": "3"}).data
    np.testing.assert_allclose(data["R.x"], 3 + 0.5 * T, rtol=1e-15)
    plain = folder_with(tmp_path, kit, [component("R", "", "Ramp1.fmu", connectors=R[1:],
                                                  inline=[("x", "Real", "5")])], [], name="plain")
    with pytest.raises(MasterError, match=r"component 'R': parameter 'x': cannot be set \(an "
                                          r"FMI 1.0 output variable without a start value\)"):
        master.simulate(plain)


def test_fmi1_beside_fmi2(tmp_path, kit, fmus):
    # an FMI 2.0 co-simulation integrator (x' = u) fed by the FMI 1.0 ramp
    ssd_path = folder_with(tmp_path, kit, [
        component("R1", "", "Ramp1.fmu", connectors=R[1:]),
        component("I", "integrator")], [conn("R1.x", "I.u", suppress=True)], name="mixed")
    shutil.copy(fmus["integrator"], ssd_path.parent / "integrator.fmu")
    data = master.simulate(ssd_path).data
    np.testing.assert_allclose(data["I.u"], 1 + 0.5 * T, rtol=1e-15)
    assert data["I.x"][-1] == pytest.approx(np.sum(H * (1 + 0.5 * T[:-1])), rel=1e-12)


def test_fmi3_state_restored_by_a_rollback(tmp_path, kit, fmus):
    # the FMI 2.0 stepper discards steps longer than 0.03 s: every macro step of 0.1 s is
    # restored (Types3's FMU state too) and redone in 4 sub-steps; Types3's count
    # (one per step taken) is then 4 n, its x still exact
    path = folder_with(tmp_path, kit, [
        component("A", "", "Types3.fmu", connectors=A[:2]),
        component("S", "stepper", inline=[("max_step", "Real", "0.03"), ("u", "Real", "1.0")])],
        [], name="rollback")
    shutil.copy(fmus["stepper"], path.parent / "stepper.fmu")
    result = master.simulate(path, rollback=True, warn=lambda w: None)
    assert result.retried_steps == 10
    assert result.data["A.count"].tolist() == (4 * N).tolist()
    np.testing.assert_allclose(result.data["A.x"], 1 + 2 * T, rtol=1e-15)


# Every FMI 3.0 type through connections: A's outputs (Types3 defaults) feed B's inputs.
# Types3 computes, at each step end from the inputs held over the step, each integer
# output = input + count in the output's own width (count: the steps taken, increment 1),
# mode_out = the next item of Mode (off 1 -> slow 2 -> fast 5 -> off), greeting =
# "hello, " + label + "#" + count, blob_out = blob reversed; before the first step with
# count 0. B's inputs of row n are A's outputs of row a(n): n - 1 under Jacobi (0 at n = 0),
# n under Gauss-Seidel (A steps first).
WIDTHS = {"i8": (8, True, 120), "u8": (8, False, 250), "i16": (16, True, 32760),
          "u16": (16, False, 65530), "u32": (32, False, 4294967290),
          "i64": (64, True, 2 ** 53 + 1), "pair[1]": (32, True, 2 ** 31 - 1)}
INTEGERS = {"i8": "i8_out", "u8": "u8_out", "i16": "i16_out", "u16": "u16_out",
            "u32": "u32_out", "i64": "i64_out", "pair[1]": "pair_out[1]"}


def wrapped(value: int, bits: int, signed: bool) -> int:
    value %= 2 ** bits
    return value - 2 ** bits if signed and value >= 2 ** (bits - 1) else value


@pytest.fixture
def all_types_system(tmp_path, kit):
    outputs = [(o, "output", "Integer") for o in INTEGERS.values()] + [
        ("mode_out", "output", 'Enumeration name="Mode"'), ("greeting", "output", "String"),
        ("blob_out", "output", "Binary"), ("count", "output", "Integer")]
    inputs = [(i, "input", "Integer") for i in INTEGERS] + [
        ("mode", "input", 'Enumeration name="Mode"'), ("label", "input", "String"),
        ("blob", "input", "Binary")]
    links = [conn(f"A.{o}", f"B.{i}") for i, o in INTEGERS.items()] + [
        conn("A.mode_out", "B.mode"), conn("A.greeting", "B.label"), conn("A.blob_out", "B.blob")]
    enumerations = ('<ssd:Enumerations><ssc:Enumeration name="Mode"><ssc:Item name="off" '
                    'value="1"/><ssc:Item name="slow" value="2"/><ssc:Item name="fast" '
                    'value="5"/></ssc:Enumeration></ssd:Enumerations>')
    path = folder_with(tmp_path, kit, [
        component("A", "", "Types3.fmu", connectors=outputs),
        component("B", "", "Types3.fmu", connectors=outputs + inputs)], links, name="types")
    path.write_text(path.read_text().replace("</ssd:System>", "</ssd:System>" + enumerations))
    return path


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi3_every_type_through_connections_and_into_csv_and_parquet(all_types_system,
                                                                      tmp_path, algorithm):
    csv_run = master.simulate(all_types_system, tmp_path / "csv", algorithm=algorithm)
    header, rows = read_csv(csv_run.results_path)
    cells = {name: [row[j] for row in rows] for j, name in enumerate(header)}
    parquet_run = master.simulate(all_types_system, tmp_path / "parquet", algorithm=algorithm,
                                  results_format="parquet")
    import pyarrow.parquet as pq
    table = pq.read_table(parquet_run.results_path).to_pydict()
    a = [max(n - 1, 0) if algorithm == "jacobi" else n for n in range(11)]
    for name, (bits, signed, start) in WIDTHS.items():
        want_a = [wrapped(start + n, bits, signed) for n in range(11)]
        want_b = [wrapped(start + a[n] + n, bits, signed) for n in range(11)]
        for column, want in ((f"A.{INTEGERS[name]}", want_a), (f"B.{INTEGERS[name]}", want_b)):
            assert [int(c) for c in cells[column]] == want, column      # CSV: exact text
            assert table[column] == want, column                          # Parquet int64
    assert cells["A.i8_out"][8] == "-128" and cells["A.i64_out"][0] == str(2 ** 53 + 1)
    assert cells["A.mode_out"] == ["5"] * 11 and cells["B.mode_out"] == ["1"] * 11
    assert cells["A.greeting"] == [f"hello, world#{n}" for n in range(11)]
    assert cells["B.greeting"] == [f"hello, hello, world#{a[n]}#{n}" for n in range(11)]
    assert table["B.greeting"] == cells["B.greeting"]
    # Binary as hexadecimal text, its NUL byte kept: blob ca00feed reversed, twice
    assert cells["A.blob_out"] == ["edfe00ca"] * 11 and cells["B.blob_out"] == ["ca00feed"] * 11
    assert table["B.blob_out"] == cells["B.blob_out"]
    data = master.simulate(all_types_system, algorithm=algorithm).data  # no output folder
    assert list(data["B.blob_out"]) == cells["B.blob_out"] and data["A.i16_out"][1] == 32761


def test_fmi3_binary_through_a_signal_dictionary(tmp_path, kit):
    # A.blob_out -> W.blob (a reference of the Binary entry bus.blob) -> R.blob -> B.blob:
    # as a direct connection, the NUL byte kept (ca00feed reversed, twice)
    references = "".join(
        f'<ssd:SignalDictionaryReference name="{name}" dictionary="bus"><ssd:Connectors>'
        f'<ssd:Connector name="blob" kind="{kind}"><ssc:Binary/></ssd:Connector>'
        "</ssd:Connectors></ssd:SignalDictionaryReference>"
        for name, kind in (("W", "input"), ("R", "output")))
    path = folder_with(tmp_path, kit, [
        component("A", "", "Types3.fmu", connectors=[("blob_out", "output", "Binary")]),
        component("B", "", "Types3.fmu", connectors=[("blob", "input", "Binary"),
                                                     ("blob_out", "output", "Binary")]),
        references], [conn("A.blob_out", "W.blob"), conn("R.blob", "B.blob")], name="bus")
    dictionary = ('<ssd:SignalDictionaries><ssd:SignalDictionary name="bus"><ssb:SignalDictionary '
                  'xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary" '
                  'version="1.0"><ssb:DictionaryEntry name="blob"><ssc:Binary/>'
                  "</ssb:DictionaryEntry></ssb:SignalDictionary></ssd:SignalDictionary>"
                  "</ssd:SignalDictionaries>")
    path.write_text(path.read_text().replace("\n</ssd:System>", dictionary + "\n</ssd:System>"))
    data = master.simulate(path, warn=lambda w: None).data
    assert list(data["A.blob_out"]) == ["edfe00ca"] * 11
    assert list(data["B.blob_out"]) == ["ca00feed"] * 11


def test_fmi3_binary_connected_to_a_string_is_refused(tmp_path, kit):
    path = folder_with(tmp_path, kit, [
        component("A", "", "Types3.fmu", connectors=[("blob_out", "output", "Binary")]),
        component("B", "", "Types3.fmu", connectors=[("label", "input", "String")])],
        [conn("A.blob_out", "B.label")], name="mismatch")
    with pytest.raises(MasterError, match="Binary.*String|String.*Binary"):
        master.simulate(path)
