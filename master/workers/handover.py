"""Does a worker process pay for itself? (``master.workers.remote``'s fallback to the master's
process.)

A worker's FMU steps while the master does the rest of the macro step; it pays only when
the two really run at once, each on a core of its own. That is judged twice:

* **At the instantiation** (``Usage``): the cores that other processes kept busy since
  the worker was started (/proc/stat, less this process's and the worker's CPU time).
  More than ``BUSY_CORES``: no core is to spare for the worker.
* **While stepping** (``Watch``), per window of ``WINDOW_S`` seconds (at least ``WINDOW_STEPS``
  macro steps): the master measures its wall time W and the time it spent waiting for
  the worker, J; the worker clocks the time it spent in its steps, B. Stepping that FMU
  in the master's process would have cost about (W - J) + B, the master's own work plus
  the FMU's steps without any hand-over. On a machine with a core for each process W is
  about the larger of the two plus a microsecond per hand-over; when they wait for cores
  in turn W grows beyond the sum. That misses what matters most on a busy machine,
  though: one process alone gets a larger share of the cores than each of two, and needs
  no wake-ups (measured under two CPU-bound processes on 2 cores: W below the estimate,
  yet the worker made the run 1.5 times slower). So a window is also bad when tasks
  waited for a CPU in more than ``STALL`` of it (Linux's pressure stall information,
  /proc/pressure/cpu). ``WINDOWS`` bad windows in a row: the worker does not pay.
"""

from __future__ import annotations

import os
import re
import time
from typing import Callable

WINDOW_S = 0.05   # seconds per window
WINDOW_STEPS = 20  # ... and at least this many macro steps
WINDOWS = 2       # bad windows in a row
RATIO = 1.0
STALL = 0.1       # share of a window in which some task waited for a CPU
BUSY_CORES = 0.5  # cores other processes kept busy during the start-up

_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
_fds: dict[str, int] = {}


def _read(path: str) -> bytes | None:
    """The file's content (read through a descriptor kept open), None if unreadable."""
    try:
        if path not in _fds:
            _fds[path] = os.open(path, os.O_RDONLY)
        return os.pread(_fds[path], 4096, 0)
    except OSError:
        return None


def cpu_stall() -> float | None:
    """Seconds for which some task of this machine waited for a CPU since it started
    (``some ... total``, microseconds in /proc/pressure/cpu); None without that file."""
    data = _read("/proc/pressure/cpu")
    found = re.search(rb"^some .*total=(\d+)", data, re.M) if data else None
    return int(found[1]) * 1e-6 if found else None


def machine_busy() -> float | None:
    """CPU seconds all processes of this machine used since it started (/proc/stat)."""
    data = _read("/proc/stat")
    if not data or not data.startswith(b"cpu "):
        return None
    ticks = [int(x) for x in data.split(b"\n", 1)[0].split()[1:]]
    idle = ticks[3] + (ticks[4] if len(ticks) > 4 else 0)  # idle, iowait
    guest = sum(ticks[8:10])  # guest time is counted in user time too
    return (sum(ticks) - idle - guest) / _TICK


def process_cpu(pid: int) -> float | None:
    """CPU seconds process ``pid`` used (user and system, /proc/PID/stat)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / _TICK
    except (OSError, IndexError, ValueError):
        return None


class Usage:
    """The cores that processes other than this one and ``pid`` kept busy since it was
    made (None where /proc is not there)."""

    def __init__(self):
        self._began, self._machine, self._own = time.perf_counter(), machine_busy(), time.process_time()

    def others(self, pid: int) -> float | None:
        machine, worker = machine_busy(), process_cpu(pid)
        elapsed = time.perf_counter() - self._began
        if None in (machine, worker, self._machine) or elapsed < 0.1:
            return None
        own = time.process_time() - self._own
        return max(0.0, machine - self._machine - own - worker) / elapsed


class Watch:
    """``joined`` after every step; ``busy()`` reads the worker's clock (seconds), ``clock``
    the master's, ``stall()`` the machine's CPU stall clock (seconds, or None)."""

    def __init__(self, busy: Callable[[], float], clock: Callable[[], float] = time.perf_counter,
                 stall: Callable[[], float | None] = cpu_stall):
        self._busy, self._clock, self._stall = busy, clock, stall
        self._began: float | None = None
        self._busy_then = 0.0
        self._stall_then: float | None = None
        self._steps = 0
        self._waited = 0.0
        self._bad = 0
        self.windows: list[tuple] = []  # (W, J, B, stalled share or None) of each window

    def joined(self, waited: float) -> bool:
        """The master waited ``waited`` s for this step; True: the worker does not pay."""
        now = self._clock()
        if self._began is None:  # the first window starts after the first step
            self._began, self._busy_then, self._stall_then = now, self._busy(), self._stall()
            return False
        self._waited += waited
        self._steps += 1
        if self._steps < WINDOW_STEPS or now - self._began < WINDOW_S:
            return False
        busy, stall = self._busy(), self._stall()
        wall, worker = now - self._began, busy - self._busy_then
        stalled = (stall - self._stall_then) / wall if None not in (stall, self._stall_then) else None
        self.windows.append((wall, self._waited, worker, stalled))
        paid = wall < RATIO * (wall - self._waited + worker) and (stalled or 0.0) < STALL
        self._bad = 0 if paid else self._bad + 1
        self._began, self._busy_then, self._stall_then = now, busy, stall
        self._steps, self._waited = 0, 0.0
        return self._bad >= WINDOWS
