"""A campaign as a user runs it (``auvtrack sweep CAMPAIGN --workers N``), this checkout
against others, interleaved, with where the time goes. Not a test.

    git worktree add --detach /work/wt-old 03d0e2e && (cd /work/wt-old && make build)
    .venv/bin/python benchmarks/campaign.py --baseline /work/wt-old [--rounds 3]
        [--campaign ssp/campaigns/example.toml] [--stop-time 60] [--workers 2]

Each checkout runs its own installation: ``CHECKOUT/.venv/bin/auvtrack sweep`` in the
checkout's folder (a checkout without a ``.venv``, e.g. a worktree of an earlier commit
of this branch, runs with this venv's Python and the checkout first on ``PYTHONPATH``) (so each builds, or finds built, its own paper scenario where its default
says), into a fresh output folder, checkouts alternating round after round (A B A B).
``--stop-time`` runs a copy of the campaign file with that stop time (for quick
iterations; the figures to quote are of the campaign as it is).

While a sweep runs, its journal (``OUT/runs.jsonl``, one line per finished run, written as
the client receives the run) and its standard output are watched every 10 ms, so the
breakdown needs nothing of the version measured beyond what every version writes:

* ``prepare``: from the command's start to its first output line (imports, the build or
  its cache, reading the system, checking the names; the cluster is not started yet);
* ``first start``: from the command's start to the first run starting on each worker
  (a run starts at its arrival in the journal less its ``wall_time_s``): the cluster's
  start-up and the first task reaching the worker;
* ``load``: the first run's ``setup_s`` on each worker (the session: extraction, loading,
  instantiation; ~0 where the worker loaded it before its first run began);
* ``ready``: from the command's start to the last worker having its session (its first
  run's start plus its ``setup_s``): when every core can simulate;
* ``per run``: the median ``wall_time_s`` of the runs after each worker's first;
* ``idle``: per worker, the time between its first run's start and its last run's end in
  which it ran nothing (waiting for a task, the result's trip);
* ``tail``: from the last run's arrival to the command's exit (tables, plots, closing
  the cluster);
* ``running``: the runs' own time (``wall_time_s`` less ``setup_s``) summed over the runs
  and divided by the workers: what the command would take if it did nothing but run;
  ``not running`` is the rest (``total`` less it);
* ``cpu``: user + system time of the command and every process it started (the
  workers), which moves less with the machine's other load than wall time does.

Printed per checkout: the medians over the rounds (and min, max) and, per figure, the ratio
to the first checkout's (this one). The runs' tables of every checkout and round are
compared with the first (every column but ``run_id``, ``wall_time_s``, ``worker``; NaN
equals NaN): "results identical" or the first difference.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
VARIES = ("run_id", "wall_time_s", "worker")  # columns that differ between any two sweeps
POLL_S = 0.01


def campaign_copy(campaign: Path, stop_time: float | None, folder: Path) -> Path:
    """``campaign`` itself, or a copy with ``stop_time`` (a relative ``ssp`` path made
    absolute, the copy living elsewhere)."""
    if stop_time is None:
        return campaign.resolve()
    text = campaign.read_text()
    text, n = re.subn(r"(?m)^stop_time\s*=\s*[0-9.eE+-]+", f"stop_time = {stop_time!r}", text)
    if n != 1:
        sys.exit(f"{campaign}: no single 'stop_time = ...' line to replace")

    def absolute(m: re.Match) -> str:
        value = m.group(2)
        if value in ("paper", "paper_ekf") or Path(value).is_absolute():
            return m.group(0)
        return f'{m.group(1)}"{(campaign.parent / value).resolve()}"'

    text = re.sub(r'(?m)^(ssp\s*=\s*)"([^"]*)"', absolute, text)
    path = folder / campaign.name
    path.write_text(text)
    return path


def sweep(checkout: Path, campaign: Path, out: Path, workers: int) -> dict:
    """One ``auvtrack sweep`` of ``checkout``, watched; its figures (seconds)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    own = checkout / ".venv" / "bin" / "auvtrack"
    if own.is_file():
        cmd = [str(own)]
    else:  # a worktree of this branch without a venv of its own: this venv, its packages first
        cmd = [sys.executable, "-m", "auvtrack"]
        env["PYTHONPATH"] = str(checkout)
    cmd += ["sweep", str(campaign), "--workers", str(workers), "--out", str(out), "--no-progress"]
    journal = out / "runs.jsonl"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    arrived: list[float] = []            # when each journal line was first seen
    first_line = None
    with tempfile.TemporaryFile("w+") as stdout:
        began = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=checkout, env=env, stdout=stdout,
                                stderr=subprocess.PIPE, text=True)
        size = 0
        while proc.poll() is None:
            now = time.perf_counter()
            if first_line is None and os.fstat(stdout.fileno()).st_size:
                first_line = now
            if journal.is_file():
                data = journal.read_bytes()
                if len(data) > size:
                    arrived += [now] * data[size:].count(b"\n")
                    size = len(data)
            time.sleep(POLL_S)
        ended = time.perf_counter()
        err = proc.stderr.read()
        stdout.seek(0)
        text = stdout.read()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        sys.exit(f"{checkout}: {' '.join(cmd)}: exit {proc.returncode}: {err.strip()[-800:]}")
    rows = [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]
    arrived += [ended] * (len(rows) - len(arrived))     # lines written in the last poll
    f = figures(rows, [t - began for t in arrived], ended - began,
                (first_line or ended) - began, text)
    f["cpu"] = cpu
    return f


