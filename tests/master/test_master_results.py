"""Reading results back (master.output.results.read_results): the recorder's CSV gives every
value bit for bit (as ``float`` and ``numpy.loadtxt`` parse the text), texts with line
breaks beside numbers, and a file that is not results is a ``ResultsError`` naming it."""
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from master import MasterError
from master.output.recorder import Recorder
from master.output.results import ResultsError, read_results
from master.run.wiring import Column

from tests.master.test_master_recorder import mixed  # noqa: F401 - the fixture

ROOT = Path(__file__).resolve().parents[2]


def bits(values) -> list[bytes]:
    """Each value's 64 bits, every NaN as one (the text ``nan`` has no payload)."""
    return [b"nan" if math.isnan(v) else struct.pack("<d", v) for v in values]


def recorded(folder, columns, rows, fmt="csv"):
    rec = Recorder(folder, columns, fmt, rows_per_group=7)
    for t, values in rows:
        rec.observe(t, values)
    return rec.commit()


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_every_value_comes_back_bit_for_bit(tmp_path, mixed, fmt):  # noqa: F811
    columns, rows = mixed
    got = read_results(recorded(tmp_path, columns, rows, fmt))
    assert list(got) == ["time", *(c.name for c in columns)]
    assert bits(got["time"]) == bits([t for t, _ in rows])
    for c in columns:
        assert got[c.name].dtype == np.float64 and got[c.name].flags.writeable
        kind = bool if c.type == "Boolean" else float  # a Boolean 2 is recorded as 1
        assert bits(got[c.name]) == bits([float(kind(v[c.slot])) for _, v in rows]), c.name


def test_csv_numbers_are_numpy_loadtxts_bit_for_bit(tmp_path, mixed):  # noqa: F811
    columns, rows = mixed
    path = recorded(tmp_path, columns, rows)
    theirs = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, quotechar='"')
    ours = read_results(path)
    for j, name in enumerate(ours):
        assert bits(ours[name]) == bits(theirs[:, j]), name


def test_texts_with_line_breaks_beside_numbers(tmp_path):
    texts = ["plain", "two\nlines", 'say "hi", twice', "", "x" * 200]
    columns = (Column("s", 0, "String"), Column("x", 1, "Real"), Column("t", 2, "String"))
    rows = [(k * 0.5, [texts[k % 5], k / 3, texts[(k * 3) % 5]]) for k in range(23)]
    got = read_results(recorded(tmp_path, columns, rows))
    assert list(got) == ["time", "s", "x", "t"]
    assert got["x"].tolist() == [k / 3 for k in range(23)]
    assert got["s"].tolist() == [texts[k % 5] for k in range(23)]
    assert got["t"].tolist() == [texts[(k * 3) % 5] for k in range(23)]


def test_a_header_alone_is_empty_columns(tmp_path):
    path = tmp_path / "results.csv"
    path.write_text("time,x,y\n")
    got = read_results(path)
    assert list(got) == ["time", "x", "y"] and all(len(v) == 0 for v in got.values())


@pytest.mark.parametrize("text, message", [
    ("", "empty, not even the header line"),
    ("time,x\n0.0,1.5\n0.1,abc\n", "column 'x': CSV conversion error to double: invalid value 'abc'"),
    ("time,x\n0.0,1.5\n0.1,2.0,7\n", "Expected 2 columns, got 3"),
    ("time,x\n0.0,1.5\n0.1,\n", "column 'x'"),
])
def test_a_csv_that_is_not_results_is_an_error_naming_it(tmp_path, text, message):
    path = tmp_path / "results.csv"
    path.write_text(text)
    with pytest.raises(ResultsError, match=f"^{path}: .*") as caught:
        read_results(path)
    assert message in str(caught.value)
    assert isinstance(caught.value, MasterError) and isinstance(caught.value, ValueError)


def test_a_parquet_file_that_is_not_results_is_an_error_naming_it(tmp_path):
    path = tmp_path / "results.parquet"
    path.write_bytes(b"not parquet at all")
    with pytest.raises(ResultsError, match=f"^{path}: "):
        read_results(path)


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_reading_results_imports_no_pandas(tmp_path, mixed, fmt):  # noqa: F811
    # Arrow's to_numpy and pq.read_table import pandas on first use (0.2-0.3 s)
    path = recorded(tmp_path, *mixed, fmt)
    code = ("import sys; from master.output.results import read_results; "
            f"read_results({str(path)!r}); print('pandas' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"
