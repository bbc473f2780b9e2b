"""Campaign throughput on Dask (1 vs 2 workers) and per-run overhead with instance reuse
against a fresh process per run. Not a test; run it on a quiet machine:

    .venv/bin/python benchmarks/sweep_bench.py [--runs 24] [--stop-time 120] [--build-dir DIR]

1. Throughput: a LocalCluster with N workers (one thread each), every worker warmed by one
   run (its session loaded), then RUNS paper runs of STOP_TIME s (different sonar seeds)
   through ``auvtrack.sweep.worker.run_task``, the sweep's own task; runs per second.
   Also the whole ``run_campaign`` (cluster start-up included) for the same runs.
2. Per-run overhead: a run of 1 s (10 steps) repeated in one ``master.session.Session``
   (fmi2Reset between runs) against the same run in a fresh Python process each time
   (load, extract, instantiate, run, exit), and ``auvtrack run`` in a fresh process.
"""
from __future__ import annotations

import argparse
import hashlib
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def warm_throughput(ssp: Path, workers: int, runs: int, stop_time: float) -> float:
    from dask.distributed import Client, LocalCluster, wait

    from auvtrack.sweep import metrics, worker

    data = ssp.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    names = list(metrics.TRACKING)
    record = tuple(metrics.recorded_variables(names))

    def spec(seed, stop):
        return {"run_id": str(seed), "parameters": {"Sonar.seed": seed}, "stop_time": stop,
                "step": 0.1, "algorithm": "jacobi", "metrics": names}

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None,
                           silence_logs=logging.CRITICAL)
    client = Client(cluster)
    try:
        f = client.scatter(data, broadcast=True)
        addresses = list(client.scheduler_info(n_workers=-1)["workers"])
        warm = [client.submit(worker.run_task, f, digest, record, spec(1000 + i, 1.0),
                              workers=[a], pure=False) for i, a in enumerate(addresses)]
        wait(warm)
        cpu0 = sum(client.run(time.process_time).values())
        began = time.perf_counter()
        rows = client.gather([client.submit(worker.run_task, f, digest, record,
                                            spec(seed, stop_time), pure=False)
                              for seed in range(1, runs + 1)])
        elapsed = time.perf_counter() - began
        cpu = sum(client.run(time.process_time).values()) - cpu0
        assert all(r["status"] == "ok" for r in rows), rows
    finally:
        client.close()
        cluster.close()
    # CPU the workers got per second of wall time: below `workers` when other processes
    # of the machine take cores (the speed-up cannot exceed what the workers got)
    print(f"  {workers} worker(s): {runs} runs in {elapsed:.2f} s, worker CPU {cpu / runs:.3f} s per "
          f"run, {cpu / elapsed:.2f} cores used by the workers")
    return runs / elapsed


def campaign_wall(ssp: Path, workers: int, runs: int, stop_time: float) -> float:
    from auvtrack.sweep import load_campaign, run_campaign

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(f'[campaign]\nssp = "{ssp}"\nstop_time = {stop_time}\n'
                        f'[seeds]\nvariables = ["Sonar.seed"]\nrange = [1, {runs}]\n')
        began = time.perf_counter()
        run_campaign(load_campaign(path), Path(tmp) / "out", workers=workers, progress=False,
                     plots=False, log=lambda *a: None)
        return time.perf_counter() - began


FRESH = """
import os, sys, time
sys.path.insert(0, {root!r})
from master.session import Session
s = Session({ssp!r})
s.run({{"Sonar.seed": 1}}, stop_time=1.0)
s.close()
"""


def overhead(ssp: Path, repeats: int) -> dict[str, float]:
    from master.session import Session

    with Session(ssp) as s:
        s.run(stop_time=1.0)
        times = []
        for i in range(repeats * 4):
            t = time.perf_counter()
            s.run({"Sonar.seed": i + 1}, stop_time=1.0)
            times.append(time.perf_counter() - t)
        steps_only = []
        for i in range(repeats):  # what the 10 steps themselves cost: 1000 steps / 100
            t = time.perf_counter()
            s.run({"Sonar.seed": 1}, stop_time=100.0)
            steps_only.append((time.perf_counter() - t) / 100.0)
    fresh = []
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", FRESH.format(root=str(ROOT), ssp=str(ssp))],
                       check=True)
        fresh.append(time.perf_counter() - t)
    cli = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", str(ssp), "--stop-time",
                            "1", "--no-report", "--no-progress", "--out", tmp], check=True,
                           cwd=ROOT, capture_output=True)
            cli.append(time.perf_counter() - t)
    return {"reuse": statistics.median(times), "steps": statistics.median(steps_only),
            "fresh": statistics.median(fresh), "cli": statistics.median(cli)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=24)
    p.add_argument("--stop-time", type=float, default=120.0)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--build-dir", type=Path, default=Path(tempfile.gettempdir()) / "sweep_bench_build")
    a = p.parse_args()
    from auvtrack.build import build

    ssp = build(a.build_dir)
    print(f"machine: {os.cpu_count()} cores; {a.runs} runs of {a.stop_time:g} s at 0.1 s "
          f"(paper system)")
    rates = {n: warm_throughput(ssp, n, a.runs, a.stop_time) for n in (1, 2)}
    for n, r in rates.items():
        print(f"throughput, {n} worker(s), warm: {r:.2f} runs/s ({1 / r:.2f} s per run)")
    print(f"speed-up 2 vs 1 workers: {rates[2] / rates[1]:.2f}x (target >= 1.8x)")
    walls = {n: campaign_wall(ssp, n, a.runs, a.stop_time) for n in (1, 2)}
    print(f"whole run_campaign incl. cluster start-up: 1 worker {walls[1]:.1f} s, "
          f"2 workers {walls[2]:.1f} s ({walls[1] / walls[2]:.2f}x)")
    o = overhead(ssp, a.repeats)
    print(f"per run of 1 s (10 steps): reused session {o['reuse'] * 1e3:.1f} ms "
          f"(of which the 10 steps ~{o['steps'] * 1e3:.1f} ms: overhead "
          f"{(o['reuse'] - o['steps']) * 1e3:.1f} ms); fresh process {o['fresh']:.2f} s; "
          f"fresh `auvtrack run` {o['cli']:.2f} s")
    print(f"overhead ratio fresh / reused: {(o['fresh'] - o['steps']) / max(o['reuse'] - o['steps'], 1e-9):.0f}x")


if __name__ == "__main__":
    main()
