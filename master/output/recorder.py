"""Recording a run: rows streamed to ``results.csv`` (default) or ``results.parquet``.

Rows are written as they come, to a temporary file in the output folder that
becomes ``results.<ext>`` only on ``commit``. A run that fails after it
started recording ends with ``keep_incomplete``: the rows so far, readable,
under ``results.incomplete.<ext>`` (never under the complete name);
``discard`` removes the file. Opening a recorder claims the folder
(``master.output.outdir``: one run at a time) and removes the results of an earlier
run in it (both names, both formats), so an old file cannot pass for this
run's, and the temporary files a killed run left there.

A write that fails (a full disk, a file-size limit: ENOSPC, EFBIG) raises
``MasterError`` naming the file; ``rows`` and ``last_time`` then count what the
file holds, the blocks written before, which ``keep_incomplete`` keeps: a CSV
file is cut back to its last whole block; a Parquet block is written only when
the file-size limit and the free space leave room for it and the file's footer
(estimated from the block's uncompressed size), so that a refused block leaves a
file that can still be finished (when the disk fills between that check and the
write, nothing of the Parquet file can be kept).

Blocks: ``observe`` only packs the row (``struct``) into a preallocated block of
``rows_per_group`` rows (default 8192, the Parquet row group; for CSV at most 1024;
fewer when more than 511 variables are recorded: at most 2**22 values a block):
the time and Reals as float64, Integers and Enumerations as int64 (FMI 3.0 UInt64s
as the same 64 bits read unsigned), Booleans as bool, Strings as objects. A full
block is formatted and written at once by pyarrow's C++ code, and the block is
reused: memory stays flat whatever the length of the run. (Writing blocks in a
second thread, beside the simulation,
was measured and dropped: the thread's many short GIL hand-overs against the
fmpy/pythonfmu calls of the loop cost the paper run 41-46 us per step of CPU
time, against 10-19 us for writing in the loop.) After a block failed to be
written, no later one is (``commit`` raises, ``keep_incomplete`` keeps the
blocks before).

CSV: the header line ``time,<names>`` (written by the ``csv`` module), then one
line per row: Reals exactly as Python's ``repr`` writes them (shortest
round-trip text: ``0.1``, ``3.0``, ``-0.0``, ``1e-07``, ``1e+20``, ``nan``,
``inf``), Integers as ints, Booleans as 1/0, Strings exactly as the ``csv``
module writes them (it formats them, one at a time: Strings are rare). The file is
byte-identical to the one written row by row with ``repr`` and ``csv.writer``
before blocks were introduced, so every reader (``auvtrack.claims``, the
benchmarks, the tests, pandas) reads the same text. How the Reals are formatted:
Arrow's float-to-string cast (double-conversion's shortest round-trip digits,
the digits ``repr`` writes) formats a whole block at once, but lays the
numbers out differently (``3`` for ``3.0``, ``-0``, ``1e-7``, ``0.00001`` for
``1e-05``, ``1e+15`` for ``1000000000000000.0``), so its text is used only
where the two layouts agree: positional numbers, 1e-4 <= |x| < 1e10, with
``.0`` appended to integral values (0 included), and nan/inf. The others
(0 < |x| < 1e-4 and |x| >= 1e10: 0.2% of the values of the paper run) are
formatted with ``repr``. Columns with the same bits (both ends of a connection:
the paper run's 50 Real columns hold 32 distinct ones) are formatted once.

Parquet: one typed column per variable (float64, int64, uint64, bool, string), zstd
compressed, one row group per block; dictionary encoding for String columns
only (for the paper run's numbers it took 3.5 of 5 us per row and made the
file larger: 428 against 356 bytes per row).
"""

from __future__ import annotations

import csv
import errno
import importlib
import io
import os
import resource
import secrets
import struct
from operator import itemgetter
from pathlib import Path
from typing import Protocol

from master.errors import MasterError
from master.output.outdir import FolderLock
from master.run.wiring import Column

FORMATS = ("csv", "parquet")
RESULTS_STEM = "results"
_TEMPORARY = ".results-*.tmp"  # the temporary file's name (mkstemp's prefix and suffix)
_BLOCK_VALUES = 1 << 22   # 32 MB of float64 per block, ~100 MB of CSV text
# CSV blocks of 1024 rows: inside the recorder as fast per row as 2048-8192, but they slow
# the simulation around them less (the paper run's loop above the run without recording,
# medians of 12: 17.5 us/step at 1024, 22.3 at 2048), and need less memory (peak RSS of the
# paper run 179 MB, 205 MB at 8192; 128 MB with the old recorder, which needed no pyarrow)
_CSV_BLOCK_ROWS = 1024
_KINDS = {"Real": "real", "Integer": "int", "Enumeration": "int", "UInt64": "uint",
          "Boolean": "bool", "String": "str", "Binary": "str"}  # an FMI 3.0 Binary: hexadecimal text
