"""Running a campaign on Dask: a LocalCluster (one worker process per core) or a scheduler.

The client names the system to the local cluster's workers (the .ssp archive's path and
fingerprint: they open it where it is) or sends it once to another cluster's (the .ssp
bytes, broadcast to every worker), submits one task per run that has not finished in an
earlier sweep of the same folder, and writes each row to the journal as it arrives
(``store``). Workers keep one ``master.session.Session`` each (``worker``): per-run cost is
the run, not the FMUs' start-up. Once the last row is in, the cluster closes in the
background while the client writes the tables and figures.
"""
from __future__ import annotations

import hashlib
import io
import logging
import math
import os
import tempfile
import threading
import time
import zipfile
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

from auvtrack.sweep import metrics as _metrics
from auvtrack.sweep.campaign import Campaign, CampaignError
from auvtrack.sweep.store import RunStore
from master.errors import MasterError


@dataclass
class SweepResult:
    out_dir: Path
    runs_path: Path
    aggregate_path: Path
    total: int
    skipped: int          # finished in an earlier sweep
    ran: int              # finished in this sweep
    ok: int               # runs in the table that completed (this sweep and earlier ones)
    failed: int           # runs in the table that failed
    wall_time_s: float
    workers: int
    plots: list[Path]


def resolve_ssp(campaign: Campaign, build_dir: Path | None) -> Path:
    """The campaign's system: a built scenario variant (default: paper) or a path."""
    from auvtrack import scenario

    if campaign.ssp is None or campaign.ssp in scenario.VARIANTS:
        from auvtrack.build import build, ssp_path
        return ssp_path(build(build_dir).parent, campaign.ssp or "paper")
    path = Path(campaign.ssp)
    if not path.is_absolute():
        path = campaign.path.parent / path
    if not path.exists():
        raise CampaignError(f"{campaign.path}: [campaign] ssp {campaign.ssp!r}: no such file "
                            f"({path}); or a built scenario: {', '.join(scenario.VARIANTS)}")
    return path


def pack_ssp(path: Path) -> bytes:
    """The system as .ssp archive bytes (an archive as it is; a folder or .ssd zipped)."""
    path = Path(path)
    if path.is_file() and path.suffix.lower() != ".ssd":
        return path.read_bytes()
    folder, ssd = (path, path / "SystemStructure.ssd") if path.is_dir() else (path.parent, path)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(folder.rglob("*")):
            if f.is_file() and (f.suffix.lower() != ".ssd" or f == ssd):
                zf.write(f, "SystemStructure.ssd" if f == ssd else f.relative_to(folder).as_posix())
    return buf.getvalue()


def check_names(ssp: Path, names: list[str], variables: list[str],
                values=None, fit=None) -> None:
    """Refuse, before any run, parameter names the system ``ssp`` (a .ssp, a .ssd or a
    folder) does not have or cannot set, values (``values``: name -> the values the runs
    give it, or a function returning them) that are not of the variable's type or out of
    its range, and metric variables it does not have (reads the model descriptions only).
    ``fit(types)``, called with the parameters' FMI types (name -> "Real", "Integer", ...)
    before the values are taken, may fit the campaign's values to them."""
    from master import MasterError
    from master.fmi.model import ModelCache
    from master.run.parameters import (integer_range, not_settable_reason, parse_value,
                                       resolve_name)
    from master.ssp.flatten import flatten
    from master.ssp.package import open_source
    from master.ssp.ssd import load_ssd

    with tempfile.TemporaryDirectory(prefix="auvtrack-check-", ignore_cleanup_errors=True) as tmp:
        work = Path(tmp)
        source = open_source(ssp, work)
        system = flatten(load_ssd(source))
        cache = ModelCache(work / "fmus")
        models = [cache.load(c.path, source.display(c.path)) for c in system.components]
        found = {}
        for name in names:
            i, var = resolve_name(name, system, models, f"parameter '{name}'")
            reason = not_settable_reason(var, models[i].fmi_version)
            if reason:
                raise MasterError(f"parameter '{name}' cannot be set ({reason})")
            found[name] = (var, integer_range(models[i], var))
        if fit is not None:
            fit({name: var.type for name, (var, _) in found.items()})
        given = (values() if callable(values) else values) or {}
        for name, (var, limits) in found.items():
            for value in given.get(name, ()):
                try:  # as the worker's session converts it (``master.session``)
                    parse_value(str(value), var.type, limits)
                except ValueError as e:
                    raise MasterError(f"parameter '{name}' = {value!r}: {e}") from None
        for name in variables:
            resolve_name(name, system, models, f"metric variable '{name}'")


