"""SIGTERM and SIGHUP end a command the way Ctrl-C does.

``install`` (the command line, in the main thread) turns both into ``KeyboardInterrupt``,
so every clean-up written for Ctrl-C runs: a run keeps its rows as
``results.incomplete.<ext>`` and removes its temporary files, worker processes are
stopped, a sweep writes its tables from the journal. ``received`` names the signal that
stopped the command (SIGINT when it was Ctrl-C, also when an FMU handed an interrupt
back), ``exit_status`` is 128 + its number. After the first SIGTERM or SIGHUP further
ones are ignored, so that they cannot cut the clean-up short (SIGKILL still ends the
process).
"""
from __future__ import annotations

import signal
import threading

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
QUIET = (signal.SIGINT, *STOP_SIGNALS)  # what child processes ignore: their parent stops them

_received: int | None = None


def install() -> dict:
    """Make SIGTERM and SIGHUP raise KeyboardInterrupt (in the main thread; elsewhere
    nothing); the handlers they had, for ``restore``."""
    global _received
    if threading.current_thread() is not threading.main_thread():
        return {}
    _received = None
    return {s: signal.signal(s, _stop) for s in STOP_SIGNALS}


def restore(previous: dict) -> None:
    for s, handler in previous.items():
        signal.signal(s, handler)


def _stop(signum, frame) -> None:
    global _received
    if _received is None:
        _received = signum
    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    raise KeyboardInterrupt


def received() -> signal.Signals:
    """The signal that interrupted the command: SIGTERM or SIGHUP if one came, else SIGINT."""
    return signal.Signals(_received or signal.SIGINT)


def exit_status() -> int:
    return 128 + received()


def describe() -> str:
    """How the interruption is named to the user, e.g. 'SIGTERM' or 'SIGINT (Ctrl-C)'."""
    name = received().name
    return f"{name} (Ctrl-C)" if name == "SIGINT" else name
