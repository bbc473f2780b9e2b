"""The recorder on its own: values read back bit for bit (CSV and Parquet), the CSV text that
``repr`` and the ``csv`` module would write, blocks spanning several flushes, the incomplete and
discard paths."""
import csv
import errno
import io
import math
import os
import re
import stat
import struct
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from master import MasterError
from master.output.recorder import Recorder, _repr_texts
from master.run.wiring import Column

EDGES = [1e-07, 1e20, -0.0, 0.0, math.nan, -math.nan, math.inf, -math.inf, 3.0, -3.0, 5e-324,
         -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 1e15, 1e16, 1e-5, 1e-4,
         9.999999999999999e-05, 9999999999.999998, 1e10, 0.1, 0.30000000000000004, 123456789.0,
         2.0 ** 53, 4503599627370496.5, 1e22, 1e-300]


def reference_csv(columns, rows) -> bytes:
    """What the recorder wrote row by row before it wrote blocks: repr, ints, 1/0, csv quoting."""
    def cell(c, v):
        if c.type == "Real":
            return repr(v)
        if c.type == "Boolean":
            return "1" if v else "0"
        if c.type == "String":
            return v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)
        return str(v)

    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["time", *(c.name for c in columns)])
    for t, values in rows:
        w.writerow([repr(t), *(cell(c, values[c.slot]) for c in columns)])
    return out.getvalue().encode("utf-8")


def record(tmp_path, columns, rows, fmt, rows_per_group):
    rec = Recorder(tmp_path, columns, fmt, rows_per_group=rows_per_group)
    for t, values in rows:
        rec.observe(t, values)
    return rec


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def random_doubles(rng, n):
    """Every kind of double: random bit patterns (all exponents, nan payloads), and values
    around 1 as simulations produce them."""
    return np.concatenate([rng.integers(0, 2 ** 64, n, dtype=np.uint64).view(np.float64),
                           rng.uniform(-100, 100, n), np.round(rng.uniform(-50, 50, n), 1)])


@pytest.fixture
def mixed():
    """Reals (edge values, random doubles, a duplicated column), Integers, Booleans, an
    Enumeration; 203 rows."""
    rng = np.random.default_rng(11)
    n = 203
    reals = random_doubles(rng, n)
    columns = (Column("edge", 0, "Real"), Column("r.a", 1, "Real"), Column("n", 2, "Integer"),
               Column("flag", 3, "Boolean"), Column("r.b", 4, "Real"), Column("same as r.a", 1, "Real"),
               Column("r,quoted \"name\"", 5, "Real"), Column("e", 6, "Enumeration"))
    rows = []
    for k in range(n):
        edge = EDGES[k % len(EDGES)]
        rows.append((k * 0.1, [edge, float(reals[k]), int(rng.integers(-2 ** 31, 2 ** 31)),
                               [0, 1, True, False, 2][k % 5], float(reals[n + k]),
                               float(reals[2 * n + k]), k % 4]))
    return columns, rows


@pytest.mark.parametrize("rows_per_group", [1, 7, 64, 8192])
def test_csv_is_the_text_repr_and_the_csv_module_write(tmp_path, mixed, rows_per_group):
    columns, rows = mixed
    rec = record(tmp_path, columns, rows, "csv", rows_per_group)
    path = rec.commit()
    assert path.name == "results.csv" and rec.rows == len(rows) and rec.last_time == rows[-1][0]
    assert path.read_bytes() == reference_csv(columns, rows)


@pytest.mark.parametrize("rows_per_group", [7, 8192])
def test_csv_values_read_back_bit_for_bit(tmp_path, mixed, rows_per_group):
    columns, rows = mixed
    path = record(tmp_path, columns, rows, "csv", rows_per_group).commit()
    with open(path, newline="") as f:
        header, *lines = list(csv.reader(f))
    assert header == ["time", *(c.name for c in columns)]
    assert len(lines) == len(rows)
    for line, (t, values) in zip(lines, rows):
        assert bits(float(line[0])) == bits(t)
        for text, c in zip(line[1:], columns):
            v = values[c.slot]
            if c.type == "Real":
                assert (math.isnan(v) and math.isnan(float(text))) or bits(float(text)) == bits(v), (text, v)
            elif c.type == "Boolean":
                assert text == ("1" if v else "0")
            else:
                assert int(text) == v and text == str(v)


