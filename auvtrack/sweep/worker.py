"""What runs inside a Dask worker process: one ``master.session.Session`` per system,
loaded on the worker's first run and reused (fmi2Reset) for every later one.

The system reaches a worker in one of two forms (``runner``):

* ``SystemFile``: the path of the .ssp archive on the worker's own machine and the
  fingerprint of its contents (``master.extracted.fingerprint``): workers of the local
  cluster open the client's file where it is, nothing is copied; a file that no longer has
  that fingerprint (rebuilt during the sweep) fails the run rather than run another system;
* bytes of the .ssp archive (scattered once to every worker) for the workers of another
  cluster (``--scheduler``), which need the same installation, not the same files. They
  are written into the Dask worker's own folder (``Worker.local_directory``), which Dask
  removes when the worker closes and purges when a killed worker left it.

A session's own temporary folder (its FMUs' unpacked model descriptions, or the whole
system when the per-user extraction cache is off) is in that folder too. Runs in one
process are serialised by a lock: a session is one set of FMU instances (start workers
with one thread, ``dask worker --nthreads 1``, to use every core).

At interpreter exit (``atexit``) a worker process that loaded a session closes its
sessions: it frees the instances and removes the extracted files; then it exits normally.
Workers of the local cluster ignore Ctrl-C, SIGTERM and SIGHUP (``QuietWorker``).
"""
from __future__ import annotations

import atexit
import hashlib
import logging
import os
import signal
import tempfile
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

from distributed import WorkerPlugin

from auvtrack.interrupt import QUIET

_LOCK = threading.Lock()
_SESSIONS: dict[tuple, object] = {}
_FILES: dict[str, Path] = {}
_TMP: tempfile.TemporaryDirectory | None = None
_HOOKED = False


@dataclass(frozen=True)
class SystemFile:
    """An .ssp archive the worker reads where it is (the client's machine's file)."""

    path: str
    fingerprint: str   # master.extracted.fingerprint of the archive when the sweep began


class QuietWorker(WorkerPlugin):
    """Makes a worker of the local cluster ignore Ctrl-C, SIGTERM and SIGHUP, which reach
    the whole process group: the client stops the sweep and closes the workers. Also a
    worker that the nanny restarts (it does not inherit the client's ignored signals)."""

    name = "auvtrack-quiet"

    def setup(self, worker) -> None:
        for s in QUIET:
            signal.signal(s, signal.SIG_IGN)
        # a heartbeat that meets the scheduler closing (Ctrl-C: the client closes the
        # cluster) is logged at ERROR with a traceback; what a sweep's user needs of a
        # worker's failures reaches them as the failed run's row
        logging.getLogger("distributed.worker").setLevel(logging.CRITICAL)


def run_task(ssp: SystemFile | bytes, digest: str, record: tuple[str, ...], spec: dict) -> dict:
    """Run one campaign run; return its row (never raises for a failed run).

    ``spec``: ``run_id``, ``parameters``, ``stop_time``, ``step``, ``algorithm``,
    ``metrics``. The row has ``status`` 'ok' or 'failed', ``message``, ``wall_time_s``
    (on the worker, including ``setup_s``: loading the session or waiting for its loading
    as the worker started, on its first run only, and waiting for another thread's run),
    ``worker`` (host:pid), ``session_runs`` (runs the session had done before) and the
    metrics.
    """
    from master import MasterError
    from auvtrack.sweep import metrics

    began = time.perf_counter()  # waiting for the session loading as the worker started too
    with _LOCK:
        row = {"run_id": spec["run_id"], "worker": f"{os.uname().nodename}:{os.getpid()}"}
        try:
            session = _session(ssp, digest, record)
            row["session_runs"] = session.runs
            row["setup_s"] = time.perf_counter() - began  # ~0 for a reused session
            result = session.run(spec["parameters"], stop_time=spec["stop_time"],
                                 step_size=spec["step"], algorithm=spec["algorithm"])
            row.update(metrics.compute(spec["metrics"], result.columns, result.parameters))
            row.update(status="ok", message="")
        except MasterError as e:
            row.update(status="failed", message=str(e))
        except Exception as e:  # a bug must not end the campaign either
            row.update(status="failed", message=f"internal error: {type(e).__name__}: {e}")
        row["wall_time_s"] = time.perf_counter() - began
        return row


