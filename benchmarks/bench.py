"""Performance benchmark of the master against its floors and other masters (issue 7).

Run from the repository root (not a test; nothing here is asserted):

    .venv/bin/python benchmarks/bench.py --quick      # smoke run, about a minute
    .venv/bin/python benchmarks/bench.py              # the figures of docs/performance.md
    .venv/bin/python benchmarks/bench.py --memory     # also the 24 h Parquet memory check
    .venv/bin/python benchmarks/bench.py --only busy  # the default against --serial, busy machine

Another version of the master on the same FMUs (a, a0, as, a0s run again with another
checkout's ``master`` and ``auvtrack`` packages, interleaved; ratios ours/theirs):

    git worktree add --detach /tmp/base COMMIT
    .venv/bin/python benchmarks/bench.py --only paper --baseline-master /tmp/base

Every measurement runs in a fresh process (``--worker``), the variants interleaved and
repeated; medians with min and max are printed. The variants on the paper scenario:

  a   our master, the ``auvtrack run`` path (``auvtrack.cli.main``), default recording (CSV);
      by default the paper's Estimator FMU runs in a worker process of its own (its SSD
      annotation, on a machine with 2 or more cores), stepping in parallel with the others
  a0  the same without recording (``--record-every`` beyond the run: first and last row only)
  as  a with ``--serial``: every FMU in the master's process, one after the other
  a0s a0 with ``--serial``
  b   the same FMUs stepped by a bare hand-written fmpy Jacobi loop (the FMI floor)
  c   the components called directly in Python, no FMI (the computation floor)
  d   OSP libcosim (libcosimpy) on the same .ssp
  e   FMPy's ``simulate_ssp`` on the same .ssp

Each worker imports this checkout's packages (its folder first on sys.path and on
PYTHONPATH, which the master's FMU worker processes inherit), or another checkout's for
``--baseline-master``; the parent checks where ``master`` and ``auvtrack`` came from.

Loop time is the simulation loop only (after instantiation and initialization); start-up
is process start to the first step; memory is the process's peak RSS. Against another
master, each round's ratio is also given in CPU time of the master's process over the loop
(``time.process_time``): for the ``--serial`` variants that is all the loop's work, and it
moves less than wall time when other processes share the cores (for a and a0 it leaves
out the Estimator's worker).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent


# ------------------------------------------------------------------------------------------
# workers (each in its own process; print one JSON line)
# ------------------------------------------------------------------------------------------

def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _children_peak_mb() -> float:
    """Peak RSS of the largest finished child process (the master's FMU workers)."""
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


class _Clock:
    """A progress bar stand-in for master.simulate: notes when the loop starts and ends."""

    def __init__(self):
        self.loop_start = self.first_step = self.loop_end = None

    def factory(self, total):
        self.loop_start = time.perf_counter()
        self.loop_start_wall = time.time()
        self.cpu_start = time.process_time()
        return self

    def update(self, n):
        self.loop_end = time.perf_counter()
        self.cpu_end = time.process_time()

    def close(self):
        pass


class _Moves:
    """Notes when the master moves a worker's FMU into its own process (master.workers.remote; at
    the instantiation, before the loop's clock starts: a time below zero)."""

    def __init__(self):
        import logging

        self.at = None
        handler = logging.Handler(logging.INFO)
        handler.emit = lambda record: (self.at is None and "in the master's process"
                                       in record.getMessage()
                                       and setattr(self, "at", time.perf_counter()))
        logging.getLogger("master").addHandler(handler)
        logging.getLogger("master").setLevel(logging.INFO)


def worker_master(spec: dict) -> dict:
    """(a) and (a0): ``auvtrack run SSP`` in this process, its progress bar replaced by a clock."""
    clock = _Clock()
    moves = _Moves()
    args = ["run", spec["ssp"], "--out", spec["out"], "--no-report", "--no-progress",
            "--stop-time", repr(spec["stop"])]
    if not spec.get("record", True):
        args += ["--record-every", str(10 ** 9)]
    if spec.get("format"):
        args += ["--format", spec["format"]]
    if spec.get("serial"):
        args += ["--serial"]
    if spec.get("api"):  # master.simulate directly (no claims, no results reading afterwards)
        from master import simulate
        simulate(spec["ssp"], spec["out"], stop_time=spec["stop"], progress=clock.factory,
                 record_every=1 if spec.get("record", True) else 10 ** 9,
                 results_format=spec.get("format") or "csv", warn=lambda m: None,
                 parallel=() if spec.get("serial") else None)
        peak = _peak_mb()
    else:
        import auvtrack.commands.run as run_command
        if not hasattr(run_command, "_progress_factory"):
            raise SystemExit(f"{run_command.__file__} has no _progress_factory: this "
                             "benchmark cannot clock that checkout's loop")
        run_command._progress_factory = lambda enabled: clock.factory
        import contextlib
        import io

        from auvtrack.cli import main
        err = io.StringIO()
        try:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                code = main(args)
        except SystemExit as e:  # argparse: an option that this checkout's CLI lacks
            code = e.code
        if code != 0:
            said = err.getvalue().strip().splitlines()
            raise SystemExit(f"auvtrack run SSP {' '.join(args[2:])} failed ({code}) with the "
                             f"auvtrack.cli of {Path(run_command.__file__).parents[2]}"
                             + (f": {said[-1]}" if said else ""))
        peak = _peak_mb()
    last = _last_row(Path(spec["out"]), spec.get("format") or "csv")
    return {"loop": clock.loop_end - clock.loop_start, "start_wall": clock.loop_start_wall,
            "loop_cpu": clock.cpu_end - clock.cpu_start,
            "peak_mb": peak, "workers_mb": _children_peak_mb(), "final": last,
            "moved_after": None if moves.at is None else moves.at - clock.loop_start}


def _last_row(out: Path, fmt: str) -> dict | None:
    if fmt != "csv":
        return None
    with open(out / "results.csv", "rb") as f:
        header = f.readline().decode().strip().split(",")
        f.seek(0, 2)
        size = f.tell()
        f.seek(max(0, size - 20000))
        last = f.read().decode().strip().splitlines()[-1].split(",")
    return dict(zip(header, last))


def _master_setup(ssp: str, stop: float, work: Path):
    """The paper system instantiated and initialized by the master's own code (set-up only)."""
    from master.fmi.model import ModelCache
    from master.run.algorithm import make_algorithm
    from master.run.coupling import couple
    from master.run.execution import Execution
    from master.run.experiment import resolve_experiment
    from master.run.parameters import binding_values
    from master.run.wiring import wire
    from master.ssp.flatten import flatten
    from master.ssp.package import open_source
    from master.ssp.ssd import load_ssd

    source = open_source(ssp, work)
    system = flatten(load_ssd(source))
    experiment = resolve_experiment(system.experiment, None, stop, None)
    cache = ModelCache(work / "fmus")
    models = [cache.load(c.path, source.display(c.path)) for c in system.components]
    links, _ = couple(system, models)
    wiring = wire(system, models, links)
    ex = Execution.create([c.name for c in system.components], models, wiring)
    ex.instantiate(experiment.start_time, experiment.stop_time)
    ex.set_start_values(binding_values(system, models))
    algo = make_algorithm("jacobi")
    algo.initialize(ex, experiment, models)
    return ex, experiment


def worker_bare(spec: dict) -> dict:
    """(b): a bare Jacobi loop on fmpy's fmi2* calls with preallocated ctypes arrays."""
    from fmpy.fmi2 import (
        fmi2Boolean,
        fmi2Integer,
        fmi2Real,
        fmi2True,
        fmi2ValueReference,
    )

    ctype = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}
    work = Path(tempfile.mkdtemp(prefix="bench-bare-"))
    ex, experiment = _master_setup(spec["ssp"], spec["stop"], work)
    fmus = [s.fmu for s in ex.slaves]
    where = {}  # slot -> (buffer, index)
    gets, sets, copies = [], [], []
    for g in ex.wiring.reads:
        fmu, n = fmus[g.index], len(g.vrs)
        buf = (ctype[g.type] * n)()
        gets.append((getattr(fmu, f"fmi2Get{g.type}"), fmu.component,
                     (fmi2ValueReference * n)(*g.vrs), n, buf))
        for j in range(n):
            where[g.first + j] = (buf, j)
    for g in ex.wiring.writes:
        fmu, n = fmus[g.index], len(g.vrs)
        buf = (ctype[g.type] * n)()
        for j, src in enumerate(g.sources):
            sbuf, i = where[src]
            copies.append((buf, j, sbuf, i))
        sets.append((getattr(fmu, f"fmi2Set{g.type}"), fmu.component,
                     (fmi2ValueReference * n)(*g.vrs), n, buf))
    for get, c, vrs, n, buf in gets:  # the values after initialization
        get(c, vrs, n, buf)
    steps = [(fmu.fmi2DoStep, fmu.component) for fmu in fmus]
    # the master's clock: whole nanoseconds, step t_{k+1} - t_k (master/run/experiment.py)
    s_ns, h_ns, n_steps = experiment.start_ns, experiment.step_ns, experiment.steps
    began = time.perf_counter()
    start_wall = time.time()
    cpu = time.process_time()
    for k in range(n_steps):
        t = (s_ns + k * h_ns) / 1e9
        h = (s_ns + (k + 1) * h_ns) / 1e9 - t
        for do_step, c in steps:
            do_step(c, t, h, fmi2True)
        for get, c, vrs, n, buf in gets:
            get(c, vrs, n, buf)
        for dst, j, src, i in copies:
            dst[j] = src[i]
        for put, c, vrs, n, buf in sets:
            put(c, vrs, n, buf)
    loop = time.perf_counter() - began
    cpu = time.process_time() - cpu
    final = {}
    for g in ex.wiring.reads:
        buf, _ = where[g.first]
        for j, vr in enumerate(g.vrs):
            final[(g.index, vr)] = buf[j]
    names = {i: s.name for i, s in enumerate(ex.slaves)}
    by_name = {}
    for col in ex.wiring.columns:
        for g in ex.wiring.reads:
            if g.first <= col.slot < g.first + len(g.vrs):
                by_name[col.name] = repr(where[col.slot][0][where[col.slot][1]])
    ex.close()
    shutil.rmtree(work, ignore_errors=True)
    del names
    return {"loop": loop, "start_wall": start_wall, "loop_cpu": cpu, "peak_mb": _peak_mb(),
            "final": by_name}


