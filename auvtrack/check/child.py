"""The child processes of ``auvtrack check`` (the check process, the by-hand confirmation,
the C host): each in a process group of its own, so that a timeout, a crash or this
process being interrupted ends the child and everything it started (``killpg``), and the
folders the caller made for it are then removed by the caller (``tempfile`` context
managers around ``run``)."""
from __future__ import annotations

import os
import signal
import subprocess


def run(cmd, timeout: float | None, **kwargs) -> tuple[str, str, int | None]:
    """(stdout, stderr, exit status; None when it did not end within ``timeout`` s, after
    its process group was killed). Text mode; an exception here (KeyboardInterrupt, the
    SystemExit of a SIGTERM) kills the group before it propagates."""
    proc = subprocess.Popen(list(map(str, cmd)), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, errors="replace",
                            start_new_session=True, **kwargs)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
        return stdout, stderr, proc.returncode
    except subprocess.TimeoutExpired:
        _kill(proc)
        stdout, stderr = proc.communicate()
        return stdout or "", stderr or "", None
    except BaseException:
        _kill(proc)
        proc.communicate()
        raise


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def signal_name(code: int) -> str:
    """SIGSEGV and the like, of a negative exit status."""
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"
