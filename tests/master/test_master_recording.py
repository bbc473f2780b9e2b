"""Recording (globs, every N, CSV and Parquet, streaming, atomic), events, real-time pacing."""
import time
import tracemalloc

import mastertest_kit as kit
import pyarrow.parquet as pq
import pytest

from master import MasterError, simulate
from master.output.recorder import Recorder
from master.run.wiring import Column


def system(fmus, tmp_path, stop="1.0"):
    comps = [kit.component("Src", "source", inline=[("c", "Real", "2.0")]),
             kit.component("I", "integrator"), kit.component("G", "gain")]
    return kit.system_folder(tmp_path / "sys", fmus, kit.ssd(comps, [kit.connection("Src.y", "I.u")], stop=stop))


def test_globs_select_connectors_and_other_variables(fmus, tmp_path):
    r = simulate(system(fmus, tmp_path), tmp_path / "out", record=["I.*", "Src.c"], warn=lambda w: None)
    assert r.columns == ["time", "Src.c", "I.u", "I.x", "I.x0", "I.fail_at", "I.discard_at"]
    header, rows = kit.read_csv(r.results_path)
    assert header == r.columns and rows[-1][1:4] == ["2.0", "2.0", "2.0"]


def test_glob_matching_nothing_is_an_error(fmus, tmp_path):
    with pytest.raises(MasterError, match=r"^--record 'Vehicle\.\*': matches no variable"):
        simulate(system(fmus, tmp_path), tmp_path / "out", record=["Vehicle.*"], warn=lambda w: None)


def test_record_every_n_steps_keeps_the_last_row(fmus, tmp_path):
    r = simulate(system(fmus, tmp_path), tmp_path / "out", record_every=3, warn=lambda w: None)
    times = kit.column(r.results_path, "time")
    assert times == [0.0, 0.3, 0.6, 0.9, 1.0]
    assert r.rows == 5


def test_parquet_has_the_same_values_as_csv(fmus, tmp_path):
    a = simulate(system(fmus, tmp_path), tmp_path / "a", warn=lambda w: None)
    b = simulate(system(fmus, tmp_path), tmp_path / "b", results_format="parquet", warn=lambda w: None)
    assert b.results_path.name == "results.parquet"
    table = pq.read_table(b.results_path)
    assert table.column_names == a.columns
    assert str(table.schema.field("Src.n").type) == "int64" and str(table.schema.field("Src.flag").type) == "bool"
    for name in ("time", "I.x", "Src.n"):
        assert table.column(name).to_pylist() == kit.column(a.results_path, name)
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["results.parquet"]