def distinct_values(specs) -> dict[str, list]:
    """Parameter name -> the distinct values the runs ``specs`` give it (1 and True apart)."""
    seen: dict[str, dict] = {}
    for spec in specs:
        for name, value in spec.parameters.items():
            seen.setdefault(name, {}).setdefault((type(value), value), value)
    return {name: list(values.values()) for name, values in seen.items()}


def system_file(ssp: Path, ssp_bytes: bytes, scratch: Path):
    """What the local cluster's workers open: ``ssp`` itself when it is an archive, else the
    packed bytes written into the sweep's scratch folder; with the archive's fingerprint."""
    from master.extracted import fingerprint
    from auvtrack.sweep.worker import SystemFile

    with zipfile.ZipFile(io.BytesIO(ssp_bytes)) as archive:
        contents = fingerprint(archive)
    path = Path(ssp)
    if not (path.is_file() and path.suffix.lower() != ".ssd"):
        path = scratch / "system.ssp"
        path.write_bytes(ssp_bytes)
    return SystemFile(str(path.resolve()), contents)


@contextmanager
def _scratch_space():
    """The sweep's scratch folder (``scratch``), also Dask's scratch space (its workers'
    local folders and lock files) and the local workers' TMPDIR, so that what a worker
    stopped in the middle of a run leaves goes with it."""
    import dask

    from auvtrack.sweep.scratch import scratch_folder
    with scratch_folder() as tmp, dask.config.set({"temporary-directory": str(tmp)}):
        # inherited by the worker processes (Dask's own environment settings come too late
        # for them: their temporary folder is chosen while they start)
        given = os.environ.get("TMPDIR")
        os.environ["TMPDIR"] = str(tmp)
        try:
            yield tmp
        finally:
            if given is None:
                os.environ.pop("TMPDIR", None)
            else:
                os.environ["TMPDIR"] = given


def _client(workers: int | None, scheduler: str | None, warm: dict | None = None):
    import dask
    from dask.distributed import Client, LocalCluster

    from auvtrack.interrupt import deferred
    from auvtrack.sweep.worker import WARM, QuietWorker

    # the client's set-up waits in distributed's ``sync``, where an interrupt makes
    # distributed 2026.11 log a NameError (see _submit): a signal meanwhile is deferred
    cluster = client = None
    if scheduler:
        try:
            with deferred():
                client = Client(scheduler, timeout="20s")
        except BaseException:
            if client is not None:
                client.close()
            raise
        return client, None

    # Ctrl-C in a terminal, and SIGTERM or SIGHUP sent to the process group (timeout,
    # Slurm), reach every process of the group: the workers start with them blocked
    # (inherited; and ignored once QuietWorker has set them up), and the client alone stops
    # the sweep and closes them; one that comes while the cluster starts is raised once it
    # has started, and the client and the cluster closed;
    # the workers' statistical profiler (a thread sampling every task's stack every 10 ms,
    # for the dashboard, which a sweep does not show) off: it costs a run a few per cent;
    # each worker loads the system's session as it starts (worker.dask_setup), while the
    # others start and the client submits the runs
    config = {"distributed.worker.profile.enabled": False}
    if warm:
        config.update({"distributed.worker.preload": ["auvtrack.sweep.worker"], WARM: warm})
    try:
        with deferred(), dask.config.set(config):
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, silence_logs=logging.ERROR,
                                   # its HTTP server (/health, even without a dashboard) on a
                                   # free loopback port: the default 8787 may be taken
                                   dashboard_address="127.0.0.1:0")
            client = Client(cluster)
            client.register_plugin(QuietWorker())
    except BaseException:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        raise
    return client, cluster


