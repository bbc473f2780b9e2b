"""Reading a run's results back: ``results.csv`` or ``results.parquet`` (``master.recorder``
writes them) as column name -> numpy array, ``time`` first."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def read_results(path: str | Path) -> dict[str, np.ndarray]:
    """The numeric columns of a results file as float arrays (String columns of a Parquet
    file are left out; a CSV file holds numbers only)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        return {f.name: np.asarray(table.column(f.name).to_numpy(zero_copy_only=False),
                                   dtype=float)
                for f in table.schema if not pa.types.is_string(f.type)}
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}
