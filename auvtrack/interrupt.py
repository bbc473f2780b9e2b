"""SIGINT, SIGTERM and SIGHUP end a command cleanly, whenever they come.

``install`` (the command line, in the main thread, as its first step) makes the three
raise ``KeyboardInterrupt`` and notes which came, so every clean-up written for Ctrl-C
runs: a run keeps its rows as ``results.incomplete.<ext>`` and removes its temporary
files, worker processes are stopped, a sweep writes its tables from the journal.
``received`` names the signal that stopped the command, ``exit_status`` is 128 + its
number. After the first of them, all three are ignored, so that none can cut the clean-up
short (SIGKILL still ends the process). SIGINT stays ignored when the command started with
it ignored (a background job of a shell: Ctrl-C in the terminal is not for it).

``ignore`` once the command has written its last byte: a signal after that changes nothing,
the command ends with its own status. ``deferred`` holds them back
while child processes are started (with the three blocked, inherited), and raises one that
came meanwhile when it ends.

``unstuck`` ends the process when a signal finds its main thread stuck in a C call (an FMU
that hangs in the master's process).
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from typing import Callable

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
QUIET = (signal.SIGINT, *STOP_SIGNALS)  # what child processes ignore: their parent stops them

_received: int | None = None
_noted: int | None = None  # a signal that came inside ``deferred``
_handled = 0  # how many times the main thread ran a handler of ours (``unstuck`` watches it)


def install() -> dict:
    """Make SIGINT (unless ignored), SIGTERM and SIGHUP raise KeyboardInterrupt (in the main
    thread; elsewhere nothing); the handlers they had, for ``restore``. Installing again
    while installed changes nothing (and forgets no signal)."""
    global _received
    if threading.current_thread() is not threading.main_thread():
        return {}
    previous = {}
    for s in QUIET:
        current = signal.getsignal(s)
        if current is _stop or (s == signal.SIGINT and current == signal.SIG_IGN):
            continue
        previous[s] = signal.signal(s, _stop)
    if previous:
        _received = None
    return previous


def restore(previous: dict) -> None:
    for s, handler in previous.items():
        signal.signal(s, handler)


def _stop(signum, frame) -> None:
    global _received, _handled
    _handled += 1
    if _received is None:
        _received = signum
    ignore()
    raise KeyboardInterrupt


def ignore() -> None:
    """Ignore the three from now on (in the main thread; elsewhere nothing)."""
    if threading.current_thread() is threading.main_thread():
        for s in QUIET:
            signal.signal(s, signal.SIG_IGN)


def _note(signum, frame) -> None:
    global _noted, _handled
    _handled += 1
    if _noted is None:
        _noted = signum


@contextlib.contextmanager
def deferred():
    """Start child processes inside (a Dask cluster): a signal that comes meanwhile is
    noted, not raised, so that the block is not cut short half way (a cluster half started,
    its processes then nobody's), and raised (as ``_stop`` does) when the block ends,
    instead of what the block raised. The three are blocked in this thread meanwhile, so
    the threads it starts and the processes those start inherit them blocked: a signal
    sent to the whole process group never reaches them (their parent stops them). Not
    SIG_IGN, which children would inherit too: a thread of this process that does not
    block them (a numerical library's, started earlier) would then take the signal and
    drop it."""
    global _noted
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _noted = None
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, QUIET)
    previous = {s: signal.signal(s, _note) for s in QUIET
                if signal.getsignal(s) not in (signal.SIG_IGN, None)}
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)   # one held back: noted now
        restore(previous)
        if _noted is not None:
            _stop(_noted, None)


def handled() -> None:
    """Tell CPython that no KeyboardInterrupt went unhandled. An ``exec`` of a string (as
    ``namedtuple``, ``dataclasses`` and ``attrs`` run while modules are imported) that a
    KeyboardInterrupt passes through notes it as unhandled (``_Py_UnhandledKeyboardInterrupt``,
    pythonrun.c), though the command then handles it, and Python would end the process by
    SIGINT at exit, whatever its status: a SIGTERM would end as SIGINT. Reset where CPython
    3.10 and 3.11 keep it (later versions keep it out of reach; nothing then)."""
    import ctypes
    try:
        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt").value = 0
    except (AttributeError, ValueError):
        pass


def received() -> signal.Signals:
    """The signal that interrupted the command: the one that came, else SIGINT (a
    KeyboardInterrupt raised by other means)."""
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
def unstuck(what: str, before_exit: Callable[[], object] | None = None):
    """While inside: a stop signal (SIGINT, SIGTERM, SIGHUP) that the main thread does not
    act on within ``GRACE_S`` ends the process anyway, with 128 + the signal and one line
    naming ``what`` (e.g. "an FMU call in this process"). Python acts on a signal only
    between the bytecodes of its main thread, so a C call that never returns there (an FMU
    that hangs in the master's process) would otherwise hold the signal for ever. A
    thread reads the signals from Python's wake-up file descriptor and waits for the main
    thread to run our handler (``_stop`` or ``_note``); if it has not within the grace, the
    process ends without its clean-up: only ``before_exit()`` runs, in that thread (e.g. the
    removal of the run's temporary folders; what it raises is ignored). Not whether the main
    thread's frame moves: a loop of Python that waits (a poll every 50 ms) shows the same
    frame at the same instruction from one turn to the next, and was taken for stuck.
    Nothing is done outside the main thread, or when a wake-up descriptor is already in
    use (e.g. an asyncio loop)."""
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
    done = threading.Event()
    handled = _handled  # handlers run before this block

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
            deadline = time.monotonic() + GRACE_S
            while not done.is_set() and time.monotonic() < deadline and _handled == handled:
                time.sleep(0.02)
            if done.is_set() or _handled != handled:
                continue  # the main thread ran our handler: it acts on the signal itself
            name = signal.Signals(number[0]).name
            os.write(2, f"auvtrack: interrupted by {name}; {what} did not return within "
                        f"{GRACE_S:g} s, so this process ends without its clean-up\n".encode())
            if before_exit is not None:
                try:
                    before_exit()
                except BaseException:  # noqa: BLE001 - the process ends all the same
                    pass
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
