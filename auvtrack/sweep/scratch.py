"""The sweep's scratch folder: one temporary folder that the client owns and removes.

Everything a sweep on the local cluster writes outside its output folder goes in it:
Dask's scratch space (its workers' folders and lock files), and, as the local workers'
``TMPDIR``, whatever a worker makes (its session's folder). The client removes it when the
sweep ends, however it ends (done, Ctrl-C, a failure; a worker killed in the middle leaves
its files in it). The folder is ``$TMPDIR/auvtrack-sweep-XXXXXXXX``, marked by a file
``.auvtrack-sweep`` and locked by the client while it runs (``master.output.outdir``'s
``flock`` on the folder itself, which the kernel drops however the process ends): a sweep
whose client was killed (SIGKILL, a crash) cannot remove its folder, so every sweep first
removes the marked folders of its user that no process holds and whose client process is
gone (the mark names it: where ``flock`` is not available the process alone decides).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from master.errors import MasterError
from master.output.outdir import FolderLock

PREFIX = "auvtrack-sweep-"
MARK = ".auvtrack-sweep"
_LIVE: set[str] = set()  # the scratch folders of this process's sweeps


@contextmanager
def scratch_folder():
    """A new scratch folder (``Path``), locked while the ``with`` lasts, then removed."""
    purge_stale()
    path = Path(tempfile.mkdtemp(prefix=PREFIX))
    (path / MARK).write_text(f"{os.getpid()}\n")
    lock = FolderLock(path)
    lock.acquire()
    _LIVE.add(str(path))
    try:
        yield path
    finally:
        _LIVE.discard(str(path))
        shutil.rmtree(path, ignore_errors=True)
        lock.release()


def purge_stale(folder: Path | None = None) -> list[Path]:
    """Remove the scratch folders in ``folder`` (default: the temporary folder) that a
    sweep of this user left and no process holds; the folders removed."""
    removed = []
    root = Path(folder or tempfile.gettempdir())
    for path in root.glob(f"{PREFIX}*"):
        try:
            if (str(path) in _LIVE or path.stat().st_uid != os.getuid()
                    or _alive(int((path / MARK).read_text().strip() or 0))):
                continue
        except (OSError, ValueError):  # no mark (not ours), or not readable
            continue
        lock = FolderLock(path)
        try:
            lock.acquire()
        except MasterError:  # a running sweep's
            continue
        try:
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
        finally:
            lock.release()
    return removed


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process of that number
        return True
    return True
