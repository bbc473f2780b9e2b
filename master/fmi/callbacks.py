"""FMI 2.0 callback functions for fmpy instances, each owner with its own log sink.

fmpy's native logger proxy (it formats the printf-style messages) keeps one process-wide
target, so the whole process uses ONE logger function, which dispatches each message by the
instance's ``componentEnvironment`` to the sink that owns the instance; a message of an
instance that is not ours (or of an FMU that passes no environment of ours) is printed as
fmpy's default logger does (``[ERROR] ...``). Within ``absorbing()`` every message this
thread receives is dropped: a call the master makes of its own accord (a status probe),
whose answer, e.g. ``FMI function not supported``, the user need not see.
"""
from __future__ import annotations

import itertools
import threading
import weakref
from contextlib import contextmanager
from ctypes import byref
from typing import Protocol

from fmpy import calloc, free
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)


class LogSink(Protocol):
    def add(self, instance_name: bytes | None, status: int, message: bytes | None) -> None: ...


_SINKS: "weakref.WeakValueDictionary[int, LogSink]" = weakref.WeakValueDictionary()
_NEXT_KEY = itertools.count(1)


_QUIET = threading.local()  # depth of this thread's absorbing() blocks


@contextmanager
def absorbing():
    """Drop every FMU log message this thread receives meanwhile (``absorbed``)."""
    depth = getattr(_QUIET, "depth", 0)
    _QUIET.depth = depth + 1
    try:
        yield
    finally:
        _QUIET.depth = depth


def absorbed() -> bool:
    """Whether this thread is inside ``absorbing()``."""
    return getattr(_QUIET, "depth", 0) > 0


def _dispatch(env, instance_name, status, category, message) -> None:
    if absorbed():
        return
    sink = _SINKS.get(env)
    if sink is None:
        printLogMessage(env, instance_name, status, category, message)
    else:
        sink.add(instance_name, status, message)


_DISPATCH = fmi2CallbackLoggerTYPE(_dispatch)


def callbacks_for(sink: LogSink) -> fmi2CallbackFunctions:
    """Callbacks whose log messages go to ``sink.add``; keep both alive while in use."""
    key = next(_NEXT_KEY)
    _SINKS[key] = sink
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _DISPATCH
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = key
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(callbacks))
    except Exception:  # pragma: no cover - fmpy without its native helper
        pass
    return callbacks
