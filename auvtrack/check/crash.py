"""Where a child process of ``auvtrack check`` crashed: the FMI call, from the Python stack
that ``faulthandler`` prints on a fatal signal (the child enables it, see
``auvtrack.check.fmu_probe``), e.g. ``in fmi2GetFMUstate``; and the C library's own last
words before it, e.g. ``free(): corrupted unsorted chunks``.
"""
from __future__ import annotations

import re

_FRAME = re.compile(r'^\s+File "(?P<file>[^"]+)", line \d+ in (?P<function>\w+)')
_FATAL = "Fatal Python error:"
# fmpy's and the master's FMI classes: their method names are FMI's, bar the prefix
_FMI_FILES = re.compile(r"/fmpy/(fmi1|fmi2|fmi3)\.py$|/master/fmi/\w+\.py$")
PREFIX = {"1.0": "fmi", "2.0": "fmi2", "3.0": "fmi3"}


def crashed_call(stderr: str, version: str | None) -> str | None:
    """The FMI function the process was in when it crashed (None when the stack does not
    show one): the innermost frame of fmpy's or the master's FMI classes that is not a
    private helper (fmpy's ``_call``), named as the FMU's standard does."""
    lines = stderr.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(_FATAL)), None)
    if start is None:
        return None
    for line in lines[start + 1:]:
        frame = _FRAME.match(line)
        if frame is None:
            continue
        if _FMI_FILES.search(frame["file"]) and not frame["function"].startswith("_"):
            name = frame["function"]
            if re.match(r"fmi[123]?[A-Z]", name):   # already an FMI name
                return name
            return PREFIX.get(version or "2.0", "fmi2") + name[:1].upper() + name[1:]
    return None


def last_words(stderr: str) -> str | None:
    """The last line printed before the Python stack that is not a log line ("[...]"), e.g.
    the C library's ``free(): invalid pointer``."""
    lines = stderr.splitlines()
    end = next((i for i, line in enumerate(lines) if line.startswith(_FATAL)), len(lines))
    said = [line for line in lines[:end] if line.strip() and not line.startswith("[")
            and not line.startswith("{")]
    return said[-1].strip() if said else None


def where(stderr: str, version: str | None) -> str:
    """' in fmi2DoStep: free(): invalid pointer' and the like ('' when nothing is known)."""
    call = crashed_call(stderr, version)
    words = last_words(stderr)
    return (f" in {call}" if call else "") + (f": {words}" if words else "")