def test_csv_text_of_edge_values(tmp_path):
    rows = [(float(k), [v]) for k, v in enumerate(EDGES)]
    path = record(tmp_path, (Column("x", 0, "Real"),), rows, "csv", 8192).commit()
    lines = path.read_text().splitlines()
    assert lines[0] == "time,x"
    assert [line.split(",")[1] for line in lines[1:]] == [repr(v) for v in EDGES]
    assert lines[1:4] == ["0.0,1e-07", "1.0,1e+20", "2.0,-0.0"]


@pytest.mark.parametrize("rows_per_group", [7, 8192])
def test_parquet_values_read_back_bit_for_bit(tmp_path, mixed, rows_per_group):
    columns, rows = mixed
    path = record(tmp_path, columns, rows, "parquet", rows_per_group).commit()
    table = pq.read_table(path)
    assert table.column_names == ["time", *(c.name for c in columns)]
    assert pq.ParquetFile(path).metadata.num_row_groups == -(-len(rows) // rows_per_group)
    assert np.array_equal(table.column("time").to_numpy().view(np.int64),
                          np.array([t for t, _ in rows]).view(np.int64))
    for c in columns:
        got = table.column(c.name)
        want = [values[c.slot] for _, values in rows]
        if c.type == "Real":
            assert str(got.type) == "double"
            assert np.array_equal(got.to_numpy().view(np.int64), np.array(want).view(np.int64))
        elif c.type == "Boolean":
            assert str(got.type) == "bool" and got.to_pylist() == [bool(v) for v in want]
        else:
            assert str(got.type) == "int64" and got.to_pylist() == want


def test_strings_are_quoted_as_the_csv_module_quotes_them(tmp_path):
    texts = ["plain", "a,b", 'say "hi"', "two\nlines", "cr\rhere", "", " lead", "tab\there",
             "caf\u00e9", b"bytes", b"bad \xff utf-8", "x" * 300, '"', ",", "\r\n"]
    columns = (Column("s", 0, "String"), Column("x", 1, "Real"), Column("t", 2, "String"))
    rows = [(k * 0.5, [texts[k % len(texts)], k / 3, texts[(k * 7) % len(texts)]]) for k in range(40)]
    decoded = [v.decode("utf-8", "replace") if isinstance(v, bytes) else v for v in (r[2] for _, r in rows)]
    csv_path = record(tmp_path / "csv", columns, rows, "csv", 6).commit()
    assert csv_path.read_bytes() == reference_csv(columns, rows)
    assert pq.read_table(record(tmp_path / "pq", columns, rows, "parquet", 6).commit()).column("t").to_pylist() == decoded
    # read back: the csv module leaves a lone CR unquoted with "\n" as the line end (as the
    # recorder always did), so a reader splits the line there; without CRs every text comes back
    plain = [(t, [("no cr" if isinstance(v, str) and "\r" in v else v) for v in values]) for t, values in rows]
    with open(record(tmp_path / "plain", columns, plain, "csv", 6).commit(), newline="", encoding="utf-8") as f:
        back = list(csv.reader(f))[1:]
    assert [r[3] for r in back] == [v.decode("utf-8", "replace") if isinstance(v, bytes) else v
                                    for v in (r[2] for _, r in plain)]


@pytest.mark.parametrize("columns", [
    (),                                                          # the time alone
    (Column("n", 0, "Integer"),),                                # no Real but the time
    (Column("b", 1, "Boolean"), Column("n", 0, "Integer")),
    (Column("s", 2, "String"),),
    (Column("x", 3, "Real"),),
])
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_few_columns_of_one_kind(tmp_path, columns, fmt):
    rows = [(k * 0.25, [k - 5, k % 2, f"s{k}", k * 1e-3]) for k in range(23)]
    path = record(tmp_path, columns, rows, fmt, 10).commit()
    if fmt == "csv":
        assert path.read_bytes() == reference_csv(columns, rows)
    else:
        table = pq.read_table(path)
        assert table.column("time").to_pylist() == [t for t, _ in rows] and table.num_columns == len(columns) + 1


def test_equal_columns_are_told_apart_by_their_bits(tmp_path):
    """Columns are formatted once when bit-identical; -0.0 against 0.0, and columns that
    agree in their first rows only, are not."""
    base = [0.0, 1.5, 2.5, 3.5, 4.5, 5.5]
    rows = [(float(k), [base[k], -base[k] if k == 0 else base[k], base[k] if k < 5 else 9.25, base[k]])
            for k in range(6)]
    columns = tuple(Column(f"c{i}", i, "Real") for i in range(4))
    path = record(tmp_path, columns, rows, "csv", 8192).commit()
    assert path.read_bytes() == reference_csv(columns, rows)
    assert path.read_text().splitlines()[1] == "0.0,0.0,-0.0,0.0,0.0"


def test_repr_text_of_many_doubles():
    """Arrow's digits with repr's layout, against repr itself, for every kind of double."""
    import pyarrow as pa
    import pyarrow.compute as pc

    x = random_doubles(np.random.default_rng(5), 40000)
    x = np.concatenate([x, np.array(EDGES), 10.0 ** np.arange(-30, 30), np.nextafter(10.0 ** np.arange(-30, 30), 0)])
    x = x[: x.size // 4 * 4].reshape(4, -1)
    texts = _repr_texts(x, np, pa, pc)
    for column, text in zip(x, texts):
        assert text.to_pylist() == [repr(v) for v in column.tolist()]


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_incomplete_run_keeps_every_observed_row(tmp_path, mixed, fmt):
    columns, rows = mixed
    out = tmp_path / "out"
    rec = record(out, columns, rows[:52], fmt, 10)   # 5 blocks written, 2 rows buffered
    assert rec._sink.buffered_rows == 2
    kept = rec.keep_incomplete()
    assert kept == out / f"results.incomplete.{fmt}"
    assert sorted(p.name for p in out.iterdir()) == [kept.name]
    if fmt == "csv":
        assert kept.read_bytes() == reference_csv(columns, rows[:52])
    else:
        assert pq.read_table(kept).column("time").to_pylist() == [t for t, _ in rows[:52]]


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_discard_and_an_empty_incomplete_run_leave_nothing(tmp_path, mixed, fmt):
    columns, rows = mixed
    rec = record(tmp_path / "a", columns, rows[:25], fmt, 10)
    rec.discard()
    rec.discard()   # twice: still quiet
    assert not (tmp_path / "a").exists()   # the recorder made the folder: it goes too
    empty = Recorder(tmp_path / "b", columns, fmt)
    assert empty.keep_incomplete() is None and not (tmp_path / "b").exists()
    (tmp_path / "c").mkdir()
    Recorder(tmp_path / "c", columns, fmt).discard()
    assert list((tmp_path / "c").iterdir()) == []   # a folder it did not make stays


def test_a_row_that_cannot_be_recorded_is_not_counted(tmp_path):
    rec = Recorder(tmp_path, (Column("x", 0, "Real"), Column("n", 1, "Integer")), "csv", rows_per_group=4)
    rec.observe(0.0, [1.5, 2])
    with pytest.raises((TypeError, struct.error)):
        rec.observe(0.1, [1.5, "not an int"])
    rec.observe(0.2, [2.5, 3])
    assert rec.rows == 2 and rec.last_time == 0.2
    assert rec.commit().read_text() == "time,x,n\n0.0,1.5,2\n0.2,2.5,3\n"


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_block_that_fails_to_be_written_fails_the_recording(tmp_path, monkeypatch, fmt):
    """A full block is written when the next row comes: its failure is raised there (that
    row is not taken) as one MasterError, no later block is written (the file would have
    a gap), and the blocks before are kept."""
    import master.output.recorder as recorder

    sink = recorder._CsvSink if fmt == "csv" else recorder._ParquetSink
    emit, calls = sink.emit, []

    def failing(self, n):
        calls.append(n)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        emit(self, n)

    monkeypatch.setattr(sink, "emit", failing)
    out = tmp_path / "out"
    rec = Recorder(out, (Column("x", 0, "Real"),), fmt, rows_per_group=5)
    for k in range(10):   # block 1 written at row 6
        rec.observe(k * 0.1, [k / 7])
    message = f"^cannot write {re.escape(str(out))}/results\\.{fmt}: No space left on device$"
    with pytest.raises(MasterError, match=message):
        rec.observe(1.0, [1.0])   # block 2, written at row 11, fails
    assert rec.rows == 5 and rec.last_time == 0.4 and calls == [5, 5]   # what the file holds
    with pytest.raises(MasterError, match=message):
        rec.observe(1.1, [1.0])   # and stays failed
    kept = rec.keep_incomplete()
    assert kept == out / f"results.incomplete.{fmt}" and calls == [5, 5]
    assert sorted(p.name for p in out.iterdir()) == [kept.name]
    if fmt == "csv":
        assert kept.read_text() == "time,x\n" + "".join(f"{k * 0.1!r},{k / 7!r}\n" for k in range(5))
    else:
        assert pq.read_table(kept).column("time").to_pylist() == [k * 0.1 for k in range(5)]


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_write_cut_short_keeps_the_whole_blocks(tmp_path, monkeypatch, fmt):
    """A write that the file-size limit or a full disk cuts off in the middle of a block:
    a CSV file is cut back to the blocks before; a Parquet block that would not fit is not
    begun, so the file can be finished."""
    import master.output.recorder as recorder

    out = tmp_path / "out"
    rec = Recorder(out, (Column("x", 0, "Real"),), fmt, rows_per_group=100)
    for k in range(100):
        rec.observe(k * 0.1, [k / 7])
    rec.observe(10.0, [1.0])   # block 1 written
    size = rec._tmp.stat().st_size
    if fmt == "csv":   # the next block's write stops after 100 bytes
        rec._sink._file = _Short(rec._sink._file, 100)
    else:
        monkeypatch.setattr(recorder.resource, "getrlimit", lambda what: (size + 1000, size + 1000))
    with pytest.raises(MasterError, match=r"File too large \(the file-size limit, ulimit -f\)$"):
        for k in range(101, 201):
            rec.observe(k * 0.1, [k / 7])
    assert rec.rows == 100 and rec.last_time == 9.9
    kept = rec.keep_incomplete()
    if fmt == "csv":
        assert kept.read_text() == "time,x\n" + "".join(f"{k * 0.1!r},{k / 7!r}\n" for k in range(100))
    else:
        assert pq.read_table(kept).column("time").to_pylist() == [k * 0.1 for k in range(100)]
    assert sorted(p.name for p in out.iterdir()) == [kept.name]


class _Short:
    """A raw file whose writes stop for good after ``left`` more bytes (EFBIG)."""

    def __init__(self, file, left: int):
        self._file, self._left = file, left

    def write(self, data) -> int:
        if self._left <= 0:
            raise OSError(errno.EFBIG, "File too large")
        n = self._file.write(data[:self._left])
        self._left -= n
        return n

    def __getattr__(self, name):
        return getattr(self._file, name)


def test_a_stale_temporary_file_goes_and_a_locked_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".results-dead1234.csv.tmp").write_text("time\n0.0\n")   # a killed run's
    (out / "notes.txt").write_text("mine")
    rec = Recorder(out, (Column("x", 0, "Real"),), "csv")
    assert sorted(p.name for p in out.iterdir()) == [rec._tmp.name, "notes.txt"]
    code = ("import sys; from master.output.recorder import Recorder; from master.run.wiring import Column\n"
            "try:\n    Recorder(sys.argv[1], (Column('x', 0, 'Real'),))\n"
            "except Exception as e:\n    print(type(e).__name__, e)\n")
    other = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True, text=True)
    assert other.stdout == (f"MasterError output folder {out} is in use by another run (it holds "
                            "the folder's lock); wait for that run to end or choose another "
                            "folder\n"), other.stderr
    rec.observe(0.0, [1.0])
    rec.commit()
    other = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True, text=True)
    assert other.stdout == "" and other.returncode == 0, other.stderr   # free again