# per kind of number: how a row packs it (struct) and how the block reads it (numpy); an
# FMI 3.0 UInt64 comes as the signed 64-bit int of its bits and is read back unsigned
_CODES = {"real": ("d", "<f8"), "int": ("q", "<i8"), "uint": ("q", "<u8"), "bool": ("?", "?")}
# the modules each format's sink writes with
_SINK_MODULES = {"csv": ("pyarrow", "pyarrow.compute"), "parquet": ("pyarrow", "pyarrow.parquet")}


def import_sink_modules(fmt: str) -> tuple:
    """The modules the ``fmt`` sink writes with (pyarrow, ~0.1 s to import), imported: a
    master that waits for worker processes to load their FMUs can do it meanwhile, ahead
    of its ``Recorder``. Unknown formats import nothing (the Recorder rejects them)."""
    return tuple(importlib.import_module(name) for name in _SINK_MODULES.get(fmt, ()))


class Observer(Protocol):
    """Takes the rows of a run; one with ``columns`` reads only their slots of ``values``
    (the others may be stale), one without may read any."""

    def observe(self, time: float, values: list) -> None: ...


def results_path(out_dir: Path, fmt: str, incomplete: bool = False) -> Path:
    return Path(out_dir) / f"{RESULTS_STEM}{'.incomplete' if incomplete else ''}.{fmt}"


def _create_temporary(out: Path, fmt: str) -> tuple[int, str]:
    """Create and open a new, empty temporary results file in ``out`` (a random name
    matching ``_TEMPORARY``); return its descriptor and path.

    Mode 0666 less the umask, as any file the user writes: the file keeps its mode when it
    is renamed to ``results.<ext>`` (``tempfile.mkstemp`` makes 0600 files, unreadable to a
    colleague, a web server or a worker running as another user)."""
    prefix, suffix = _TEMPORARY.split("*")
    flags = os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        path = out / f"{prefix}{secrets.token_hex(6)}.{fmt}{suffix}"
        try:
            return os.open(path, flags, 0o666), str(path)
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary file name", str(out))


def _string(v) -> str:
    return v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)


class Recorder:
    """Writes ``time`` and one column per ``Column``, one row per observation.

    ``lock=False``: the caller holds the folder's lock for it (another process's)."""

    def __init__(self, out_dir: Path, columns: tuple[Column, ...], fmt: str = "csv",
                 rows_per_group: int = 8192, lock: bool = True):
        if fmt not in FORMATS:
            raise MasterError(f"unknown results format {fmt!r}; supported: {', '.join(FORMATS)}")
        self.format, self.columns = fmt, columns
        self.path = results_path(out_dir, fmt)
        self.rows = 0
        self.last_time: float | None = None
        out = self.path.parent
        self._lock = FolderLock(out) if lock else None
        if self._lock is not None:
            self._lock.acquire()
        try:
            if self._lock is None:
                out.mkdir(parents=True, exist_ok=True)
            for f in FORMATS:  # an older result must not pass for this run's
                for incomplete in (False, True):
                    results_path(out, f, incomplete).unlink(missing_ok=True)
            for stale in out.glob(_TEMPORARY):  # left by a killed run
                stale.unlink(missing_ok=True)
            fd, tmp = _create_temporary(out, fmt)
        except OSError as e:
            self._release()
            raise MasterError(f"cannot write {self.path}: {e.strerror or e}") from None
        self._tmp = Path(tmp)
        # CSV blocks go straight to the file (unbuffered), so that a failed write can be cut
        # back to the last whole block; pyarrow's many small writes go through a buffer
        file = os.fdopen(fd, "wb", buffering=0 if fmt == "csv" else -1)
        try:
            self._sink = (_CsvSink if fmt == "csv" else _ParquetSink)(file, columns, rows_per_group)
        except BaseException:
            file.close()
            self._tmp.unlink(missing_ok=True)
            self._release()
            raise

    def observe(self, time: float, values: list) -> None:
        try:
            self._sink.write(time, values)
        except OSError as e:
            raise self._write_failed(e) from None
        self.rows += 1
        self.last_time = time

    def _write_failed(self, e: OSError) -> MasterError:
        """The error for a failed write; from now on ``rows`` and ``last_time`` count what
        the file holds."""
        self.rows, self.last_time = self._sink.written, self._sink.written_time
        limit = " (the file-size limit, ulimit -f)" if e.errno == errno.EFBIG else ""
        return MasterError(f"cannot write {self.path}: {e.strerror or e}{limit}")

    def commit(self) -> Path:
        """Close the file and rename it to ``results.<ext>``."""
        try:
            self._sink.close()
        except OSError as e:
            raise self._write_failed(e) from None
        os.replace(self._tmp, self.path)
        self._release()
        return self.path

    def keep_incomplete(self) -> Path | None:
        """Close what was written and rename it ``results.incomplete.<ext>``
        (None, and nothing left, when no row was written or the file cannot be
        finished). Never raises."""
        if self.rows == 0:
            self.discard()
            return None
        try:
            self._sink.close()
            self.rows, self.last_time = self._sink.written, self._sink.written_time
            if self.rows == 0:  # the one block failed
                self.discard()
                return None
            target = results_path(self.path.parent, self.format, incomplete=True)
            os.replace(self._tmp, target)
            self._release()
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
        self._release()

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.release()


