"""Recording a run: rows streamed to ``results.csv`` (default) or ``results.parquet``.

Rows are written as they come, to a temporary file in the output folder that
becomes ``results.<ext>`` only on ``commit``. A run that fails after it
started recording ends with ``keep_incomplete``: the rows so far, readable,
under ``results.incomplete.<ext>`` (never under the complete name);
``discard`` removes the file. Opening a recorder removes the results of an
earlier run in that folder (both names, both formats), so an old file cannot
pass for this run's.

CSV: Reals with ``repr`` (shortest round-trip), Integers as ints, Booleans as
1/0. Parquet: one typed column per variable (float64, int32, bool, string),
written by row groups of ``rows_per_group`` rows, so memory stays flat
whatever the length of the run.
"""

from __future__ import annotations

import csv
import os
import tempfile
from operator import itemgetter
from pathlib import Path
from typing import Protocol

from master.errors import MasterError
from master.wiring import Column

FORMATS = ("csv", "parquet")
RESULTS_STEM = "results"


class Observer(Protocol):
    def observe(self, time: float, values: list) -> None: ...


def results_path(out_dir: Path, fmt: str, incomplete: bool = False) -> Path:
    return Path(out_dir) / f"{RESULTS_STEM}{'.incomplete' if incomplete else ''}.{fmt}"


def _boolean(v) -> str:
    return "1" if v else "0"


def _string(v) -> str:
    return v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)


_CSV_FORMAT = {"Real": repr, "Integer": str, "Enumeration": str, "Boolean": _boolean, "String": _string}


class Recorder:
    """Writes ``time`` and one column per ``Column``, one row per observation."""

    def __init__(self, out_dir: Path, columns: tuple[Column, ...], fmt: str = "csv",
                 rows_per_group: int = 8192):
        if fmt not in FORMATS:
            raise MasterError(f"unknown results format {fmt!r}; supported: {', '.join(FORMATS)}")
        self.format, self.columns = fmt, columns
        self.path = results_path(out_dir, fmt)
        self.rows = 0
        self.last_time: float | None = None
        out = self.path.parent
        try:
            out.mkdir(parents=True, exist_ok=True)
            for f in FORMATS:  # an older result must not pass for this run's
                for incomplete in (False, True):
                    results_path(out, f, incomplete).unlink(missing_ok=True)
            fd, tmp = tempfile.mkstemp(dir=out, prefix=".results-", suffix=f".{fmt}.tmp")
        except OSError as e:
            raise MasterError(f"cannot write {self.path}: {e.strerror or e}") from None
        self._tmp = Path(tmp)
        self._sink = (_CsvSink if fmt == "csv" else _ParquetSink)(fd, columns, rows_per_group)

    def observe(self, time: float, values: list) -> None:
        self._sink.write(time, values)
        self.rows += 1
        self.last_time = time

    def commit(self) -> Path:
        """Close the file and rename it to ``results.<ext>``."""
        self._sink.close()
        os.replace(self._tmp, self.path)
        return self.path

    def keep_incomplete(self) -> Path | None:
        """Close what was written and rename it ``results.incomplete.<ext>``
        (None, and nothing left, when no row was written). Never raises."""
        if self.rows == 0:
            self.discard()
            return None
        try:
            self._sink.close()
            target = results_path(self.path.parent, self.format, incomplete=True)
            os.replace(self._tmp, target)
            return target
        except Exception:
            self.discard()
            return None

    def discard(self) -> None:
        """Close and delete the temporary file (never raises)."""
        try:
            self._sink.close(flush=False)
        except Exception:
            pass
        try:
            self._tmp.unlink()
        except OSError:
            pass


class _CsvSink:
    """Rows formatted into a list of lines and written in blocks of ``rows_per_group``.

    Reals and Integers are written with ``repr`` (for an int the same text as ``str``),
    Booleans as 1/0; rows without String columns (which may need quoting) are joined
    directly, the same text the ``csv`` module writes for them."""

    def __init__(self, fd: int, columns: tuple[Column, ...], rows_per_group: int):
        self._file = os.fdopen(fd, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(["time", *(c.name for c in columns)])
        self._cells = [(_CSV_FORMAT[c.type], c.slot) for c in columns]
        self._plain = all(c.type in ("Real", "Integer", "Enumeration", "Boolean") for c in columns)
        slots = [c.slot for c in columns]
        self._get = (itemgetter(*slots) if len(slots) > 1
                     else (lambda values: (values[slots[0]],)) if slots else (lambda values: ()))
        self._booleans = [p for p, c in enumerate(columns) if c.type == "Boolean"]
        self._lines: list[str] = []
        self._limit = max(1, min(rows_per_group, 1024))

    def write(self, time: float, values: list) -> None:
        if not self._plain:
            self._writer.writerow([repr(time), *[f(values[i]) for f, i in self._cells]])
            return
        cells = self._get(values)
        text = list(map(repr, cells))
        for p in self._booleans:
            text[p] = "1" if cells[p] else "0"
        text.insert(0, repr(time))
        lines = self._lines
        lines.append(",".join(text))
        if len(lines) >= self._limit:
            self._flush()

    def _flush(self) -> None:
        if self._lines:
            self._lines.append("")
            self._file.write("\n".join(self._lines))
            self._lines = []

    def close(self, flush: bool = True) -> None:
        if flush:
            self._flush()
        self._file.close()


class _ParquetSink:
    def __init__(self, fd: int, columns: tuple[Column, ...], rows_per_group: int):
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {"Real": pa.float64(), "Integer": pa.int32(), "Enumeration": pa.int32(),
                 "Boolean": pa.bool_(), "String": pa.string()}
        self._pa = pa
        self._schema = pa.schema([("time", pa.float64())] + [(c.name, types[c.type]) for c in columns])
        self._file = os.fdopen(fd, "wb")
        self._writer = pq.ParquetWriter(self._file, self._schema, compression="zstd")
        convert = {"Boolean": bool, "String": _string}
        self._cells = [(convert.get(c.type), c.slot) for c in columns]
        self._buffer: list[list] = [[] for _ in range(len(columns) + 1)]
        self._limit = rows_per_group
        self._closed = False

    def write(self, time: float, values: list) -> None:
        buf = self._buffer
        buf[0].append(time)
        for col, (f, i) in zip(buf[1:], self._cells):
            col.append(values[i] if f is None else f(values[i]))
        if len(buf[0]) >= self._limit:
            self._flush()

    def _flush(self) -> None:
        if self._buffer[0]:
            arrays = [self._pa.array(col, type=field.type) for col, field in zip(self._buffer, self._schema)]
            self._writer.write_batch(self._pa.record_batch(arrays, schema=self._schema))
            self._buffer = [[] for _ in self._buffer]

    @property
    def buffered_rows(self) -> int:
        return len(self._buffer[0])

    def close(self, flush: bool = True) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if flush:
                self._flush()
            self._writer.close()
        finally:
            self._file.close()