def worker_components(spec: dict) -> dict:
    """(c): the paper loop on the components themselves, with the FMUs' Jacobi timing."""
    from auvtrack import scenario
    from components.controller import TrackingController
    from components.estimator import TargetEstimator
    from components.sonar import Sonar
    from components.target import CircularTarget
    from components.vehicle import Vehicle

    p = scenario.INLINE_PARAMETERS
    target = CircularTarget(**p["Target"])
    sonar = Sonar(**p["Sonar"])
    vehicle = Vehicle(**scenario.INITIAL_CONDITIONS)
    estimator = TargetEstimator(**p["Estimator"])
    controller = TrackingController(**p["Controller"])
    t0 = scenario.START_TIME
    s_ns, h_ns = round(t0 * 1e9), round(scenario.STEP_SIZE * 1e9)   # the master's clock
    n_steps = round((spec["stop"] - t0) / scenario.STEP_SIZE)
    # initialization: every output from the initial inputs; the first ping at t0
    tgt, o = target.state(t0), vehicle.outputs()
    sonar.reset(t0)
    ping = sonar.ping(t0, o.x, o.y, o.psi, tgt.x, tgt.y)
    estimator.observe(ping.count, ping.valid, ping.range, ping.bearing, ping.sensor_x,
                      ping.sensor_y, ping.sensor_psi)
    est = estimator.estimate()
    cmd = controller.command(est.x, est.y, est.initialized, o.x, o.y, o.psi, o.r)
    began = time.perf_counter()
    start_wall = time.time()
    cpu = time.process_time()
    for k in range(n_steps):  # Jacobi: every component from the values of t_k
        t = (s_ns + k * h_ns) / 1e9
        t1 = (s_ns + (k + 1) * h_ns) / 1e9
        h = t1 - t
        new_tgt = target.state(t1)
        vehicle.step(h, cmd.force, cmd.torque)
        new_o = vehicle.outputs()
        new_ping = sonar.ping(t, o.x, o.y, o.psi, tgt.x, tgt.y) if sonar.due(t, h) else ping
        estimator.observe(ping.count, ping.valid, ping.range, ping.bearing, ping.sensor_x,
                          ping.sensor_y, ping.sensor_psi)
        estimator.predict(h)
        new_est = estimator.estimate()
        cmd = controller.update(h, est.x, est.y, est.initialized, o.x, o.y, o.psi, o.r)
        tgt, o, ping, est = new_tgt, new_o, new_ping, new_est
    loop = time.perf_counter() - began
    cpu = time.process_time() - cpu
    final = {"Vehicle.x": repr(o.x), "Vehicle.y": repr(o.y), "Estimator.x": repr(est.x),
             "Controller.F": repr(cmd.force)}
    return {"loop": loop, "start_wall": start_wall, "loop_cpu": cpu, "peak_mb": _peak_mb(),
            "final": final}


