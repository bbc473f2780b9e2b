"""Observers of a run; ``CsvRecorder`` streams the connector values to ``results.csv``.

Rows are written as they come, to a temporary file in the output folder that
becomes ``results.csv`` only on ``commit``; ``discard`` removes it. Reals are
written with ``repr`` (shortest round-trip), Integers as ints, Booleans as 1/0.
"""

from __future__ import annotations

import csv
import os
import tempfile
from pathlib import Path
from typing import Protocol

from master.errors import MasterError
from master.wiring import Column

RESULTS_NAME = "results.csv"


class Observer(Protocol):
    def observe(self, time: float, values: list) -> None: ...


def _boolean(v) -> str:
    return "1" if v else "0"


def _string(v) -> str:
    return v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)


_FORMAT = {"Real": repr, "Integer": str, "Enumeration": str, "Boolean": _boolean, "String": _string}


class CsvRecorder:
    """Writes ``time`` and one column per connector, one row per observation."""

    def __init__(self, out_dir: Path, columns: tuple[Column, ...]):
        self.path = Path(out_dir) / RESULTS_NAME
        self.columns = columns
        self._cells = [(_FORMAT[c.type], c.slot) for c in columns]
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.unlink(missing_ok=True)  # an older one must not pass for this run's
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=".results-", suffix=".csv.tmp")
        except OSError as e:
            raise MasterError(f"cannot write {self.path}: {e.strerror or e}") from None
        self._tmp = Path(tmp)
        self._file = os.fdopen(fd, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(["time", *(c.name for c in columns)])

    def observe(self, time: float, values: list) -> None:
        self._writer.writerow([repr(time), *[f(values[i]) for f, i in self._cells]])

    def commit(self) -> Path:
        """Close the file and rename it to ``results.csv``."""
        self._file.close()
        os.replace(self._tmp, self.path)
        return self.path

    def discard(self) -> None:
        """Close and delete the temporary file (never raises)."""
        try:
            self._file.close()
        except OSError:
            pass
        try:
            self._tmp.unlink()
        except OSError:
            pass
