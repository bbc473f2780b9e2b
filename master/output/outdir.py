"""An output folder written by one run at a time.

``FolderLock(folder)`` creates the folder when needed and takes an exclusive ``flock`` on
the folder itself (no lock file is left behind). While one process holds it, another
process's claim is refused with a ``MasterError`` naming the folder. The lock belongs to
the thread that took it: claiming a folder this thread holds already only counts
(``auvtrack run`` holds its output folder around ``simulate``, whose recorder claims it
again); another thread's claim is refused as another process's is (two ``simulate`` calls
in two threads of a script into one folder: the second removed the first one's partial
results, which then failed with a FileNotFoundError, and the folder's run.json could
describe one run and results.csv another). The kernel
drops the lock when its process ends, however it ends, so a killed run leaves no stale
lock; whoever holds the lock may remove the temporary files a killed run left. A folder
the lock created is removed again when the last claim ends and it is still empty: a run
that fails before writing anything leaves nothing. On a file system without ``flock``
the folder is written without the lock.
"""

from __future__ import annotations

import fcntl
import os
import threading
from pathlib import Path

from master.errors import MasterError

_HELD: dict[str, list] = {}  # real path -> [file descriptor or None, claims, thread ident]
_GUARD = threading.Lock()    # _HELD's entries are made and dropped one thread at a time


class FolderLock:
    """One claim of ``folder`` (``acquire``/``release``, or ``with``)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self._key: str | None = None
        self._created = False

    def __enter__(self) -> "FolderLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire(self) -> None:
        """Claim the folder (creating it); MasterError when another process holds it."""
        if self._key is not None:
            return
        created = not os.path.lexists(self.folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise MasterError(f"cannot create the output folder {self.folder}: "
                              f"{e.strerror or e}") from None
        key = os.path.realpath(self.folder)
        with _GUARD:
            held = _HELD.get(key)
            if held is not None and held[2] != threading.get_ident():
                if created:
                    _remove_if_empty(self.folder)
                raise MasterError(_in_use(self.folder))
            if held is None:
                try:
                    fd = _lock(self.folder)
                except BaseException:
                    if created:
                        _remove_if_empty(self.folder)
                    raise
                held = _HELD[key] = [fd, 0, threading.get_ident()]
            held[1] += 1
        self._key, self._created = key, created

    def release(self) -> None:
        """End this claim (again: nothing); the last one unlocks the folder."""
        key, self._key = self._key, None
        if key is None:
            return
        with _GUARD:  # unlocked before another thread may claim the folder
            held = _HELD[key]
            held[1] -= 1
            if held[1]:
                return
            del _HELD[key]
            if self._created:
                _remove_if_empty(self.folder)
            if held[0] is not None:
                os.close(held[0])


def _lock(folder: Path) -> int | None:
    """A descriptor of ``folder`` holding its exclusive flock (None: no flock here)."""
    for _ in range(3):
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise MasterError(_in_use(folder)) from None
        except OSError:  # a file system without flock
            os.close(fd)
            return None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(folder))
        except OSError:
            same = False
        if same:  # still the folder of that name (not removed and made again meanwhile)
            return fd
        os.close(fd)
        folder.mkdir(parents=True, exist_ok=True)
    raise MasterError(f"output folder {folder} keeps being replaced by another process")


def _in_use(folder: Path) -> str:
    return (f"output folder {folder} is in use by another run (it holds the folder's lock); "
            "wait for that run to end or choose another folder")


def _remove_if_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:
        pass