def worker_libcosim(spec: dict) -> dict:
    """(d): OSP libcosim on the .ssp; the loop is one ``step(n)`` call."""
    from libcosimpy.CosimExecution import CosimExecution

    ex = CosimExecution.from_ssp_file(spec["ssp"])
    n_steps = round(spec["stop"] / spec["h"])
    began = time.perf_counter()
    start_wall = time.time()
    ok = ex.step(n_steps) if n_steps > 0 else True
    loop = time.perf_counter() - began
    if not ok:
        raise SystemExit("libcosim: step failed")
    return {"loop": loop, "start_wall": start_wall, "peak_mb": _peak_mb(), "final": None}


def worker_simulate_ssp(spec: dict) -> dict:
    """(e): FMPy's simulate_ssp; the loop starts when the last FMU is instantiated."""
    import fmpy.ssp.simulation as sim

    marks = {}
    instantiate = sim.instantiate_fmu

    def timed_instantiate(*args, **kwargs):
        result = instantiate(*args, **kwargs)
        marks["start"], marks["start_wall"] = time.perf_counter(), time.time()
        return result

    sim.instantiate_fmu = timed_instantiate
    sim.simulate_ssp(spec["ssp"], stop_time=spec["stop"], step_size=spec["h"])
    loop = time.perf_counter() - marks["start"]
    return {"loop": loop, "start_wall": marks["start_wall"], "peak_mb": _peak_mb(), "final": None}


WORKERS = {"master": worker_master, "bare": worker_bare, "components": worker_components,
           "libcosim": worker_libcosim, "simulate_ssp": worker_simulate_ssp}


IMPORTED = ("master", "auvtrack", "components")  # recorded: where each came from


def run_worker(kind: str, spec: dict) -> None:
    """One measurement; the packages imported from ``spec["root"]`` (another checkout of
    this repository, put first on sys.path; its folder is on PYTHONPATH too, for the
    master's FMU worker processes) or else from this checkout."""
    sys.path.insert(0, spec.get("root") or str(ROOT))
    try:
        result = WORKERS[kind](spec)
        result["imports"] = {m: sys.modules[m].__file__ for m in IMPORTED if m in sys.modules}
        print("BENCH " + json.dumps(result), flush=True)
    except BaseException as e:  # noqa: BLE001 - reported by the parent
        print("BENCH " + json.dumps({"error": f"{type(e).__name__}: {e}"}), flush=True)


