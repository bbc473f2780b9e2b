"""SIGTERM and SIGHUP end a command the way Ctrl-C does.

``install`` (the command line, in the main thread) turns both into ``KeyboardInterrupt``,
so every clean-up written for Ctrl-C runs: a run keeps its rows as
``results.incomplete.<ext>`` and removes its temporary files, worker processes are
stopped, a sweep writes its tables from the journal. ``received`` names the signal that
stopped the command (SIGINT when it was Ctrl-C, also when an FMU handed an interrupt
back), ``exit_status`` is 128 + its number. After the first SIGTERM or SIGHUP further
ones are ignored, so that they cannot cut the clean-up short (SIGKILL still ends the
process). ``unstuck`` ends the process when a signal finds its main thread stuck in a C
call (an FMU that hangs in the master's process).
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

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


# --- a signal while this process is stuck inside a C call -----------------------------------

GRACE_S = 5.0  # how long a signal may wait for the main thread before the process ends


@contextlib.contextmanager
def unstuck(what: str):
    """While inside: a stop signal (SIGINT, SIGTERM, SIGHUP) that the main thread does not
    act on within ``GRACE_S`` ends the process anyway, with 128 + the signal and one line
    naming ``what`` (e.g. "an FMU call in this process"). Python acts on a signal only
    between the bytecodes of its main thread, so a C call that never returns there (an FMU
    that hangs in the master's process) would otherwise hold the signal for ever. A
    thread reads the signals from Python's wake-up file descriptor and watches whether the
    main thread's Python frame moves; the process then ends without its clean-up (worker
    processes end with it; temporary files stay). Nothing is done outside the main thread,
    or when a wake-up descriptor is already in use (e.g. an asyncio loop)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    read, write = os.pipe()
    os.set_blocking(write, False)
    try:
        previous = signal.set_wakeup_fd(write, warn_on_full_buffer=False)
    except (ValueError, OSError):
        previous = None
    if previous is None or previous != -1:
        if previous is not None:
            signal.set_wakeup_fd(previous)
        os.close(read)
        os.close(write)
        yield
        return
    main = threading.main_thread().ident
    done = threading.Event()

    def position():
        frame = sys._current_frames().get(main)
        return None if frame is None else (id(frame), frame.f_lasti)

    def watch() -> None:
        while True:
            try:
                number = os.read(read, 1)
            except OSError:
                return
            if done.is_set() or not number:
                return
            if number[0] not in QUIET:
                continue
            before, deadline = position(), time.monotonic() + GRACE_S
            while not done.is_set() and time.monotonic() < deadline and position() == before:
                time.sleep(0.02)
            if done.is_set() or position() != before:
                continue  # the main thread runs: it acts on the signal itself
            name = signal.Signals(number[0]).name
            os.write(2, f"auvtrack: interrupted by {name}; {what} did not return within "
                        f"{GRACE_S:g} s, so this process ends without its clean-up\n".encode())
            os._exit(128 + number[0])

    thread = threading.Thread(target=watch, name="auvtrack-unstuck", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        signal.set_wakeup_fd(-1)
        os.close(write)  # the watcher's read returns
        thread.join(1.0)
        os.close(read)
