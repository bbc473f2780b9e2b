"""The master's process ended by an FMU's ``exit()`` is an error, not a success.

An FMU in the master's process may call C's ``exit`` (some generated FMUs do on a fatal
error). That ends the process without Python's finalization: the run looked like a success
(exit status 0, nothing printed, no results file). ``exit_guard.c`` registers a C exit
handler that, while armed, writes one line naming the cause and ends the process with
status 1 (or the FMU's own status when it gave one). The master arms it while an FMU is
loaded in its process (``arm``/``disarm``, counted); Python's own exit disarms it first
(an ``atexit`` callback: Python runs those before C's exit handlers). Without a C compiler
(``master.native``) there is no guard.
"""
from __future__ import annotations

import atexit
import ctypes
import os
import sys
from pathlib import Path

SOURCE = Path(__file__).with_name("exit_guard.c")
_loaded: list = []   # [library or None], looked up once per process
_armed = 0


def _library():
    if not _loaded:
        from master import native  # noqa: PLC0415 - only when an FMU is loaded here
        lib = native.library(SOURCE)
        if lib is not None:
            lib.exit_guard_arm.argtypes = [ctypes.c_char_p]
            lib.exit_guard_arm.restype = ctypes.c_int
            lib.exit_guard_disarm.argtypes = []
            lib.exit_guard_disarm.restype = None
            atexit.register(lib.exit_guard_disarm)
        _loaded.append(lib)
    return _loaded[0]


PROGRAM: str | None = None   # the name the line starts with (a command sets its own)


def _program() -> str:
    if PROGRAM:
        return PROGRAM
    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    return name if name and not name.endswith(".py") and name != "-c" else "python"


def arm() -> None:
    """An FMU is loaded in this process (until ``disarm``)."""
    global _armed
    lib = _library()
    _armed += 1
    if lib is not None and _armed == 1:
        lib.exit_guard_arm(f"{_program()}: error: an FMU in this process ended it by calling "
                           "exit() during the run; the run did not finish (run the FMUs in "
                           "worker processes, --parallel COMP, to see which one)".encode())


def disarm() -> None:
    """That FMU is unloaded."""
    global _armed
    _armed = max(0, _armed - 1)
    if _armed == 0 and _loaded and _loaded[0] is not None:
        _loaded[0].exit_guard_disarm()