def run_campaign(campaign: Campaign, out_dir: Path, *, workers: int | None = None,
                 scheduler: str | None = None, build_dir: Path | None = None,
                 progress: bool = True, retry_failed: bool = False, fmt: str | None = None,
                 plots: bool = True, log=print) -> SweepResult:
    """Run every run of ``campaign`` not yet finished in ``out_dir``; write the tables.

    A run whose FMU fails is recorded as failed with the master's message; Ctrl-C
    (KeyboardInterrupt) stops the sweep after writing the tables of what finished, then
    raises ``master.errors.Interrupted`` saying so.
    """
    began = time.perf_counter()
    metric_names = campaign.metrics or list(_metrics.TRACKING)
    try:
        _metrics.check(metric_names)
    except _metrics.MetricError as e:
        raise CampaignError(f"{campaign.path}: [campaign] {e}") from None
    plot_metrics = campaign.plots if campaign.plots is not None else [
        m for m in _metrics.DEFAULT_PLOTS if m in metric_names]
    metric_columns = _metrics.columns_of(metric_names)
    bad = [p for p in plot_metrics if p not in metric_columns]
    if bad:
        raise CampaignError(f"{campaign.path}: [campaign] plots: {', '.join(bad)} not among the metrics")
    record = tuple(_metrics.recorded_variables(metric_names))
    ssp = resolve_ssp(campaign, build_dir)
    ssp_bytes = pack_ssp(ssp)
    digest = hashlib.sha256(ssp_bytes).hexdigest()
    specs = []

    def fit(types: dict[str, str]) -> None:  # the values fitted to the types, then the runs
        campaign.fit_types(types)
        specs.extend(campaign.runs(digest))
    try:
        check_names(ssp, campaign.parameter_names, list(record),
                    lambda: distinct_values(specs), fit=fit)
    except MasterError as e:
        raise MasterError(f"{campaign.path}: {e}") from None
    store = RunStore(out_dir, campaign, specs, metric_columns)
    finished = store.finished(retry_failed)
    pending = [s for s in specs if s.run_id not in finished]
    fmt = fmt or campaign.format
    log(f"campaign {campaign.name}: {len(specs)} runs ({len(specs) - len(pending)} finished "
        f"earlier) of {ssp}")
    n_workers = 0
    ran = 0
    interrupted = False
    figures = []
    # unwound last: the cluster's closing joined, then the scratch folder removed
    with ExitStack() as stack:
        try:
            if pending:
                scratch = stack.enter_context(_scratch_space())
                system = ssp_bytes if scheduler else system_file(ssp, ssp_bytes, scratch)
                ran, n_workers = _submit(pending, system, digest, record, campaign,
                                         metric_names, store, workers, scheduler, progress,
                                         len(specs), stack)
        except KeyboardInterrupt:
            interrupted = True
            store.reload()  # the journal is the record: a run may have reached it just now
        finally:
            runs_path = store.write_runs(fmt)
            aggregate = store.aggregate()
            aggregate_path = store.write_aggregate(aggregate)
        rows = store.table_rows()
        if interrupted:
            from master.errors import Interrupted
            raise Interrupted(f"{len(rows)} of {len(specs)} runs finished, kept in {runs_path} "
                              f"(journal {store.journal}); the same command runs the rest")
        if plots:
            from auvtrack.sweep.figures import write_figures
            figures = write_figures(rows, aggregate, campaign, plot_metrics, out_dir)
    return SweepResult(Path(out_dir), runs_path, aggregate_path, len(specs),
                       len(specs) - len(pending), ran,
                       sum(r["status"] == "ok" for r in rows),
                       sum(r["status"] == "failed" for r in rows),
                       time.perf_counter() - began, n_workers, figures)