# ------------------------------------------------------------------------------------------
# the parent
# ------------------------------------------------------------------------------------------

def launch(kind: str, spec: dict) -> dict:
    """Run one worker process; add its start-up time (process start to first step). The
    worker imports the packages of ``spec["root"]`` (default: this checkout); a run that
    imported ``master`` or ``auvtrack`` from anywhere else is an error."""
    root = Path(spec.get("root") or ROOT)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(root), env.get("PYTHONPATH")) if p)
    started = time.time()
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", kind,
                           json.dumps(spec)], capture_output=True, text=True, cwd=ROOT, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("BENCH ")]
    if not lines:
        return {"error": f"exit {proc.returncode}: {proc.stderr.strip()[-400:]}"}
    result = json.loads(lines[-1][6:])
    for name in ("master", "auvtrack"):
        path = result.get("imports", {}).get(name)
        if path and not Path(path).resolve().is_relative_to(root.resolve()):
            result["error"] = f"imported {name} from {path}, not from {root}"
    if "start_wall" in result:
        result["startup"] = result["start_wall"] - started
    result["total"] = time.time() - started
    return result


def summary(values: list[float]) -> tuple[float, float, float]:
    return statistics.median(values), min(values), max(values)


def fmt(values, scale=1.0, digits=3) -> str:
    if not values:
        return "n/a"
    med, lo, hi = summary([v * scale for v in values])
    return f"{med:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def run_interleaved(cases: dict[str, tuple[str, dict]], repeats: int, label: str) -> dict:
    """Each case ``repeats`` times, interleaved (round robin); results per case."""
    results: dict[str, list[dict]] = {name: [] for name in cases}
    for r in range(repeats):
        order = list(cases.items())  # every other round backwards: no case always first
        for name, (kind, spec) in (order[::-1] if r % 2 else order):
            res = launch(kind, spec)
            if "error" in res:
                print(f"  {label} {name}: {res['error']}", flush=True)
            results[name].append(res)
        print(f"  {label}: round {r + 1}/{repeats} done", file=sys.stderr, flush=True)
    return results


def good(runs: list[dict], key: str) -> list[float]:
    return [r[key] for r in runs if "error" not in r and r.get(key) is not None]


def build_paper(build_dir: Path) -> Path:
    ssp = build_dir / "paper.ssp"
    env = dict(os.environ)  # this checkout's FMUs, also when run from a worktree
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    subprocess.run([sys.executable, "-m", "auvtrack", "build", "--build-dir", str(build_dir)],
                   check=True, cwd=ROOT, stdout=subprocess.DEVNULL, env=env)
    return ssp


FMU_BOUND = ("a", "a0", "as", "a0s", "b", "d", "e")  # what another build of the FMUs changes
MASTER_BOUND = ("a", "a0", "as", "a0s")  # what another version of the master changes