def test_another_thread_of_the_process_is_refused_the_folder(tmp_path):
    """Two runs in two threads of one script into one folder: the second is refused as
    another process's is (it removed the first one's partial results, whose commit then
    failed with a FileNotFoundError). The thread holding the folder may claim it again."""
    import threading

    from master.output.outdir import FolderLock

    out = tmp_path / "out"
    rec = Recorder(out, (Column("x", 0, "Real"),), "csv")
    with FolderLock(out):   # this thread's own claim only counts
        pass
    seen = []

    def other():
        try:
            Recorder(out, (Column("x", 0, "Real"),), "csv")
        except MasterError as e:
            seen.append(str(e))
    thread = threading.Thread(target=other)
    thread.start()
    thread.join()
    assert seen == [f"output folder {out} is in use by another run (it holds the folder's "
                    "lock); wait for that run to end or choose another folder"]
    assert [p.name for p in out.iterdir()] == [rec._tmp.name]   # the first run's file stays
    rec.observe(0.0, [1.0])
    assert rec.commit().read_text() == "time,x\n0.0,1.0\n"
    thread = threading.Thread(target=lambda: Recorder(out, (Column("x", 0, "Real"),)).commit())
    thread.start()
    thread.join()   # free again, for any thread
    assert (out / "results.csv").read_text() == "time,x\n"