def test_a_new_run_removes_older_results_of_either_format(fmus, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("results.csv", "results.incomplete.csv", "results.parquet"):
        (out / name).write_text("old")
    simulate(system(fmus, tmp_path), out, results_format="parquet", warn=lambda w: None)
    assert sorted(p.name for p in out.iterdir()) == ["results.parquet"]


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_recorder_memory_does_not_grow_with_run_length(tmp_path, fmt):
    columns = tuple(Column(f"c{i}", i, "Real") for i in range(20))
    values = [float(i) for i in range(20)]

    def peak(rows):
        tracemalloc.start()
        rec = Recorder(tmp_path / f"{fmt}{rows}", columns, fmt, rows_per_group=1000)
        for k in range(rows):
            rec.observe(k * 0.1, values)
        rec.commit()
        _, top = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return top

    short, long = peak(2000), peak(20000)
    assert long < 1.5 * short + 200_000, (short, long)


def test_events_set_tunable_parameters_and_unconnected_inputs(fmus, tmp_path):
    events = tmp_path / "events.toml"
    events.write_text('[[event]]\ntime = 0.3\nset = { "Src.c" = 5.0, "G.u" = 1.5 }\n'
                      '[[event]]\ntime = 0.0\nset = { "G.k" = 10 }\n')
    r = simulate(system(fmus, tmp_path), tmp_path / "out", events=events, warn=lambda w: None)
    y, gy = kit.column(r.results_path, "Src.y"), kit.column(r.results_path, "G.y")
    # G.y = k u is computed on read: the row of t=0.3 already shows the new u (and k = 10 from 0)
    assert gy[:3] == [0.0] * 3 and gy[3:] == [15.0] * 8
    # Src computes y in its steps: the step from 0.3 makes it 5, and I integrates it from 0.4
    assert y[:4] == [2.0] * 4 and y[4:] == [5.0] * 7
    x = kit.column(r.results_path, "I.x")
    assert x[4] - x[3] == pytest.approx(0.2) and x[5] - x[4] == pytest.approx(0.5)
    csv_events = tmp_path / "events.csv"
    csv_events.write_text("time,variable,value\n0.3,Src.c,5.0\n0.3,G.u,1.5\n0,G.k,10\n")
    again = simulate(system(fmus, tmp_path), tmp_path / "out2", events=csv_events, warn=lambda w: None)
    assert again.results_path.read_bytes() == r.results_path.read_bytes()
    # a spreadsheet's "CSV UTF-8" export starts with a byte-order mark
    csv_events.write_text("\ufefftime,variable,value\r\n0.3,Src.c,5.0\r\n0.3,G.u,1.5\r\n0,G.k,10\r\n",
                          encoding="utf-8", newline="")
    bom = simulate(system(fmus, tmp_path), tmp_path / "out3", events=csv_events, warn=lambda w: None)
    assert bom.results_path.read_bytes() == r.results_path.read_bytes()


@pytest.mark.parametrize("text, match", [
    ('[[event]]\ntime = 0.3\nset = { "I.x0" = 1 }\n', r"events\.toml: event 1: 'I\.x0': is not tunable \(variability 'fixed'\)"),
    ('[[event]]\ntime = 0.3\nset = { "I.u" = 1 }\n', r"'I\.u': is a connected input"),
    ('[[event]]\ntime = 0.3\nset = { "I.x" = 1 }\n', r"'I\.x': causality 'output': only tunable parameters"),
    ('[[event]]\ntime = 0.35\nset = { "Src.c" = 1 }\n', r"event 1: time 0\.35 is not a communication point"),
    ('[[event]]\ntime = 1.0\nset = { "Src.c" = 1 }\n', r"event 1: time 1\.0 is outside the run \[0\.0, 1\.0\)"),
    ('[[event]]\ntime = 0.3\nset = { "Src.c" = "x" }\n', r"'Src\.c': 'x' is not a Real number"),
    ('[[event]]\ntime = 0.3\nset = { "Nope.c" = 1 }\n', r"'Nope\.c': no component 'Nope'"),
    ('[[event]]\ntime = 0.3\n', r"event 1: expected the keys time and set"),
    ('[[event]\n', r"events\.toml: not valid TOML"),
])
def test_bad_events(fmus, tmp_path, text, match):
    events = tmp_path / "events.toml"
    events.write_text(text)
    with pytest.raises(MasterError, match=match):
        simulate(system(fmus, tmp_path), tmp_path / "out", events=events, warn=lambda w: None)
    assert not (tmp_path / "out").exists()


def test_real_time_paces_the_run(fmus, tmp_path):
    began = time.perf_counter()
    r = simulate(system(fmus, tmp_path, stop="0.5"), tmp_path / "out", real_time=2.0, warn=lambda w: None)
    assert time.perf_counter() - began >= 0.25 and r.wall_time_s >= 0.25
    with pytest.raises(MasterError, match=r"--real-time factor must be a finite number > 0 \(got -1\)"):
        simulate(system(fmus, tmp_path), tmp_path / "out", real_time=-1)


def test_a_csv_run_imports_no_pandas(fmus, tmp_path):
    """Writing results.csv (Reals, Integers, Booleans, Strings) needs pyarrow, not pandas,
    which pyarrow would import (0.4 s of every run's start-up) on its first ``pa.array``."""
    import subprocess
    import sys

    folder = system(fmus, tmp_path)
    code = ("import sys; from master import simulate; "
            f"simulate({str(folder)!r}, {str(tmp_path / 'out')!r}, record=['*']); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('pandas', 'pyarrow')))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    imported = eval(proc.stdout.strip().splitlines()[-1])
    assert "pyarrow" in imported and "pandas" not in imported
    header, rows = kit.read_csv(tmp_path / "out" / "results.csv")
    assert len(rows) == 11 and {"Src.n", "Src.flag", "Src.label"} <= set(header)