WARM = "auvtrack-sweep-warm"  # the Dask configuration key of ``dask_setup``


def dask_setup(worker) -> None:
    """Dask's preload hook (the local cluster's workers are started with this module as
    their preload, ``runner._client``): when the configuration names the sweep's system
    (``WARM``: path, fingerprint, digest, record, step), load its session at once in a
    thread of the worker's own, and warm it up (``Session.warm_up``: one macro step, so that
    the first run pays no first-use imports), while the worker registers and the client
    submits the runs. The first run waits for it (the lock); a load that fails is left to
    that run to report."""
    import dask

    warm = dask.config.get(WARM, None)
    if not warm:
        return
    system = SystemFile(warm["path"], warm["fingerprint"])
    folder = Path(worker.local_directory)
    threading.Thread(target=_warm, name="auvtrack-sweep-warm", daemon=False,
                     args=(system, warm["digest"], tuple(warm["record"]), warm.get("step"),
                           folder)).start()


def _warm(system: SystemFile, digest: str, record: tuple[str, ...], step: float | None,
          folder: Path) -> None:
    with _LOCK:
        try:
            _session(system, digest, record, folder).warm_up(step)
        except Exception:  # the first run loads it again and reports why it fails
            pass


def _session(ssp: SystemFile | bytes, digest: str, record: tuple[str, ...],
             folder: Path | None = None):
    from master.session import Session

    key = (digest, record)
    session = _SESSIONS.get(key)
    if session is not None and not session.usable:  # after fmi2Fatal: a fresh set of instances
        _SESSIONS.pop(key).close()
        session = None
    if session is None:
        _hook_exit()
        folder = folder or _scratch()
        session = Session(_file(ssp, digest, folder), record=list(record), scratch=folder)
        _SESSIONS[key] = session
    return session


def _file(ssp: SystemFile | bytes, digest: str, folder: Path) -> Path:
    """The archive to open: the client's file (checked unchanged) or the bytes written once
    into this worker's scratch folder."""
    from master.errors import MasterError
    from master.extracted import fingerprint

    if isinstance(ssp, SystemFile):
        try:
            with zipfile.ZipFile(ssp.path) as archive:
                now = fingerprint(archive)
        except (OSError, zipfile.BadZipFile) as e:
            raise MasterError(f"{ssp.path}: cannot read the system: {e}") from None
        if now != ssp.fingerprint:
            raise MasterError(f"{ssp.path}: the system changed after the sweep began (rebuilt?); "
                              "run the sweep again")
        return Path(ssp.path)
    if digest not in _FILES:
        if hashlib.sha256(ssp).hexdigest() != digest:
            raise ValueError("the SSP bytes do not match their digest")
        path = folder / f"{digest[:16]}.ssp"
        path.write_bytes(ssp)
        _FILES[digest] = path
    return _FILES[digest]


def _scratch() -> Path:
    """This worker's folder for files: the Dask worker's local directory (removed by Dask
    when the worker closes, purged by Dask when a killed worker left it); outside a Dask
    worker (a direct call), a temporary folder removed by ``close_sessions``."""
    global _TMP
    try:
        from distributed import get_worker
        return Path(get_worker().local_directory)
    except ValueError:  # not in a worker
        if _TMP is None:
            _TMP = tempfile.TemporaryDirectory(prefix="auvtrack-sweep-", ignore_cleanup_errors=True)
        return Path(_TMP.name)


def close_sessions() -> None:
    """Free every session of this process and remove its files (never raises)."""
    global _TMP
    while _SESSIONS:
        _, session = _SESSIONS.popitem()
        try:
            session.close()
        except Exception:
            pass
    for path in _FILES.values():
        try:
            path.unlink(missing_ok=True)
        except OSError:
            pass
    _FILES.clear()
    if _TMP is not None:
        _TMP.cleanup()
        _TMP = None


def _hook_exit() -> None:
    global _HOOKED
    if not _HOOKED:
        atexit.register(close_sessions)
        _HOOKED = True