def checkout_label(checkout: Path) -> str:
    """A short name for another checkout: its commit (abbreviated), else its folder's name."""
    proc = subprocess.run(["git", "-C", str(checkout), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True)
    return proc.stdout.strip() if proc.returncode == 0 and proc.stdout.strip() else checkout.name


PAPER_VARIANTS = ("a", "a0", "as", "a0s", "b", "c", "d", "e")


def paper_section(ssp: Path, work: Path, repeats: int, stop: float,
                  baseline: Path | None = None, masters: dict[str, Path] | None = None,
                  variants: tuple[str, ...] = PAPER_VARIANTS) -> dict:
    """The variants on ``ssp``; with ``baseline``, each FMU-bound variant again on that
    build's FMUs (named with a ', e.g. a'); with ``masters`` (label -> another checkout),
    each master-bound variant again with that checkout's ``master`` and ``auvtrack``
    (named a@label), on the same FMUs. Every variant's alternates run right after it,
    interleaved; the ratios are printed. Only ``variants`` run."""
    h = 0.1
    steps = round(stop / h)
    base = {"ssp": str(ssp), "stop": stop, "h": h}
    ours = {
        "a": ("master", {**base, "out": str(work / "a")}),
        "a0": ("master", {**base, "out": str(work / "a0"), "record": False}),
        "as": ("master", {**base, "out": str(work / "as"), "serial": True}),
        "a0s": ("master", {**base, "out": str(work / "a0s"), "record": False, "serial": True}),
        "b": ("bare", base),
        "c": ("components", base),
        "d": ("libcosim", base),
        "e": ("simulate_ssp", base),
    }
    masters = masters or {}
    cases = {}
    for name, (kind, spec) in ours.items():
        if name not in variants:
            continue
        cases[name] = (kind, spec)
        if baseline and name in FMU_BOUND:
            cases[f"{name}'"] = (kind, {**spec, "ssp": str(baseline),
                                        **({"out": spec["out"] + "_base"} if "out" in spec else {})})
        for label, checkout in masters.items() if name in MASTER_BOUND else ():
            cases[f"{name}@{label}"] = (kind, {**spec, "root": str(checkout),
                                               "out": f"{spec['out']}_{label}"})
    print(f"\n== paper scenario: 0..{stop:g} s at {h} s ({steps} macro steps), "
          f"{repeats} interleaved runs each ==", flush=True)
    runs = run_interleaved(cases, repeats, "paper")
    what = {"a": "our master, auvtrack run, CSV recording", "a0": "our master, no recording",
            "as": "our master --serial, CSV recording", "a0s": "our master --serial, no recording",
            "b": "bare fmpy Jacobi loop (FMI floor)", "c": "components in Python (floor)",
            "d": "OSP libcosim", "e": "FMPy simulate_ssp"}
    what.update({f"{n}'": f"{what[n]} (baseline FMUs)" for n in FMU_BOUND})
    what.update({f"{n}@{label}": f"{what[n].replace('our master', 'master')} ({label})"
                 for n in MASTER_BOUND for label in masters})
    width, wide = max(3, *map(len, cases)), max(42, *(len(what[n]) for n in cases))
    print(f"{'':{width}} {'variant':{wide}} {'loop wall s  median [min, max]':34} {'us/step':>8} "
          f"{'start-up s':>10} {'peak MB':>8}")
    med = {}
    for name, rs in runs.items():
        loops = good(rs, "loop")
        med[name] = statistics.median(loops) if loops else None
        ups, peaks = good(rs, "startup"), good(rs, "peak_mb")
        us = f"{med[name] / steps * 1e6:8.1f}" if loops else "     n/a"
        print(f"{name:{width}} {what[name]:{wide}} {fmt(loops):34} {us} "
              f"{(statistics.median(ups) if ups else float('nan')):10.3f} "
              f"{(statistics.median(peaks) if peaks else float('nan')):8.1f}")

    def ratio(x, y):
        return f"{med[x] / med[y]:.3f}" if med.get(x) and med.get(y) else "n/a"
    print(f"ratios (medians): a/b {ratio('a', 'b')}  a0/b {ratio('a0', 'b')}  a/c {ratio('a', 'c')}  "
          f"a0/c {ratio('a0', 'c')}  d/a {ratio('d', 'a')}  e/a {ratio('e', 'a')}")
    print(f"  serial: as/b {ratio('as', 'b')}  a0s/b {ratio('a0s', 'b')}  as/a {ratio('as', 'a')}  "
          f"a0s/a0 {ratio('a0s', 'a0')}  d/as {ratio('d', 'as')}")
    # in CPU time of the loop (every FMU in the master's process for a0s, as, b and c): what
    # other processes on the machine move least; per round, the two runs of the round
    for x, y in (("a0s", "c"), ("as", "c"), ("a0s", "b")):
        both = [(rx["loop_cpu"], ry["loop_cpu"]) for rx, ry in zip(runs.get(x, []), runs.get(y, []))
                if "error" not in rx and "error" not in ry]
        if both:
            med[f"{x}/{y} cpu"] = statistics.median(a / b for a, b in both)
            print(f"  loop CPU time {x}/{y} per round {fmt([a / b for a, b in both])}")
    if baseline:
        print("ours / baseline (medians): " + "  ".join(
            f"{n} {ratio(n, n + chr(39))}" for n in FMU_BOUND))
    for label, checkout in masters.items():
        print(f"ours / master of {label} ({checkout}), same FMUs: the ratio of the "
              "medians, then of each round's two runs (next to each other) median [min, max]")
        for n in (n for n in MASTER_BOUND if n in variants):
            both = [(x, y) for x, y in zip(runs[n], runs[f"{n}@{label}"])
                    if "error" not in x and "error" not in y]
            pairs = [x["loop"] / y["loop"] for x, y in both]
            cpu = [x["loop_cpu"] / y["loop_cpu"] for x, y in both]
            print(f"  {n:4} {ratio(n, f'{n}@{label}'):>6}   per round {fmt(pairs)}   "
                  f"master process CPU per round {fmt(cpu)}")
    for n in (n for n in runs if n.split("@")[0] in MASTER_BOUND) if masters else ():
        print(f"{n:{width}} each run's loop: {', '.join(f'{x:.2f}' for x in good(runs[n], 'loop'))}")
    moved = {n: [r.get("moved_after") is not None for r in rs if "error" not in r]
             for n, rs in runs.items() if n.split("@")[0] in ("a", "a0")}
    if moved:
        print("runs whose worker FMU moved into the master's process (a busy machine): "
              + ", ".join(f"{n} {sum(m)} of {len(m)}" for n, m in moved.items()))
    first = next((n for n in MASTER_BOUND if n in variants), None)
    for name in [first, *(f"{first}@{label}" for label in masters)] if first else ():
        imports = next((r["imports"] for r in runs[name] if "error" not in r), {})
        print(f"{name} imported (checked): " + ", ".join(f"{m} from {Path(f).parent}"
                                                        for m, f in imports.items()))
    startup = statistics.median(good(runs.get("a", []), "startup") or [float("nan")])
    lap = 1440.0 / stop  # the targets are for the 1440 s paper lap; scale a shorter run
    print_targets([("a0/b <= 1.10 (no recording)", med.get("a0"), med.get("b"), 1.10, "max"),
                   ("a/b <= 1.20 (default recording)", med.get("a"), med.get("b"), 1.20, "max"),
                   ("a0s/b <= 1.10 (serial, no recording)", med.get("a0s"), med.get("b"), 1.10,
                    "max"),
                   ("as/b <= 1.20 (serial, recording)", med.get("as"), med.get("b"), 1.20, "max"),
                   ("d/a >= 1.5", med.get("d"), med.get("a"), 1.5, "min"),
                   ("paper lap a <= 1.44 s", (med.get("a") or 0) * lap or None, 1.0, 1.44, "max"),
                   ("paper lap a0 <= 1.44 s", (med.get("a0") or 0) * lap or None, 1.0, 1.44,
                    "max"),
                   ("start-up a < 1.5 s", startup, 1.0, 1.5, "max"),
                   ("a0s/c <= 1.15 (loop wall time)", med.get("a0s"), med.get("c"), 1.15, "max"),
                   ("a0s/c <= 1.15 (loop CPU time, per round)", med.get("a0s/c cpu"), 1.0, 1.15,
                    "max")])
    finals = {n: next((r.get("final") for r in rs if "error" not in r), None)
              for n, rs in runs.items()}
    for n in (n for n in runs if n[0] in "abc" and not n.endswith("'")):
        ref = n.split("@")[0] if "@" in n else "a"  # another master: against ours
        if ref == n or ref not in finals:
            continue
        mine, other = finals.get(ref) or {}, finals.get(n) or {}
        shared = [k for k in other if k in mine]
        same = all(mine[k] == other[k] for k in shared)
        print(f"final values {n} vs {ref} ({len(shared)} shared columns): "
              f"{'identical' if shared and same else 'DIFFERENT' if shared else 'n/a'}")
    return {"median": med, "runs": runs}


def busy_section(ssp: Path, work: Path, repeats: int, stop: float, hogs: int = 2) -> None:
    """The default (the Estimator in a worker process) against ``--serial``, alternating,
    on the machine as it is and with ``hogs`` CPU-bound processes competing for the cores
    (issue 17: the default must not cost more than 1.15x ``--serial`` on a busy machine
    and must save at least 15 % on a quiet one). Loop and whole-process times; whether
    and when the worker's FMU moved into the master's process."""
    h = 0.1
    base = {"ssp": str(ssp), "stop": stop, "h": h}
    cases = {"a": ("master", {**base, "out": str(work / "busy_a")}),
             "as": ("master", {**base, "out": str(work / "busy_as"), "serial": True})}
    for label, n in (("as it is", 0), (f"{hogs} CPU-bound processes competing", hogs)):
        load = os.getloadavg()[0]
        hog = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
        try:
            runs = run_interleaved(cases, repeats, "busy")
        finally:
            for p in hog:
                p.kill()
                p.wait()
        print(f"\n== busy machine: paper scenario 0..{stop:g} s, {repeats} alternating runs "
              f"each, machine {label} (load average {load:.2f} before, "
              f"{os.getloadavg()[0]:.2f} after) ==", flush=True)
        print(f"{'':3} {'loop wall s  median [min, max]':34} {'whole run s  median [min, max]':34}"
              f" moved into the master")
        med = {}
        for name, rs in runs.items():
            loops, totals = good(rs, "loop"), good(rs, "total")
            med[name] = (statistics.median(loops) if loops else None,
                         statistics.median(totals) if totals else None)
            moved = [r.get("moved_after") for r in rs if "error" not in r]
            when = ", ".join("-" if m is None else f"{m:.2f} s" for m in moved)
            print(f"{name:3} {fmt(loops):34} {fmt(totals):34} {when if name == 'a' else ''}")
            print(f"{'':3} each run's loop: {', '.join(f'{x:.2f}' for x in loops)}")
        (la, ta), (ls, ts) = med["a"], med["as"]
        if la and ls:
            print(f"ratio a/as (medians): loop {la / ls:.3f}, whole run {ta / ts:.3f}")
            print_targets([(f"a/as {'<= 1.15, busy' if n else '<= 0.85, quiet'} (loop)", la, ls,
                            1.15 if n else 0.85, "max")])


def print_targets(rows) -> None:
    """One line per target: (label, x, y, bound, 'max' or 'min') with x/y the figure."""
    for label, x, y, bound, kind in rows:
        if not x or not y or x != x:
            print(f"target {label:40} n/a")
            continue
        value = x / y
        met = value <= bound if kind == "max" else value >= bound
        print(f"target {label:40} {value:7.3f}  {'met' if met else 'NOT met'}")


def stage_fmu(work: Path) -> Path:
    """The benchmark's tiny pythonfmu FMU, built once (a fresh process: pythonfmu imports it)."""
    fmu = work / "BenchStage.fmu"
    if not fmu.exists():
        subprocess.run([sys.executable, "-c",
                        "import sys; from pythonfmu.builder import FmuBuilder; "
                        "FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2])",
                        str(HERE / "bench_stage.py"), str(work)], check=True,
                       stdout=subprocess.DEVNULL)
    return fmu


SSD_NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
          'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
          'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"')