def _submit(pending, system, digest, record, campaign, metric_names, store, workers,
            scheduler, progress, total, stack: ExitStack) -> tuple[int, int]:
    """Run the pending runs; each row to the journal as it comes. Once all are in, the
    client and the cluster close in a thread that ``stack`` joins when it unwinds (after
    the tables and figures); after an interruption or a failure they close before this
    returns."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    from auvtrack.sweep.worker import run_task

    warm = None
    if not isinstance(system, bytes):
        warm = {"path": system.path, "fingerprint": system.fingerprint, "digest": digest,
                "record": list(record), "step": campaign.step}
    client, cluster = _client(workers, scheduler, warm)
    futures = []
    bar = None
    ran = 0
    done = False
    try:
        from auvtrack.interrupt import deferred
        with deferred():  # distributed's sync (see _client)
            n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        if isinstance(system, bytes):  # another cluster's workers: the bytes, once to each
            system = client.scatter(system, broadcast=True, hash=False)
        by_key = {}
        for spec in pending:
            task = {"run_id": spec.run_id, "parameters": spec.parameters,
                    "stop_time": campaign.stop_time, "step": campaign.step,
                    "algorithm": campaign.algorithm, "metrics": metric_names}
            f = client.submit(run_task, system, digest, record, task, pure=False)
            futures.append(f)
            by_key[f.key] = spec
        bar = tqdm(total=total, initial=total - len(pending), unit="run", desc="sweep",
                   disable=None if progress else True, mininterval=0.5)
        # the results come with the futures, fetched by the client's own thread: this
        # thread then only waits on a condition, where a stop signal's exception may come
        # at any moment. (``Future.result()`` waits in distributed's ``sync``, which a
        # KeyboardInterrupt at the wrong moment makes log a NameError from its cancel
        # callback, its ``future`` not yet bound: distributed 2026.11, seen once in CI as
        # a traceback on the stderr of an interrupted sweep)
        for f, result in as_completed(futures, with_results=True, raise_errors=False):
            spec = by_key[f.key]
            row = result
            if f.status != "finished":  # the worker died (KilledWorker), or lost the task
                error = result[1] if isinstance(result, tuple) else result
                row = {"run_id": spec.run_id, "status": "failed", "wall_time_s": math.nan,
                       "message": f"the worker failed: {type(error).__name__}: {error}"}
            store.add(row)
            ran += 1
            bar.update(1)
            f.release()
        done = True
        return ran, n_workers
    finally:
        if bar is not None:
            bar.close()
        if done:
            stack.callback(_Closing(client, cluster).join)
        else:
            _close(client, cluster, futures)


def _close(client, cluster, futures=()) -> None:
    try:
        client.cancel([f for f in futures if not f.done()])
    except Exception:
        pass
    client.close()
    if cluster is not None:
        cluster.close()


class _Closing(threading.Thread):
    """The client and the cluster closing in the background (the workers end their
    sessions and exit while the client writes the tables); ``join`` waits for it and
    raises what closing raised."""

    def __init__(self, client, cluster):
        super().__init__(name="auvtrack-sweep-close")
        self._args = (client, cluster)
        self._error: BaseException | None = None
        self.start()

    def run(self) -> None:
        try:
            _close(*self._args)
        except BaseException as e:
            self._error = e

    def join(self, timeout=None) -> None:
        interrupted = None
        while self.is_alive():
            try:
                super().join(timeout)
            except KeyboardInterrupt as e:  # a stop signal: the workers still close first
                interrupted = e
            if timeout is not None:
                break
        if interrupted is not None:
            raise interrupted
        if self._error is not None:
            raise self._error
