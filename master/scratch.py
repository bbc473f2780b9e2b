"""The run's temporary folders (``master-*``: an extracted SSP when the extraction cache is
off, FMUs when it is off, the results of a run without an output folder), known to the
process while they exist.

``make(prefix)`` creates one (``tempfile.mkdtemp``, in ``$TMPDIR``), ``remove(path)``
removes it and forgets it; ``remove_all()`` removes those still there, for a process that
ends without running its clean-up (``auvtrack.interrupt.unstuck``: the main thread is stuck
inside an FMU's call and the process ends with ``os._exit``). A folder is removed with
``shutil.rmtree``, errors ignored; an FMU binary loaded from it stays mapped (Linux).
The set of folders is changed and copied under the interpreter lock alone, so
``remove_all`` needs no lock that a stuck main thread might hold.
"""
from __future__ import annotations

import shutil
import tempfile

_LIVE: set[str] = set()


def make(prefix: str) -> str:
    """A new temporary folder ``<prefix>XXXXXXXX``, known until ``remove``."""
    path = tempfile.mkdtemp(prefix=prefix)
    _LIVE.add(path)
    return path


def remove(path: str) -> None:
    """Remove the folder ``path`` (whatever it holds) and forget it."""
    shutil.rmtree(path, ignore_errors=True)
    _LIVE.discard(path)


def remove_all() -> None:
    """Remove every folder ``make`` made that is still there."""
    for path in list(_LIVE):
        remove(path)