def chain_ssp(fmu: Path, n: int, work: Path, stop: float, h: float) -> Path:
    """An .ssp of n BenchStage FMUs in a chain S0.y -> S1.u -> ... (S0.u unconnected)."""
    comps = "".join(
        f'<ssd:Component name="S{i}" source="resources/BenchStage.fmu"><ssd:Connectors>'
        '<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>'
        "</ssd:Connectors></ssd:Component>" for i in range(n))
    conns = "".join(f'<ssd:Connection startElement="S{i}" startConnector="y" '
                    f'endElement="S{i + 1}" endConnector="u"/>' for i in range(n - 1))
    text = (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {SSD_NS} '
            f'version="1.0" name="chain{n}"><ssd:System name="chain"><ssd:Elements>{comps}'
            "</ssd:Elements>" + (f"<ssd:Connections>{conns}</ssd:Connections>" if conns else "")
            + f'</ssd:System><ssd:DefaultExperiment startTime="0.0" stopTime="{stop!r}">'
            '<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
            f'<osp:FixedStepAlgorithm baseStepSize="{h!r}"/></osp:Algorithm></ssc:Annotation>'
            "</ssd:Annotations></ssd:DefaultExperiment></ssd:SystemStructureDescription>\n")
    ssp = work / f"chain{n}.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", text)
        z.write(fmu, "resources/BenchStage.fmu")
    return ssp


