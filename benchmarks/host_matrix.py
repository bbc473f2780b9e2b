"""The host matrix (issue 13): how each host of our FMUs ends, counted over repeated runs.

Run from the repository root (a measurement, not a test: nothing is asserted, the exit
status is 0 whenever the table was made):

    .venv/bin/python benchmarks/host_matrix.py                 # the default build, 20 runs a cell
    .venv/bin/python benchmarks/host_matrix.py --quick         # 3 runs a cell
    .venv/bin/python benchmarks/host_matrix.py DIR/fmus --runs 50 --json

For each FMU of the folder (default: the default build's), R runs of each host, every run in a
process of its own, and the exit status of that process recorded:

  C host, cwd /            auvtrack/check/hosts/fmi2_host.c, compiled here (cc -O2 ... -ldl
  C host, cwd /usr/share   -lpthread), on the extracted FMU with an EMPTY environment,
  C host, cwd temp         from /, /usr/share and a new empty folder: N steps, terminate,
                           free, dlclose, return from main
  C host --leave-alive     the same (empty environment, new folder), instances left alive
                           when main returns
  C host --threads + next  this FMU and the next one of the folder (the pairs are printed),
                           each instance stepping on its own thread
  fmpy.simulate_fmu        in a fresh Python process that ends normally

and for the whole system, the paper .ssp (default: beside the FMU folder):

  libcosim, Python script  auvtrack/engines/libcosim_worker.py (what ``auvtrack run
                           --engine libcosim`` runs), a Python script that ends normally
  Ecos, ecos simulate      ecospy's ``ecos simulate ... --parameterSet initial_conditions``

A cell reads "20/20 ok" or "18 ok, 2 SIGABRT" (a signal's name, "exit N" for another
status, "timeout" for a run killed after --timeout s); "-" where the host does not apply.
The runs go --jobs at a time (default: the number of cores), interleaved, each bounded by
--timeout; runs not started within --budget s are counted as "not run".
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from auvtrack.engines import ecos, libcosim  # noqa: E402

HOST_SOURCE = ROOT / "auvtrack" / "hosts" / "fmi2_host.c"
PAPER_ORDER = ("Target", "Vehicle", "Sonar", "Estimator", "Controller", "EkfEstimator")
SYSTEM = "paper.ssp"
FMPY_SCRIPT = """
import sys
import fmpy
fmpy.simulate_fmu(sys.argv[1], stop_time=float(sys.argv[2]), output_interval=float(sys.argv[3]))
"""


class MatrixError(Exception):
    """The matrix cannot be measured; ``str(e)`` is one line."""


@dataclass
class Case:
    """One host on one column: how to start one run of it."""
    host: str
    column: str
    argv: list[str]
    env: dict | None = None        # None: ours
    cwd: str | None = None         # None: a new empty folder per run
    request: dict | None = None    # JSON on stdin, its "out_dir" set to the run's folder
    outcomes: list[str] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    example: dict = field(default_factory=dict)   # outcome -> last stderr line


def compile_host(dest: Path) -> Path:
    if not HOST_SOURCE.is_file():
        raise MatrixError(f"{HOST_SOURCE.relative_to(ROOT)} not found: this checkout has no "
                          "C host to measure")
    cc = shutil.which("cc")
    if cc is None:
        raise MatrixError("no C compiler: 'cc' is not on PATH")
    exe = dest / "fmi2_host"
    proc = subprocess.run([cc, "-O2", "-o", str(exe), str(HOST_SOURCE), "-ldl", "-lpthread"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        first = (proc.stderr.strip().splitlines() or ["(no output)"])[0]
        raise MatrixError(f"the C host does not compile: {first}")
    return exe


def _is_co_simulation(fmu: Path) -> bool:
    """Whether an FMU is FMI 2.0 co-simulation (the hosts here are; VehicleME is not)."""
    from fmpy import read_model_description
    try:
        md = read_model_description(str(fmu), validate=False)
    except Exception:  # noqa: BLE001 - not an FMU: the host will say so
        return True
    return md.fmiVersion == "2.0" and md.coSimulation is not None


def find_fmus(folder: Path) -> dict[str, Path]:
    if not folder.is_dir():
        raise MatrixError(f"{folder}: no such folder (build the FMUs: "
                          ".venv/bin/auvtrack build --build-dir out)")
    found = {p.stem: p for p in folder.glob("*.fmu") if _is_co_simulation(p)}
    if not found:
        raise MatrixError(f"{folder}: no .fmu files in it (build them: "
                          ".venv/bin/auvtrack build --build-dir out)")
    order = [n for n in PAPER_ORDER if n in found] + sorted(set(found) - set(PAPER_ORDER))
    return {n: found[n] for n in order}


def extract(fmus: dict[str, Path], dest: Path) -> dict[str, Path]:
    folders = {}
    for name, fmu in fmus.items():
        folders[name] = dest / name
        try:
            with zipfile.ZipFile(fmu) as zf:
                zf.extractall(folders[name])
        except zipfile.BadZipFile:
            raise MatrixError(f"{fmu}: not an FMU (not a zip archive)") from None
    return folders


def fmu_cases(host: Path, fmus: dict[str, Path], folders: dict[str, Path], steps: int,
              step_size: float) -> tuple[list[Case], dict[str, str]]:
    names = list(fmus)
    partner = {n: names[(i + 1) % len(names)] for i, n in enumerate(names)}
    run = [str(host), "--steps", str(steps), "--step-size", repr(step_size)]
    cases = []
    for name in names:
        d = str(folders[name])
        cases += [
            Case("C host, empty env, cwd /", name, run + [d], env={}, cwd="/"),
            Case("C host, empty env, cwd /usr/share", name, run + [d], env={}, cwd="/usr/share"),
            Case("C host, empty env, cwd temp", name, run + [d], env={}),
            Case("C host --leave-alive", name, run + ["--leave-alive", d], env={}),
            Case("C host --threads, + next FMU", name,
                 run + ["--threads", d, str(folders[partner[name]])], env={}),
            Case("fmpy.simulate_fmu, fresh Python", name,
                 [sys.executable, "-c", FMPY_SCRIPT, str(fmus[name]), repr(steps * step_size),
                  repr(step_size)]),
        ]
    return cases, partner


def system_cases(ssp: Path, stop_time: float) -> tuple[list[Case], dict[str, str]]:
    cases, unavailable = [], {}
    label = "libcosim, Python script (worker)"
    if libcosim.available():
        request = libcosim.worker_request(ssp, "OUT", stop_time=stop_time)
        cases.append(Case(label, SYSTEM, list(libcosim.WORKER), env=libcosim.worker_environment(),
                          request=request))
    else:
        unavailable[label] = "libcosimpy is not installed"
    label = "Ecos, ecos simulate"
    try:
        ecos.check()
        cases.append(Case(label, SYSTEM, ecos.command(ssp, stop_time=stop_time, step_size=0.1,
                                                      parameter_set="initial_conditions",
                                                      log_level="warn")))
    except ecos.EcosUnavailable as e:
        unavailable[label] = str(e)
    return cases, unavailable


def run_once(case: Case, work: Path, timeout: float) -> tuple[str, float, str]:
    """One run of ``case``: (outcome, seconds, last stderr line)."""
    folder = Path(tempfile.mkdtemp(prefix="run_", dir=work))
    stdin = None if case.request is None else json.dumps({**case.request, "out_dir": str(folder)})
    began = time.perf_counter()
    proc = subprocess.Popen(case.argv, cwd=case.cwd or folder, env=case.env,
                            stdin=subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _, err = proc.communicate(stdin, timeout=timeout)
        code = proc.returncode
        outcome = ("ok" if code == 0 else signal.Signals(-code).name if code < 0
                   else f"exit {code}")
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)    # the group of this run's own process
        _, err = proc.communicate()
        outcome = "timeout"
    seconds = time.perf_counter() - began
    shutil.rmtree(folder, ignore_errors=True)
    lines = [ln.strip() for ln in (err or "").splitlines() if ln.strip()]
    return outcome, seconds, (lines[-1][:200] if lines else "")


def measure(cases: list[Case], runs: int, jobs: int, timeout: float, budget: float,
            work: Path, progress) -> float:
    """Run every case ``runs`` times, interleaved, ``jobs`` at a time; returns the wall time."""
    began = time.perf_counter()
    order = [case for _ in range(runs) for case in cases]
    done = 0

    def one(case: Case) -> None:
        nonlocal done
        if time.perf_counter() - began > budget:
            case.outcomes.append("not run")
        else:
            outcome, seconds, last = run_once(case, work, timeout)
            case.outcomes.append(outcome)
            case.seconds.append(seconds)
            if outcome != "ok":
                case.example[outcome] = last
        done += 1
        progress(done, len(order))

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for future in [pool.submit(one, c) for c in order]:
            future.result()
    return time.perf_counter() - began


def cell_text(outcomes: list[str]) -> str:
    counts = Counter(outcomes)
    if set(counts) == {"ok"}:
        return f"{counts['ok']}/{len(outcomes)} ok"
    parts = [f"{counts.pop('ok', 0)} ok"] + [f"{n} {what}" for what, n in counts.most_common()]
    return ", ".join(parts)


def table(cases: list[Case], columns: list[str], unavailable: dict[str, str]) -> list[str]:
    hosts = list(dict.fromkeys(c.host for c in cases)) + list(unavailable)
    cells = {(c.host, c.column): cell_text(c.outcomes) for c in cases}
    rows = [["host", *columns]]
    for host in hosts:
        rows.append([host, *(("n/a" if host in unavailable else cells.get((host, col), "-"))
                             for col in columns)])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(text.ljust(w) for text, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return lines


def overall(cases: list[Case]) -> dict:
    counts = Counter(o for c in cases for o in c.outcomes)
    bad = [c for c in cases if any(o != "ok" for o in c.outcomes)]
    return {"runs": sum(counts.values()), "ok": counts.get("ok", 0),
            "not_ok": {k: n for k, n in counts.most_common() if k != "ok"},
            "cells": len(cases), "cells_not_all_ok": len(bad)}


def overall_line(summary: dict) -> str:
    line = f"overall: {summary['ok']}/{summary['runs']} runs ok"
    if summary["not_ok"]:
        line += ("; not ok: " + ", ".join(f"{n} {k}" for k, n in summary["not_ok"].items())
                 + f" (in {summary['cells_not_all_ok']} of {summary['cells']} cells)")
    return line


def identity(folders: dict[str, Path]) -> dict:
    """What was measured: the commit, and the binaries inside the first FMU."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    first = next(iter(folders.values()))
    binaries = sorted(p.name for p in (first / "binaries" / "linux64").glob("*"))
    return {"commit": commit or "?", "binaries_of_" + first.name: binaries}


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="host_matrix.py", description=__doc__.split("\n\n")[0])
    p.add_argument("fmus", nargs="?", type=Path,
                   help="folder of the FMUs (default: the fmus/ of `auvtrack build`'s default "
                   "folder, built if out of date)")
    count = p.add_mutually_exclusive_group()
    count.add_argument("--runs", type=int, default=20, help="runs a cell (default 20)")
    count.add_argument("--quick", action="store_true", help="3 runs a cell")
    p.add_argument("--ssp", type=Path, help="the paper .ssp (default: paper.ssp beside the "
                   "FMU folder)")
    p.add_argument("--steps", type=int, default=100, help="steps of an FMU run (default 100)")
    p.add_argument("--step-size", type=float, default=0.1, help="step [s] (default 0.1)")
    p.add_argument("--stop-time", type=float, default=60.0,
                   help="simulated time of a system run [s] (default 60)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 2,
                   help="runs at a time (default: the number of cores)")
    p.add_argument("--timeout", type=float, default=300.0,
                   help="seconds before a run is killed and counted 'timeout' (default 300)")
    p.add_argument("--budget", type=float, default=3600.0,
                   help="seconds after which no new run starts (default 3600)")
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    args = p.parse_args(argv)
    if args.quick:
        args.runs = 3
    for name in ("runs", "steps", "jobs"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be at least 1 (got {getattr(args, name)})")
    for name in ("step_size", "stop_time", "timeout", "budget"):
        if not getattr(args, name) > 0:
            p.error(f"--{name.replace('_', '-')} must be positive (got {getattr(args, name)})")
    if args.stop_time < 10 * args.step_size:   # Ecos divides by a tenth of the step count
        p.error("--stop-time must be at least 10 steps of --step-size")
    if args.fmus is None:
        from auvtrack.build import build
        args.fmus = build().parent / "fmus"
    if args.ssp is None:
        args.ssp = args.fmus.parent / SYSTEM
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        fmus = find_fmus(args.fmus)
        if not args.ssp.is_file():
            raise MatrixError(f"{args.ssp}: no such .ssp (give one with --ssp)")
        with tempfile.TemporaryDirectory(prefix="host_matrix_") as tmp:
            work = Path(tmp)
            host = compile_host(work)
            folders = extract(fmus, work / "fmus")
            cases, partner = fmu_cases(host, fmus, folders, args.steps, args.step_size)
            more, unavailable = system_cases(args.ssp, args.stop_time)
            cases += more
            what = identity(folders)

            def progress(done, total):
                if not args.json and sys.stderr.isatty():
                    print(f"\r{done}/{total} runs", end="", file=sys.stderr, flush=True)

            wall = measure(cases, args.runs, args.jobs, args.timeout, args.budget, work,
                           progress)
            if not args.json and sys.stderr.isatty():
                print(file=sys.stderr)
    except MatrixError as e:
        print(f"host_matrix.py: error: {e}", file=sys.stderr)
        return 1
    columns = [*fmus, SYSTEM]
    summary = overall(cases)
    if args.json:
        print(json.dumps({
            "runs": args.runs, "steps": args.steps, "step_size": args.step_size,
            "stop_time": args.stop_time, "jobs": args.jobs, "wall_s": round(wall, 1),
            **what, "threads_pairs": partner, "unavailable": unavailable,
            "cells": [{"host": c.host, "column": c.column, "outcomes": dict(Counter(c.outcomes)),
                       "median_s": round(statistics.median(c.seconds), 3) if c.seconds else None,
                       "examples": c.example} for c in cases],
            "overall": summary}, indent=1))
        return 0
    print(f"host matrix: {args.runs} runs a cell; FMU runs {args.steps} steps of "
          f"{args.step_size} s, system runs {args.stop_time} s; commit {what['commit']}; "
          f"{args.jobs} at a time, {wall:.0f} s")
    print("\n".join(table(cases, columns, unavailable)))
    print(overall_line(summary))
    print("--threads pairs: " + ", ".join(f"{a}+{b}" for a, b in partner.items()))
    for label, reason in unavailable.items():
        print(f"{label}: n/a, {reason}")
    examples = Counter((outcome, last) for c in cases for outcome, last in c.example.items())
    for (outcome, last), n in examples.most_common():
        print(f"{outcome} in {n} cell(s), last stderr line: {last or '(none)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