def figures(rows: list[dict], arrived: list[float], total: float, prepare: float,
            text: str) -> dict:
    by_worker: dict[str, list[tuple[float, float, dict]]] = {}
    for row, at in zip(rows, arrived):
        by_worker.setdefault(row["worker"], []).append((at - row["wall_time_s"], at, row))
    firsts, loads, ready, later, idle = [], [], [], [], []
    for runs in by_worker.values():
        runs.sort(key=lambda r: r[0])
        firsts.append(runs[0][0])
        loads.append(runs[0][2].get("setup_s", math.nan))
        ready.append(runs[0][0] + runs[0][2].get("setup_s", 0.0))
        later += [r[2]["wall_time_s"] for r in runs[1:]]
        busy = sum(r[1] - r[0] for r in runs)
        idle.append(max(runs[-1][1] - runs[0][0] - busy, 0.0))
    simulating = sum(r["wall_time_s"] - r.get("setup_s", 0.0) for r in rows) / len(by_worker)
    return {"total": total, "prepare": prepare, "first start": max(firsts), "ready": max(ready),
            "load": statistics.median(loads), "per run": statistics.median(later) if later else math.nan,
            "running": simulating, "not running": total - simulating,
            "idle": sum(idle) / len(idle), "tail": total - max(arrived),
            "workers": len(by_worker), "runs": len(rows), "stdout": text}


def table(out: Path) -> list[dict]:
    import pyarrow.parquet as pq

    path = out / "runs.parquet"
    if not path.is_file():
        import csv
        return list(csv.DictReader(open(out / "runs.csv", encoding="utf-8")))
    return pq.read_table(path).to_pylist()


def same(a: list[dict], b: list[dict]) -> str:
    """'' when the two runs' tables agree (but for what varies between sweeps)."""
    if len(a) != len(b):
        return f"{len(a)} against {len(b)} rows"
    for ra, rb in zip(a, b):
        for key in ra:
            if key in VARIES:
                continue
            x, y = ra[key], rb.get(key)
            if not (x == y or (isinstance(x, float) and isinstance(y, float)
                               and math.isnan(x) and math.isnan(y))):
                return f"row {ra.get('index')}: {key} {x!r} against {y!r}"
    return ""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--baseline", type=Path, action="append", default=[],
                   help="another checkout with its own .venv (repeatable)")
    p.add_argument("--campaign", type=Path, default=HERE / "ssp" / "campaigns" / "example.toml")
    p.add_argument("--stop-time", type=float, help="run a copy of the campaign with this stop time")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds (3)")
    p.add_argument("--keep", type=Path, help="keep the output folders here")
    a = p.parse_args()
    checkouts = [HERE, *(c.resolve() for c in a.baseline)]
    results: dict[Path, list[dict]] = {c: [] for c in checkouts}
    with tempfile.TemporaryDirectory(prefix="campaign_bench_", dir=a.keep) as tmp:
        folder = Path(tmp)
        campaign = campaign_copy(a.campaign, a.stop_time, folder)
        reference = None
        for r in range(a.rounds):
            for c in checkouts:
                out = folder / f"out_{r}_{checkouts.index(c)}"
                load = os.getloadavg()[0]
                f = sweep(c, campaign, out, a.workers)
                f["load"] = load
                results[c].append(f)
                rows = table(out)
                if reference is None:
                    reference = rows
                diff = same(reference, rows)
                print(f"round {r + 1} {c.name}: {f['total']:.1f} s, {f['runs']} runs on "
                      f"{f['workers']} workers (load average before {load:.1f}); "
                      + ("results identical" if not diff else f"RESULTS DIFFER: {diff}"),
                      flush=True)
    keys = ("total", "cpu", "running", "not running", "prepare", "first start", "load", "ready",
            "per run", "idle", "tail")
    print(f"\n{a.campaign.name}{f', stop time {a.stop_time:g} s' if a.stop_time else ''}, "
          f"{a.workers} workers, {a.rounds} rounds; medians [min, max] in s; ratio to "
          f"{checkouts[0].name}")
    base = {k: statistics.median(f[k] for f in results[checkouts[0]]) for k in keys}
    for c in checkouts:
        parts = []
        for k in keys:
            v = [f[k] for f in results[c]]
            m = statistics.median(v)
            ratio = f", x{m / base[k]:.2f}" if c != checkouts[0] and base[k] else ""
            parts.append(f"{k} {m:.2f} [{min(v):.2f}, {max(v):.2f}]{ratio}")
        print(f"  {c.name}: " + "; ".join(parts))
    for c in checkouts[1:]:
        pairs = [f0["total"] / f1["total"] for f0, f1 in zip(results[checkouts[0]], results[c])]
        print(f"{checkouts[0].name} / {c.name}, whole command: ratio of medians "
              f"{base['total'] / statistics.median(f['total'] for f in results[c]):.3f}, "
              f"per round {', '.join(f'{x:.3f}' for x in pairs)}")


if __name__ == "__main__":
    main()
