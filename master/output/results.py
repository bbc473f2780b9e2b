"""Reading a run's results back: ``results.csv`` or ``results.parquet`` (``master.output.recorder``
writes them) as column name -> numpy array, ``time`` first."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def read_results(path: str | Path, text_columns=None) -> dict[str, np.ndarray]:
    """The columns of a results file: numbers as float arrays, text (Strings, FMI 3.0
    Binaries as hexadecimal) as arrays of ``str``. ``text_columns``: the names of the text
    columns of a CSV file (default: those whose first row does not read as a number;
    Parquet files say their types)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        return {f.name: (np.asarray(table.column(f.name).to_pylist(), dtype=object)
                         if pa.types.is_string(f.type) else
                         np.asarray(table.column(f.name).to_numpy(zero_copy_only=False),
                                    dtype=float))
                for f in table.schema}
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = next(rows)
        first = next(rows, None)
    text = set(text_columns if text_columns is not None else
               [name for name, cell in zip(header, first or ()) if not _number(cell)])
    numeric = [i for i, name in enumerate(header) if name not in text]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, usecols=numeric,
                      quotechar='"') if numeric else None
    columns = {header[i]: data[:, j] for j, i in enumerate(numeric)}
    if text:
        with open(path, newline="") as f:
            cells = list(csv.reader(f))[1:]
        for i, name in enumerate(header):
            if name in text:
                columns[name] = np.asarray([row[i] for row in cells], dtype=object)
    return {name: columns[name] for name in header}


def _number(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False
