"""The process's handlers of the stop signals, set again after an FMU's start-up calls.

An FMU in the master's process may install its own handlers of SIGINT, SIGTERM or SIGHUP
(or ignore them) when its library is loaded or in its start-up calls: runtimes embedded in
FMUs do (a JVM, an interpreter, a tool's licence client). Python keeps its own record of
its handlers and does not notice: the signals then never reach the handlers of the program
that runs the master (``auvtrack run``'s, which stop the run cleanly), and a run that is
Ctrl-C'ed, or sent SIGTERM by ``timeout`` or a scheduler, goes on as if nothing came (only
SIGKILL ended it). ``reassert`` sets Python's handlers again at the operating system's
level; the master calls it after loading an FMU into its process and after each of its
start-up calls (fmi2Instantiate to fmi2ExitInitializationMode). A few system calls, not on
the stepping path: a handler an FMU installs later, in a step, is not undone.
"""
from __future__ import annotations

import signal
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def reassert() -> None:
    """Install Python's handler of each stop signal again (only the main thread can; a
    handler Python did not install, ``getsignal`` None, is left as it is)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for s in STOP_SIGNALS:
        handler = signal.getsignal(s)
        if handler is not None:
            try:
                signal.signal(s, handler)
            except (OSError, ValueError):  # pragma: no cover - nothing else to do
                pass
