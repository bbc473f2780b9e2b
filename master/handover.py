"""Does a worker process pay for itself? (``master.remote``'s fallback to the master's
process.)

A worker's FMU steps while the master does the rest of the macro step, then the master
waits for it (``RemoteFmu.join``). Per window of ``WINDOW`` macro steps the master
measures its wall time W and the time it spent waiting, J; the worker clocks the time it
spent in its steps, B. Stepping that FMU in the master's process would have cost about
(W - J) + B: the master's own work plus the FMU's steps, without any hand-over. On a
machine with a core for each process W is about the larger of the two plus a
microsecond per hand-over; on a busy machine the two processes wait for a core in turn
and W grows beyond the sum. When W >= RATIO * ((W - J) + B) in ``WINDOWS`` windows in
a row, the worker does not pay.
"""

from __future__ import annotations

import time
from typing import Callable

WINDOW = 500   # macro steps per measurement (about 50 ms of the paper run on a quiet machine)
WINDOWS = 2    # windows in a row in which the worker did not pay
RATIO = 1.0


class Watch:
    """``joined`` after every step; ``busy()`` reads the worker's clock (seconds), ``clock``
    the master's."""

    def __init__(self, busy: Callable[[], float], clock: Callable[[], float] = time.perf_counter):
        self._busy, self._clock = busy, clock
        self._began: float | None = None
        self._busy_then = 0.0
        self._steps = 0
        self._waited = 0.0
        self._bad = 0
        self.windows: list[tuple[float, float, float]] = []  # (W, J, B) of each window

    def joined(self, waited: float) -> bool:
        """The master waited ``waited`` s for this step; True: the worker does not pay."""
        now = self._clock()
        if self._began is None:  # the first window starts after the first step
            self._began, self._busy_then = now, self._busy()
            return False
        self._waited += waited
        self._steps += 1
        if self._steps < WINDOW:
            return False
        busy = self._busy()
        wall, worker = now - self._began, busy - self._busy_then
        self.windows.append((wall, self._waited, worker))
        paid = wall < RATIO * (wall - self._waited + worker)
        self._bad = 0 if paid else self._bad + 1
        self._began, self._busy_then, self._steps, self._waited = now, busy, 0, 0.0
        return self._bad >= WINDOWS
