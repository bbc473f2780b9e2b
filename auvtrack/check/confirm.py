"""Independent confirmation of a failed ``FMU state``, ``reset`` or ``two instances`` (the
findings where the check's own call sequence could be at fault): the same calls made a
second way, by ``auvtrack.check.by_hand`` (fmpy's classes driven by hand in a fresh process),
whose verdict is added to the finding: "confirmed by fmpy's FMU2Slave in a fresh process
(...)" keeps it an error; "not confirmed ..." makes it a warning (``rules``: "not
confirmed")."""
from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from auvtrack.check import child, crash
from auvtrack.check.by_hand import CHECKS, MARK, class_name
from auvtrack.check.report import ERROR, FAIL, Result
from auvtrack.check.rules import severity_of

CONFIRMED = tuple(CHECKS)   # the checks whose failures are confirmed


def by_hand(path: Path, check: str, interface: str, steps: int, timeout: float,
            version: str) -> tuple[bool | None, str]:
    """(True: the second way fails too, False: it does not, None: it could not tell; what it
    saw): N steps of the default experiment's step size, as the check (co-simulation), or
    its output points (Model Exchange)."""
    with tempfile.TemporaryDirectory(prefix="auvtrack_byhand_") as work:
        cmd = [sys.executable, "-m", "auvtrack.check.by_hand", path, "--check", check,
               "--interface", interface, "--steps", steps, "--work", work]
        stdout, stderr, code = child.run(cmd, timeout)
    if code is None:   # the same calls hang: that reproduces a hang (and fails anything)
        return True, f"no answer within {timeout:g} s (the FMU hangs there too)"
    if code < 0:
        return True, (f"the FMU crashed the process ({child.signal_name(code)})"
                      f"{crash.where(stderr, version)}")
    line = next((x for x in reversed(stdout.splitlines()) if x.startswith(MARK)), None)
    if line is None:
        return None, f"it ended with status {code}: {(stderr.strip().splitlines() or [''])[-1]}"
    said = json.loads(line[len(MARK):])
    return said["failed"], said["detail"]


def confirmed(result: Result, path: Path, check: str, interface: str, steps: int,
              timeout: float, version: str) -> Result:
    """``result`` (a failure of ``check``, an error) with the verdict of the second way."""
    if result.status != FAIL or result.severity != ERROR or check not in CONFIRMED:
        return result
    how = f"fmpy's {class_name(version, interface)} driven by hand in a fresh process"
    failed, saw = by_hand(path, check, interface, steps, timeout, version)
    if failed:
        return replace(result, detail=f"{result.detail}; confirmed by {how}: {saw}")
    severity, rule = severity_of("not confirmed", version)
    why = "could not tell" if failed is None else "does not reproduce it"
    return replace(result, detail=f"{result.detail}; not confirmed: {how} {why} ({saw})",
                   severity=severity, rule=f"{rule}; {result.rule}")