def scaling_section(work: Path, repeats: int, sizes: list[int], stop: float) -> None:
    h = 0.1
    steps = round(stop / h)
    fmu = stage_fmu(work)
    print(f"\n== scaling: chains of N BenchStage FMUs (pythonfmu, 1 input, 1 output), "
          f"0..{stop:g} s at {h} s ({steps} steps), {repeats} runs each ==", flush=True)
    cases = {}
    for n in sizes:
        ssp = chain_ssp(fmu, n, work, stop, h)
        base = {"ssp": str(ssp), "stop": stop, "h": h}
        cases[f"a0 N={n}"] = ("master", {**base, "out": str(work / f"chain{n}-a0"), "record": False,
                                         "api": True})
        cases[f"a N={n}"] = ("master", {**base, "out": str(work / f"chain{n}-a"), "api": True})
        cases[f"b N={n}"] = ("bare", base)
        cases[f"d N={n}"] = ("libcosim", base)
    runs = run_interleaved(cases, repeats, "scaling")
    per_step = {name: statistics.median(good(rs, "loop")) / steps * 1e6
                for name, rs in runs.items() if good(rs, "loop")}
    print(f"{'N':>3} " + " ".join(f"{v + ' us/step':>14}" for v in ("a0", "a", "b", "d")))
    for n in sizes:
        print(f"{n:3d} " + " ".join(f"{per_step.get(f'{v} N={n}', float('nan')):14.1f}"
                                    for v in ("a0", "a", "b", "d")))

    def slope(v):
        xs = [n for n in sizes if f"{v} N={n}" in per_step]
        ys = [per_step[f"{v} N={n}"] for n in xs]
        if len(xs) < 2:
            return float("nan"), float("nan")
        mx, my = statistics.fmean(xs), statistics.fmean(ys)
        s = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
        return s, my - s * mx
    fits = {v: slope(v) for v in ("a0", "a", "b", "d")}
    for v, (s, c) in fits.items():
        print(f"fit {v:2}: {s:6.2f} us per FMU per step + {c:6.1f} us per macro step")
    bare = fits["b"][0]
    ov = {v: fits[v][0] - bare for v in ("a0", "a", "d")}
    print(f"overhead per FMU per step above the bare fmpy loop: master {ov['a0']:.2f} us "
          f"(recording {ov['a']:.2f} us), libcosim {ov['d']:.2f} us; "
          f"master/libcosim {ov['a0'] / ov['d']:.3f}" if ov["d"] else "")
    # a negative overhead: the master's calls are cheaper than the bare loop's (fmpy's
    # functions without declared argument types, see master/run/execution.py)
    print_targets([("master overhead <= 1/5 of libcosim", max(ov["a0"], 0.0) or 1e-9, ov["d"],
                    0.2, "max")])


def length_section(ssp: Path, work: Path, repeats: int, stops: list[float]) -> None:
    h = 0.1
    print(f"\n== run length: the paper scenario, our master (auvtrack run, CSV), "
          f"{repeats} runs each ==", flush=True)
    cases = {f"{s:g}": ("master", {"ssp": str(ssp), "stop": s, "h": h, "out": str(work / f"len{s:g}")})
             for s in stops}
    runs = run_interleaved(cases, repeats, "length")
    print(f"{'stop s':>8} {'steps':>7} {'loop wall s  median [min, max]':34} {'us/step':>8} {'peak MB':>8}")
    for s in stops:
        rs = runs[f"{s:g}"]
        loops, steps = good(rs, "loop"), round(s / h)
        if loops:
            print(f"{s:8g} {steps:7d} {fmt(loops):34} {statistics.median(loops) / steps * 1e6:8.1f} "
                  f"{statistics.median(good(rs, 'peak_mb')):8.1f}")