def _getter(slots: list[int]):
    """values -> the tuple of the values of ``slots``."""
    if len(slots) > 1:
        return itemgetter(*slots)
    if slots:
        return lambda values, slot=slots[0]: (values[slot],)
    return lambda values: ()


class _Block:
    """``size`` rows in one preallocated buffer: ``write`` packs a row with ``struct``
    (the time and the Reals as float64, then Integers as int64, then UInt64s, then
    Booleans as bool; Strings go to a list of tuples), and ``table`` sees the buffer as a
    numpy structured array with the fields ``real`` (rows x (1 + Reals), the time first),
    ``int``, ``uint`` (uint64) and ``bool``. A full block is handed to ``emit`` when the
    next row comes (on close, a partial one). After a block failed to be written, no later one is: the file would
    have a gap or a part of a block twice: ``close`` then finishes the blocks written
before (``salvage``). ``written`` and ``written_time`` count the rows written out."""

    def __init__(self, file, columns: tuple[Column, ...], size: int):
        import numpy as np

        self._file, self._np = file, np
        # at most _BLOCK_VALUES values per block: wide recordings get shorter blocks
        self.size = max(1, min(int(size), _BLOCK_VALUES // (len(columns) + 1)))
        self.n = 0
        members = {"real": [], "int": [], "uint": [], "bool": [], "str": []}
        for p, c in enumerate(columns, 1):  # position in the row: 0 is the time
            members[_KINDS[c.type]].append((p, c.slot))
        self.positions = {kind: [0] * (kind == "real") + [p for p, _ in m] for kind, m in members.items()}
        self._struct = struct.Struct("<" + "".join(_CODES[k][0] * len(self.positions[k]) for k in _CODES))
        self._buffer = bytearray(self._struct.size * self.size)
        self.table = np.frombuffer(self._buffer, np.dtype(
            [(k, _CODES[k][1], (len(self.positions[k]),)) for k in _CODES if self.positions[k]]))
        self._get = _getter([s for k in _CODES for _, s in members[k]])
        self._get_strings = _getter([s for _, s in members["str"]]) if members["str"] else None
        self.strings: list = [()] * self.size if members["str"] else []
        self._failed: BaseException | None = None
        self._closed = False
        self.written = 0
        self.written_time: float | None = None

    def write(self, time: float, values: list) -> None:
        if self.n == self.size:   # write the full block first: if that fails, this row is not taken
            self.flush()
        i = self.n
        self._struct.pack_into(self._buffer, i * self._struct.size, time, *self._get(values))
        if self._get_strings is not None:
            self.strings[i] = self._get_strings(values)
        self.n = i + 1

    def flush(self) -> None:
        if self._failed is not None:
            raise self._failed
        if self.n:
            try:
                self.emit(self.n)
            except BaseException as e:
                self._failed = e
                raise
            self.written += self.n
            self.written_time = float(self.table["real"][self.n - 1][0])
            self.n = 0

    def columns(self, kind: str, n: int):
        """The first ``n`` rows of the columns of ``kind``: a (columns, n) C-contiguous array."""
        return self._np.ascontiguousarray(self.table[kind][:n].T)

    @property
    def buffered_rows(self) -> int:
        """Rows not yet written out."""
        return self.n

    def emit(self, n: int) -> None:  # pragma: no cover - the sinks define it
        raise NotImplementedError

    def close(self, flush: bool = True) -> None:
        """Write the rows left and finish the file; after a failed block, finish the
        blocks before it. A failure here leaves the file open (for ``close`` again or
        ``close(flush=False)``, which finishes it ignoring failures)."""
        if self._closed:
            return
        if flush and self._failed is None:
            self.flush()
        self._closed = True
        try:
            if not flush:
                self._finish_quietly()
            elif self._failed is None:
                self.finish()
            else:
                self.salvage()
        finally:
            self._file.close()

    def salvage(self) -> None:  # pragma: no cover - the sinks define it
        raise NotImplementedError

    def _finish_quietly(self) -> None:
        """Finish the file ignoring failures (it is discarded)."""
        try:
            self.finish()
        except Exception:
            pass

    def finish(self) -> None:
        pass


class _CsvSink(_Block):
    """Each block becomes text column by column with Arrow compute functions
    (see the module doc), joined into lines and written as one buffer."""

    def __init__(self, file, columns: tuple[Column, ...], rows_per_group: int):
        pa, pc = import_sink_modules("csv")
        super().__init__(file, columns, min(rows_per_group, _CSV_BLOCK_ROWS))
        self._pa, self._pc = pa, pc
        self._width = len(columns) + 1
        header = io.StringIO()
        csv.writer(header, lineterminator="\n").writerow(["time", *(c.name for c in columns)])
        self._good = 0  # bytes of whole lines in the file
        self._write(header.getvalue().encode("utf-8"))

    def _write(self, data) -> None:
        view = memoryview(data)
        while view:  # an unbuffered write may take part of it
            view = view[self._file.write(view):]
        self._good += len(data)

    def emit(self, n: int) -> None:
        np, pa, pc = self._np, self._pa, self._pc
        cells: list = [None] * self._width
        for kind in _CODES:
            positions = self.positions[kind]
            if not positions:
                continue
            flat = self.table[kind][:n].ravel(order="F")   # column after column
            if kind == "real":
                texts = _repr_texts(flat.reshape(len(positions), n), np, pa, pc)
            else:
                values = _arrow(flat, np, pa)
                text = (pc.if_else(values, _text("1", np, pa), _text("0", np, pa))
                        if kind == "bool" else pc.cast(values, pa.string()))
                texts = [text.slice(j * n, n) for j in range(len(positions))]
            for p, text in zip(positions, texts):
                cells[p] = text
        for j, p in enumerate(self.positions["str"]):
            cells[p] = _arrow_strings(_csv_fields([_string(row[j]) for row in self.strings[:n]]),
                                      np, pa)
        cells[-1] = pc.binary_join_element_wise(cells[-1], _text("\n", np, pa), _text("", np, pa))
        lines = (pc.binary_join_element_wise(*cells, _text(",", np, pa)) if len(cells) > 1
                 else cells[0])
        self._write(_characters(lines, np))

    def salvage(self) -> None:
        """Cut the file back to its last whole block."""
        os.ftruncate(self._file.fileno(), self._good)


def _arrow(values, np, pa):
    """A numpy array of float64, int64, uint64 or bool as an Arrow array over the same
    memory (bools packed to Arrow's bits). ``pa.array`` would do the same, but first imports
    pandas (0.4 s) to ask whether ``values`` is one of its objects."""
    values = np.ascontiguousarray(values)
    if values.dtype == np.bool_:
        bits = np.packbits(values, bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), len(values), [None, pa.py_buffer(bits)])
    return pa.Array.from_buffers(pa.from_numpy_dtype(values.dtype), len(values),
                                 [None, pa.py_buffer(values)])


def _arrow_strings(texts: list[str], np, pa):
    """Python strings as an Arrow string array built from its buffers (UTF-8 bytes and
    their offsets), for the reason ``_arrow`` gives."""
    encoded = [t.encode("utf-8") for t in texts]
    offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
    np.cumsum([len(e) for e in encoded], out=offsets[1:])
    return pa.Array.from_buffers(pa.string(), len(encoded),
                                 [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))])


