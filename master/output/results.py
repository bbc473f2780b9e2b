"""Reading a run's results back: ``results.csv`` or ``results.parquet`` (``master.output.recorder``
writes them) as column name -> numpy array, ``time`` first; a file that does not read as
results raises ``ResultsError`` naming it and what is wrong."""
from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from master.errors import MasterError


class ResultsError(MasterError, ValueError):
    """A results file that cannot be read: empty, cut, or a cell that is not a number."""


def results_file(folder: str | Path) -> Path | None:
    """The complete results file of a run's output folder, ``results.csv`` or
    ``results.parquet`` (a run leaves one: the recorder removes the other); None when there
    is neither."""
    from master.output.recorder import FORMATS, RESULTS_STEM

    for fmt in FORMATS:
        path = Path(folder) / f"{RESULTS_STEM}.{fmt}"
        if path.is_file():
            return path
    return None


def read_results(path: str | Path, text_columns=None) -> dict[str, np.ndarray]:
    """The columns of a results file: numbers as float arrays, text (Strings, FMI 3.0
    Binaries as hexadecimal) as arrays of ``str``. ``text_columns``: the names of the text
    columns of a CSV file (default: those whose first row does not read as a number;
    Parquet files say their types)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq
        try:  # not pq.read_table: its dataset layer imports pandas (0.3 s)
            with pq.ParquetFile(path) as parquet:
                table = parquet.read()
        except pa.ArrowException as e:
            raise ResultsError(f"{path}: {e}") from None
        except OSError as e:
            raise ResultsError(f"{path}: cannot read: {e.strerror or e}") from None
        return {f.name: (np.asarray(table.column(f.name).to_pylist(), dtype=object)
                         if pa.types.is_string(f.type) else _parquet_numbers(table.column(f.name)))
                for f in table.schema}
    try:
        with open(path, newline="") as f:
            rows = csv.reader(f)
            header = next(rows, None)
            first = next(rows, None)
    except OSError as e:  # unreadable (permissions), a folder of that name, ...
        raise ResultsError(f"{path}: cannot read: {e.strerror or e}") from None
    if header is None:
        raise ResultsError(f"{path}: empty, not even the header line")
    text = set(text_columns if text_columns is not None else
               [name for name, cell in zip(header, first or ()) if not _number(cell)])
    numeric = [i for i, name in enumerate(header) if name not in text]
    columns = _numbers(path, header, numeric, rows=first is not None, quoted_lines=bool(text))
    columns = {header[i]: columns[i] for i in numeric}
    if text:
        with open(path, newline="") as f:
            cells = list(csv.reader(f))[1:]
        for i, name in enumerate(header):
            if name in text:
                columns[name] = np.asarray([row[i] for row in cells], dtype=object)
    return {name: columns[name] for name in header}


def _numbers(path: Path, header: list[str], indices: list[int], rows: bool,
             quoted_lines: bool) -> dict[int, np.ndarray]:
    """The float64 columns ``indices`` (positions in ``header``) of the CSV file ``path``
    (the header line, then ``rows`` or none; ``quoted_lines``: a quoted text may hold line
    breaks), parsed by Arrow's CSV reader (C++: 0.04 s for the 14 MB of a paper run, where
    ``numpy.loadtxt`` took 0.28 s). A cell is parsed as the double nearest to its text, as
    ``float`` and ``loadtxt`` parse it (bit for bit, tested); ``nan`` and ``inf`` are
    numbers, not missing values; a cell that is not a number raises ``ResultsError``
    naming the file and the column. The arrays are writable, as ``loadtxt``'s were."""
    if not indices or not rows:
        return {i: np.empty(0) for i in indices}
    import pyarrow as pa
    import pyarrow.csv as pv

    every = [f"c{i}" for i in range(len(header))]  # by position: any header, repeated names
    names = [every[i] for i in indices]
    try:
        table = pv.read_csv(path, read_options=pv.ReadOptions(skip_rows=1, column_names=every),
                            parse_options=pv.ParseOptions(newlines_in_values=quoted_lines),
                            convert_options=pv.ConvertOptions(
                                column_types=dict.fromkeys(names, pa.float64()),
                                include_columns=names, null_values=[],
                                strings_can_be_null=False, quoted_strings_can_be_null=False))
    except pa.ArrowInvalid as e:
        # "In CSV column #3: Row #7: CSV conversion error to double: invalid value 'x'"
        where = re.match(r"In CSV column #(\d+): (.*)", str(e), re.S)
        if where and int(where[1]) < len(header):
            raise ResultsError(f"{path}: column {header[int(where[1])]!r}: {where[2]}") from None
        raise ResultsError(f"{path}: {e}") from None
    return {i: _float64s(table.column(name)) for i, name in zip(indices, names)}


def _parquet_numbers(column) -> np.ndarray:
    """A numeric Parquet column (float64, int64, uint64, bool) as float64, as
    ``numpy.asarray(..., dtype=float)`` converts it (Arrow's cast: the same rounding of
    integers beyond 2**53), without Arrow's ``to_numpy`` and its pandas import; a column
    with missing values (no file of ours has them) through ``to_numpy``, NaN for them."""
    import pyarrow as pa
    import pyarrow.compute as pc

    if column.null_count or not (pa.types.is_floating(column.type) or pa.types.is_integer(
            column.type) or pa.types.is_boolean(column.type)):
        return np.asarray(column.to_numpy(zero_copy_only=False), dtype=float)
    if column.type != pa.float64():
        column = pc.cast(column, pa.float64(), safe=False)
    return _float64s(column)


def _float64s(column) -> np.ndarray:
    """An Arrow float64 column without nulls as one new numpy array, from its chunks' data
    buffers (Arrow's own ``to_numpy`` imports pandas on its first call: 0.22 s)."""
    return np.concatenate([np.frombuffer(chunk.buffers()[1], dtype=np.float64,
                                         count=len(chunk), offset=chunk.offset * 8)
                           for chunk in column.chunks] or [np.empty(0)])


def _number(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False
