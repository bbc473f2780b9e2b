"""The work of one macro step of the master's loop, counted, for this checkout and others:
instructions (valgrind) and Python function calls (cProfile), measures that other
processes on the machine do not move (not a test; nothing here is asserted).

    git worktree add --detach /tmp/base COMMIT
    .venv/bin/python benchmarks/step_work.py --ssp PAPER.ssp --baseline-master /tmp/base

Wall time on a shared 2-core VM scatters by 10-50 % between runs next to each other
(docs/performance.md), too much to tell a few per cent; what a run executes does not
depend on the load. Each case runs ``master.simulate`` on the paper system with every FMU
in the master's process (``parallel=()``: worker processes wait by spinning, which no
count can pin down), at two lengths: ``--base-steps`` macro steps, and that plus
``--steps``. The difference, divided by ``--steps``, is the loop's cost per step;
start-up, imports and instantiation cancel.

* instructions: each run in its own process under ``valgrind --tool=cachegrind`` (no cache
  or branch simulation: it counts the instructions, ``I refs``, of the whole process:
  Python, numpy, fmpy, the pythonfmu FMUs), with Python's hash seed fixed
  (PYTHONHASHSEED=0) and OpenBLAS on one thread (its threads spin); runs go side by side,
  one per core. Two runs of the same code differed by 0.07 % (measured).
* calls: the two runs after a warm-up one, in one process under ``cProfile``: calls per
  step of each function (named by file, relative to the checkout or the FMU, and name;
  line numbers left out), exact; the functions whose count differs from ours are listed.

Variants (as in ``bench.py``, through ``master.simulate``): ``as`` every step recorded to
CSV, ``a0s`` no recording (the first and the last row only).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
H = 0.1  # the paper scenario's macro step [s]
VARIANTS = {"as": 1, "a0s": 10 ** 9}  # variant -> record_every
MEASURES = ("instructions", "calls")
WARM_UP = 20  # macro steps of the profiled process's first run (imports, caches)


def _simulate(spec: dict, steps: int, out: str) -> None:
    from master import simulate

    simulate(spec["ssp"], out, stop_time=steps * H, record_every=spec["every"], parallel=(),
             warn=lambda m: None)


def _function(key: tuple, root: str) -> str:
    """A profiler entry (file, line, name) named without what changes between runs and
    checkouts: the environment's and the checkout's folders, the FMU's extraction folder,
    line numbers, addresses."""
    file, _, name = key
    if "/site-packages/" in file:  # an installed package, wherever the environment lies
        file = "site-packages/" + file.split("/site-packages/", 1)[1]
    file = re.sub(r"^.*/master-[^/]+/fmus/[^/]+/", "FMU:", file.replace(root, ""))
    return f"{file}:{re.sub(r' at 0x[0-9a-f]+', '', name)}"


def worker(spec: dict) -> None:
    """One case in this process: the packages of ``spec["root"]``; ``spec["profile"]``: the
    calls per step, else one plain run (under valgrind)."""
    sys.path.insert(0, spec["root"])
    if spec["profile"]:
        import cProfile

        def calls(steps: int) -> dict[str, int]:
            profile = cProfile.Profile()
            with tempfile.TemporaryDirectory() as out:
                profile.enable()
                _simulate(spec, steps, out)
                profile.disable()
            counted: dict[str, int] = {}
            # per code object, summed by name: pstats keeps one count of the functions that
            # share a file, line and name (e.g. lambdas made by eval)
            for entry in profile.getstats():
                code = entry.code
                key = (("~", 0, code) if isinstance(code, str) else
                       (code.co_filename, code.co_firstlineno, code.co_name))
                name = _function(key, spec["root"])
                counted[name] = counted.get(name, 0) + entry.callcount
            return counted

        calls(WARM_UP)
        short, long = calls(spec["base"]), calls(spec["base"] + spec["steps"])
        result = {k: (long.get(k, 0) - short.get(k, 0)) / spec["steps"]
                  for k in set(short) | set(long)}
    else:
        _simulate(spec, spec["stop_steps"], spec["out"])
        result = {}
    print("RESULT " + json.dumps({"calls": result, "imports": {
        m: sys.modules[m].__file__ for m in ("master", "components") if m in sys.modules}}),
        flush=True)


def _launch(label: str, root: Path, spec: dict, work: Path, valgrind: bool) -> dict:
    """Run one case in a fresh process; its result, checked to come from ``root``, and
    with ``valgrind`` its instruction count (``I refs``)."""
    name = f"{label}-{spec['variant']}-{spec.get('stop_steps', 'calls')}"
    log = work / f"{name}.valgrind"
    env = dict(os.environ, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join(p for p in (str(root), os.environ.get("PYTHONPATH"))
                                          if p))
    command = [sys.executable, str(Path(__file__).resolve()), "--worker",
               json.dumps({**spec, "root": str(root), "out": str(work / name)})]
    if valgrind:
        command = ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--branch-sim=no",
                   f"--cachegrind-out-file={work / name}.cg", f"--log-file={log}", *command]
    proc = subprocess.run(command, capture_output=True, text=True, env=env, cwd=root)
    said = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not said:
        raise SystemExit(f"{name}: exit {proc.returncode}: {proc.stderr.strip()[-600:]}")
    result = json.loads(said[-1][7:])
    for module, path in result["imports"].items():
        if not Path(path).resolve().is_relative_to(root.resolve()):
            raise SystemExit(f"{name}: imported {module} from {path}, not from {root}")
    if valgrind:
        found = re.search(r"I\s+refs:\s+([\d,]+)", log.read_text())
        if found is None:
            raise SystemExit(f"{name}: no instruction count in {log}")
        result["instructions"] = int(found.group(1).replace(",", ""))
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ssp", type=Path, help="an already built paper.ssp (default: build "
                        "this checkout's into a temporary folder)")
    parser.add_argument("--baseline-master", type=Path, action="append", default=[],
                        metavar="CHECKOUT", help="another checkout of this repository, counted "
                        "the same way on the same FMUs (repeatable)")
    parser.add_argument("--variants", default="a0s,as", help="of: as, a0s (default both)")
    parser.add_argument("--measure", default=",".join(MEASURES),
                        help="of: instructions (valgrind, about 1 min per run), calls "
                        "(cProfile, seconds) (default both)")
    parser.add_argument("--steps", type=int, default=1440,
                        help="macro steps between the two runs of a case (default 1440)")
    parser.add_argument("--base-steps", type=int, default=144,
                        help="macro steps of the shorter run (default 144)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker(json.loads(args.worker))
    variants = [v for v in args.variants.split(",") if v]
    measures = [m for m in args.measure.split(",") if m]
    for option, given, known in (("--variants", variants, VARIANTS),
                                 ("--measure", measures, MEASURES)):
        unknown = sorted(set(given) - set(known))
        if unknown or not given:
            parser.error(f"{option}: unknown {', '.join(unknown) or 'nothing given'} "
                         f"(known: {', '.join(known)})")
    if args.steps < 1 or args.base_steps < 1:
        parser.error("--steps and --base-steps must be at least 1")
    if args.ssp is not None and not args.ssp.is_file():
        parser.error(f"--ssp {args.ssp}: no such file")
    if "instructions" in measures and shutil.which("valgrind") is None:
        parser.error("--measure instructions needs valgrind (Debian: apt install valgrind)")
    sys.path.insert(0, str(HERE))
    from bench import build_paper, checkout_label

    roots = {"ours": ROOT}
    for c in args.baseline_master:  # two checkouts at one commit: told apart by folder
        label = checkout_label(c)
        roots[label if label not in roots else f"{label}@{c.name}"] = c.resolve()
    for root in roots.values():
        if not (root / "master" / "__init__.py").is_file():
            parser.error(f"--baseline-master {root}: no master package there")
    base, total = args.base_steps, args.base_steps + args.steps
    with tempfile.TemporaryDirectory(prefix="bench-step-work-") as tmp:
        work = Path(tmp)
        ssp = args.ssp or build_paper(work / "build")
        common = {"ssp": str(ssp), "base": base, "steps": args.steps}
        jobs = []  # (label, variant, what, spec, valgrind)
        for label in roots:
            for v in variants:
                spec = {**common, "variant": v, "every": VARIANTS[v]}
                if "calls" in measures:
                    jobs.append((label, v, "calls", {**spec, "profile": True}, False))
                if "instructions" in measures:
                    jobs += [(label, v, n, {**spec, "profile": False, "stop_steps": n}, True)
                             for n in (base, total)]
        print(f"{len(jobs)} runs of master.simulate on {ssp}, {os.cpu_count()} at a time",
              flush=True)
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            results = dict(zip([j[:3] for j in jobs], pool.map(
                lambda j: _launch(j[0], roots[j[0]], j[3], work, j[4]), jobs)))
    width = max(10, *map(len, roots))
    print(f"{'checkout':{width}} {'variant':8} {'instructions/step':>18} {'ours / it':>10} "
          f"{'calls/step':>11} {'ours / it':>10}")
    for v in variants:
        ours = {}
        for label in roots:
            row = [f"{label:{width}} {v:8}"]
            if "instructions" in measures:
                n = (results[label, v, total]["instructions"]
                     - results[label, v, base]["instructions"]) / args.steps
                ours.setdefault("instructions", n)
                row.append(f"{n:18,.0f} {ours['instructions'] / n:10.4f}")
            else:
                row.append(f"{'':18} {'':10}")
            if "calls" in measures:
                calls = results[label, v, "calls"]["calls"]
                ours.setdefault("calls", calls)
                n, mine = sum(calls.values()), sum(ours["calls"].values())
                row.append(f"{n:11.2f} {mine / n:10.4f}")
            print(" ".join(row))
            if "calls" in measures and label != "ours":
                differ = {k: (ours["calls"].get(k, 0), calls.get(k, 0))
                          for k in set(ours["calls"]) | set(calls)
                          if abs(ours["calls"].get(k, 0) - calls.get(k, 0)) > 1e-9}
                for k, (a, b) in sorted(differ.items()):
                    print(f"{'':{width + 10}} calls/step of {k}: ours {a:g}, {label} {b:g}")
                if not differ:
                    print(f"{'':{width + 10}} every function called as often per step as ours")
    print(f"(per step: the difference between runs of {total} and {base} macro steps, "
          f"/ {args.steps})")


if __name__ == "__main__":
    main()