def test_wide_recordings_get_shorter_blocks(tmp_path, monkeypatch):
    import master.output.recorder as recorder

    monkeypatch.setattr(recorder, "_BLOCK_VALUES", 40)   # 40 values: blocks of 40 // (7 + 1) = 5 rows
    columns = tuple(Column(f"c{i}", i, "Real") for i in range(7))
    rows = [(k * 0.1, [k + i / 8 for i in range(7)]) for k in range(23)]
    path = record(tmp_path / "pq", columns, rows, "parquet", 8192).commit()
    assert pq.ParquetFile(path).metadata.num_row_groups == 5
    assert pq.read_table(path).column("c3").to_pylist() == [values[3] for _, values in rows]
    assert record(tmp_path / "csv", columns, rows, "csv", 8192).commit().read_bytes() == reference_csv(columns, rows)


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_arrow_memory_of_every_block_is_released(tmp_path, fmt):
    """tracemalloc (test_master_recording) does not see Arrow's memory pool: after 30 blocks
    nothing of them is left allocated."""
    import pyarrow as pa

    columns = tuple(Column(f"c{i}", i, "Real") for i in range(20))
    rec = Recorder(tmp_path / "out", columns, fmt, rows_per_group=100)
    base = pa.total_allocated_bytes()
    for k in range(3000):
        rec.observe(k * 0.1, [k / (i + 3) for i in range(20)])
    rec.commit()
    assert pa.total_allocated_bytes() - base < 100_000


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_results_files_get_the_mode_the_umask_gives(tmp_path, mixed, fmt, umask, mode):
    """As any file the user writes (0666 less the umask), complete or incomplete: the
    temporary file's mode survives the rename (mkstemp's 0600 did)."""
    columns, rows = mixed
    before = os.umask(umask)
    try:
        done = record(tmp_path / "done", columns, rows[:30], fmt, 10).commit()
        kept = record(tmp_path / "kept", columns, rows[:30], fmt, 10).keep_incomplete()
    finally:
        os.umask(before)
    assert stat.S_IMODE(done.stat().st_mode) == mode
    assert stat.S_IMODE(kept.stat().st_mode) == mode