def _text(value: str, np, pa):
    """``value`` as an Arrow string scalar (``pa.scalar``, and a plain ``str`` given to a
    compute function, import pandas as ``pa.array`` does)."""
    return _arrow_strings([value], np, pa)[0]


def _characters(strings, np) -> memoryview:
    """The concatenated characters of an Arrow string array (a view of its value buffer)."""
    offsets = np.frombuffer(strings.buffers()[1], dtype=np.int32)
    begin, end = offsets[strings.offset], offsets[strings.offset + len(strings)]
    return memoryview(strings.buffers()[2])[begin:end]


def _repr_texts(x, np, pa, pc) -> list:
    """A (columns, n) float64 array -> per column, an Arrow string array of
    ``repr(float(v))`` for each v (see the module doc). Columns with the same bits
    (both ends of a connection) are formatted once."""
    columns, n = x.shape
    bits = x.view(np.int64)
    first: dict[bytes, list[int]] = {}   # a column's first values -> the unique columns that start so
    which = []                          # column -> its unique column
    for j in range(columns):
        same = first.setdefault(bits[j, :4].tobytes(), [])
        u = next((u for u in same if np.array_equal(bits[j], bits[u])), None)
        if u is None:
            same.append(j)
            u = j
        which.append(u)
    unique = sorted(set(which))
    x = x[unique]
    text = pc.cast(_arrow(x.ravel(), np, pa), pa.string())
    with np.errstate(invalid="ignore"):
        magnitude = np.abs(x)
        small = magnitude < 1e10
        integral = (np.trunc(x) == x) & small          # 0 and -0 too; not nan, inf
        other = ~((magnitude >= 1e-4) & small) & ~integral & np.isfinite(x)   # nan, inf: as repr
    texts = {}
    for i, (u, whole, odd) in enumerate(zip(unique, integral.any(axis=1), other.any(axis=1))):
        t = text.slice(i * n, n)
        if whole:
            mask = _arrow(integral[i], np, pa)
            t = pc.replace_with_mask(t, mask, pc.binary_join_element_wise(t.filter(mask), _text(".0", np, pa),
                                                                _text("", np, pa)))
        if odd:
            t = pc.replace_with_mask(t, _arrow(other[i], np, pa), _arrow_strings(
                [repr(v) for v in x[i][other[i]].tolist()], np, pa))
        texts[u] = t
    return [texts[u] for u in which]


