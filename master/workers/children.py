"""Child processes watched, waited for and stopped without ``subprocess.Popen``'s lock.

``Popen.poll`` and ``Popen.wait`` take a lock (``_waitpid_lock``) and release it in a
``finally``. A KeyboardInterrupt that a signal handler raises between the acquisition and
that ``try`` (CPython runs the handlers after each call returns) leaves the lock held, and
every later blocking ``Popen.wait`` then waits for it for ever. Measured here: a loop that
polled a child, 200 SIGTERMs raising KeyboardInterrupt, the lock left held 27 times. A
master that polls its workers while it waits for them, and whose stop signals raise
KeyboardInterrupt (``auvtrack.interrupt``), then hung in its clean-up, once in a few full
test runs.

These look with ``os.waitid(..., WNOWAIT)``, which takes no lock and reaps nothing; then
``Popen.poll`` (which does not block on the lock) reaps the child when it can, so its
``returncode`` is set as usual. Where ``os.waitid`` is missing, ``Popen``'s own calls. A
wait with a time limit sleeps on the child's pidfd (``os.pidfd_open``, Linux 5.3), which
wakes it as the child ends; without one it polls, every 1, 2, 4 ... 50 ms (a worker that
ends 30 ms after it was asked to was seen up to 32 ms late).
"""
from __future__ import annotations

import os
import select
import signal
import subprocess
import time
from contextlib import contextmanager

_WAITID = getattr(os, "waitid", None)
_PIDFD_OPEN = getattr(os, "pidfd_open", None)


def _peek(process: subprocess.Popen, block: bool):
    """The child's wait status without reaping it: ``os.waitid``'s result (None: still
    running); False when it was reaped already."""
    flags = os.WEXITED | os.WNOWAIT | (0 if block else os.WNOHANG)
    try:
        return _WAITID(os.P_PID, process.pid, flags)
    except ChildProcessError:
        return False


def running(process: subprocess.Popen) -> bool:
    """Whether ``process`` has not ended yet (one that ended but was not reaped has ended)."""
    if process.returncode is not None:
        return False
    if _WAITID is None:
        return process.poll() is None
    return _peek(process, block=False) is None


def _kill_group(process: subprocess.Popen) -> None:
    """SIGKILL to the process group that ``process`` leads (started with
    ``start_new_session``): what it left there (an FMU's forked children) ends with it.
    Only while ``process`` is not reaped: until then no other group can have its id."""
    if process.returncode is None:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def wait(process: subprocess.Popen, timeout: float | None = None,
         group: bool = False) -> int | None:
    """Wait at most ``timeout`` s (None: until it ends) for ``process`` to end; its
    ``returncode`` (negative: the signal that ended it), None when it still runs or its
    status is lost. ``group``: once it has ended, and before it is reaped, the rest of the
    process group it leads is killed (``_kill_group``)."""
    if _WAITID is None:
        try:
            return process.wait(timeout)
        except subprocess.TimeoutExpired:
            return None
    deadline = None if timeout is None else time.monotonic() + timeout
    delay = 0.001
    with _exit_watch(process) as ended:
        while process.returncode is None:
            status = _peek(process, block=deadline is None)
            if status is False:
                break
            if status is not None:
                if group:
                    _kill_group(process)
                process.poll()  # reaps it (unless the lock is held: the status stays known)
                if process.returncode is None:
                    killed = status.si_code in (os.CLD_KILLED, os.CLD_DUMPED)
                    return -status.si_status if killed else status.si_status
                break
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            if ended is not None:  # wakes as the child ends
                select.select([ended], [], [], left)
            else:
                time.sleep(delay)
                delay = min(2 * delay, 0.05)
    return process.returncode


@contextmanager
def _exit_watch(process: subprocess.Popen):
    """A file descriptor that becomes readable when ``process`` ends (Linux's pidfd; it
    reaps nothing), or None where there is none (then ``wait`` polls)."""
    fd = None
    if _PIDFD_OPEN is not None and process.returncode is None:
        try:
            fd = _PIDFD_OPEN(process.pid)
        except OSError:  # an old kernel, or the child reaped already (then waitid says so)
            fd = None
    try:
        yield fd
    finally:
        if fd is not None:
            os.close(fd)


def kill(process: subprocess.Popen, group: bool = False) -> None:
    """End ``process`` now (SIGKILL) and wait for it; nothing if it ended already.
    ``group``: with the rest of the process group it leads (``_kill_group``), also when it
    had ended but was not reaped yet."""
    if group and _WAITID is not None:
        _kill_group(process)
    elif running(process):
        try:
            os.kill(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    wait(process)