def memory_section(ssp: Path, work: Path, long_stop: float) -> None:
    print(f"\n== memory: master.simulate, Parquet, 1440 s vs {long_stop:g} s ==", flush=True)
    rows = []
    for stop in (1440.0, long_stop):
        res = launch("master", {"ssp": str(ssp), "stop": stop, "h": 0.1, "out": str(work / f"mem{stop:g}"),
                                "format": "parquet", "api": True})
        if "error" in res:
            print(f"  {stop:g} s: {res['error']}")
            return
        rows.append((stop, res))
        size = (work / f"mem{stop:g}" / "results.parquet").stat().st_size / 2 ** 20
        print(f"{stop:8g} s: loop {res['loop']:8.2f} s ({res['loop'] / round(stop / 0.1) * 1e6:.1f} us/step), "
              f"peak RSS {res['peak_mb']:.1f} MB (worker processes {res['workers_mb']:.1f} MB), "
              f"results.parquet {size:.1f} MB", flush=True)
    for key, what in (("peak_mb", "master process"), ("workers_mb", "worker processes")):
        d = rows[1][1][key] - rows[0][1][key]
        print(f"peak RSS difference, {what}: {d:+.1f} MB "
              f"({'within' if d <= 50 else 'NOT within'} 50 MB)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--worker", nargs=2, metavar=("KIND", "SPEC"), help=argparse.SUPPRESS)
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 1 repeat, 144 s paper run, short scaling and length runs")
    parser.add_argument("--repeats", type=int, help="runs per variant (default 5; --quick 1)")
    parser.add_argument("--build-dir", type=Path, help="where to build the paper FMUs and SSP "
                        "(default: a temporary folder)")
    parser.add_argument("--ssp", type=Path, help="an already built paper.ssp (skips the build)")
    parser.add_argument("--baseline", type=Path, metavar="SSP",
                        help="the paper.ssp of another build (e.g. of an earlier commit): the "
                             "paper section also runs its FMUs, interleaved, and prints the "
                             "ratios of ours to its")
    parser.add_argument("--baseline-master", type=Path, action="append", default=[],
                        metavar="CHECKOUT",
                        help="another checkout of this repository (e.g. made with git worktree "
                             "add /tmp/base COMMIT): the paper section also runs the variants "
                             "of our master (a, a0, as, a0s) with that checkout's master and "
                             "auvtrack packages, on the same FMUs, interleaved, and prints the "
                             "ratios of ours to its (repeatable)")
    parser.add_argument("--variants", type=lambda text: tuple(text.split(",")),
                        default=PAPER_VARIANTS, metavar="LIST",
                        help="the paper section runs only these variants, e.g. a,a0 "
                             f"(default all: {','.join(PAPER_VARIANTS)})")
    parser.add_argument("--only", action="append",
                        choices=["paper", "scaling", "length", "memory", "busy"],
                        help="run only these sections (repeatable)")
    parser.add_argument("--busy", action="store_true",
                        help="also the busy-machine section: the default against --serial, "
                             "alternating, as the machine is and with 2 CPU-bound processes "
                             "competing (several minutes)")
    parser.add_argument("--memory", action="store_true",
                        help="also the 24 h (86400 s) Parquet memory check (several minutes)")
    args = parser.parse_args()
    if args.worker:
        run_worker(args.worker[0], json.loads(args.worker[1]))
        return
    repeats = args.repeats or (1 if args.quick else 5)
    sections = args.only or (["paper", "scaling", "length"] + (["memory"] if args.memory else [])
                             + (["busy"] if args.busy else []))
    masters = {}
    for checkout in args.baseline_master:
        checkout = checkout.resolve()
        if not (checkout / "master" / "__init__.py").is_file() or not (
                checkout / "auvtrack" / "cli.py").is_file():
            parser.error(f"--baseline-master {checkout}: not a checkout of this repository "
                         "(no master/__init__.py and auvtrack/cli.py)")
        if checkout == ROOT:
            parser.error(f"--baseline-master {checkout}: that is this checkout")
        masters[checkout_label(checkout)] = checkout
    unknown = [v for v in args.variants if v not in PAPER_VARIANTS]
    if unknown:
        parser.error(f"--variants: unknown {', '.join(unknown)} (known: "
                     f"{', '.join(PAPER_VARIANTS)})")
    if masters and "paper" not in sections:
        parser.error("--baseline-master applies to the paper section (--only paper)")
    work = Path(tempfile.mkdtemp(prefix="auvtrack-bench-"))
    try:
        if args.ssp:
            ssp = args.ssp.resolve()
        else:
            ssp = build_paper((args.build_dir or work / "build").resolve())
        print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores; {ssp}")
        if "paper" in sections:
            paper_section(ssp, work, repeats, 144.0 if args.quick else 1440.0,
                          args.baseline.resolve() if args.baseline else None, masters,
                          args.variants)
        if "scaling" in sections:
            scaling_section(work, max(1, repeats if not args.quick else 1),
                            [1, 2, 4, 8, 16], 30.0 if args.quick else 200.0)
        if "length" in sections:
            length_section(ssp, work, 1 if args.quick else max(1, min(repeats, 3)),
                           [36.0, 144.0, 576.0] if args.quick else [360.0, 1440.0, 5760.0])
        if "memory" in sections:
            memory_section(ssp, work, 14400.0 if args.quick else 86400.0)
        if "busy" in sections:
            busy_section(ssp, work, repeats, 144.0 if args.quick else 1440.0)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