def _csv_fields(texts) -> list[str]:
    """Each text as a field that ``csv.writer`` writes (quoted when it needs it): the
    csv module itself writes it, as the first of two fields (a lone empty field would
    be written as ``""``)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    fields = []
    for text in texts:
        writer.writerow((text, ""))
        fields.append(out.getvalue()[:-2])   # without ",\n"
        out.seek(0)
        out.truncate()
    return fields


class _ParquetSink(_Block):
    def __init__(self, file, columns: tuple[Column, ...], rows_per_group: int):
        pa, pq = import_sink_modules("parquet")
        super().__init__(file, columns, rows_per_group)
        types = {"Real": pa.float64(), "Integer": pa.int64(), "Enumeration": pa.int64(),
                 "UInt64": pa.uint64(), "Boolean": pa.bool_(), "String": pa.string(),
                 "Binary": pa.string()}
        self._pa = pa
        self._schema = pa.schema([("time", pa.float64())] + [(c.name, types[c.type]) for c in columns])
        # dictionary encoding only for Strings: for numbers it cost 3.5 us per row of the
        # paper run (of 5) and made the file larger (428 against 356 bytes per row)
        strings = [c.name for c in columns if c.type == "String"]
        self._writer = pq.ParquetWriter(file, self._schema, compression="zstd",
                                        use_dictionary=strings or False)
        self._groups = 0
        self._intact = True  # no write failed inside pyarrow: the file can be finished

    def emit(self, n: int) -> None:
        pa = self._pa
        arrays: list = [None] * len(self._schema)
        for kind in _CODES:
            if self.positions[kind]:
                for p, column in zip(self.positions[kind], self.columns(kind, n)):
                    arrays[p] = pa.array(column, self._schema.field(p).type)
        for j, p in enumerate(self.positions["str"]):
            arrays[p] = pa.array([_string(row[j]) for row in self.strings[:n]], pa.string())
        batch = pa.record_batch(arrays, schema=self._schema)
        width = len(self._schema)
        _check_room(self._file, int(batch.nbytes * 1.05) + 1024 * width      # the row group
                    + 65536 + (self._groups + 1) * width * 300)               # the footer after it
        self._intact = False
        self._writer.write_batch(batch)
        self._intact = True
        self._groups += 1

    def finish(self) -> None:
        self._writer.close()

    def salvage(self) -> None:
        """Finish the row groups written, when no write failed inside pyarrow."""
        if not self._intact:
            raise OSError(f"a write failed inside the Parquet writer: {self._failed}")
        self._writer.close()


def _check_room(file, need: int) -> None:
    """OSError (EFBIG, ENOSPC) unless the file may grow by ``need`` bytes: within the
    process's file-size limit and the file system's free space."""
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY and file.tell() + need > limit:
        raise OSError(errno.EFBIG, os.strerror(errno.EFBIG))
    disk = os.fstatvfs(file.fileno())
    if (disk.f_bfree if os.geteuid() == 0 else disk.f_bavail) * disk.f_frsize < need:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
