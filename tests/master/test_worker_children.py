"""Worker processes watched and stopped without ``subprocess.Popen``'s lock
(``master.workers.children``).

A KeyboardInterrupt raised by a signal handler inside ``Popen.poll`` can leave Popen's
``_waitpid_lock`` held (CPython runs handlers after each call; measured: 27 of 200 SIGTERMs
to a polling loop), and a clean-up that then waits through ``Popen.wait`` waits for ever:
the master that "did not end" after a signal in full test runs. These tests hold the lock
as such an interrupt leaves it (Popen's private attribute, on purpose) and check that
nothing of ours waits for it."""
from __future__ import annotations

import signal
import subprocess
import sys
import threading

import pytest

from master.workers import children
from master.workers.remote import RemoteFmu


def returns_within(seconds: float, action) -> None:
    thread = threading.Thread(target=action, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"{action.__qualname__} did not return within {seconds:g} s"


@pytest.fixture
def locked_child():
    """A child process whose Popen lock is held, as an interrupted ``poll`` leaves it."""
    proc = subprocess.Popen([sys.executable, "-c", "import sys, time; time.sleep(float(sys.argv[1]))",
                             "60"])
    proc._waitpid_lock.acquire()
    yield proc
    proc._waitpid_lock.release()
    proc.kill()
    proc.wait()


def test_kill_and_wait_need_no_popen_lock(locked_child):
    assert children.running(locked_child)
    assert children.wait(locked_child, 0.05) is None            # a timeout: still running
    returns_within(10, lambda: children.kill(locked_child))
    assert not children.running(locked_child)                   # ended, though not reaped
    assert children.wait(locked_child, 1) == -signal.SIGKILL    # its status, read again


def test_wait_gives_the_exit_code_and_reaps():
    proc = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    assert children.wait(proc) == 3
    assert proc.returncode == 3                                 # reaped by Popen as usual
    assert not children.running(proc)
    children.kill(proc)                                         # nothing left to do


@pytest.mark.parametrize("stop", ["close", "kill"])
def test_a_worker_stops_though_popens_lock_is_held(stop):
    fmu = RemoteFmu("X")
    process = fmu._process
    process._waitpid_lock.acquire()
    try:
        returns_within(15, getattr(fmu, stop))
        assert not children.running(process)
    finally:
        process._waitpid_lock.release()
        process.kill()
        process.wait()


def test_a_timed_wait_wakes_as_the_child_ends(monkeypatch):
    if children._PIDFD_OPEN is None:
        pytest.skip("no os.pidfd_open (Linux 5.3, Python 3.9)")
    naps = []
    monkeypatch.setattr(children.time, "sleep", naps.append)
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.2)"])
    assert children.wait(proc, 30.0) == 0
    assert naps == []  # woken by the child's pidfd: no polling (1, 2, 4 ... 50 ms naps)
    assert children.wait(subprocess.Popen([sys.executable, "-c", "pass"]), None) == 0
