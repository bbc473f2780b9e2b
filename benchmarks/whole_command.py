"""The product as a user runs it: whole ``auvtrack run`` commands of this checkout against
other checkouts, each with its own virtual environment, interleaved; medians and ratios.

    git clone -q . /tmp/old && git -C /tmp/old checkout -q COMMIT && make -C /tmp/old run
    .venv/bin/python benchmarks/whole_command.py --baseline /tmp/old [--rounds 5] [--hosts]

Every checkout runs its own ``.venv/bin/auvtrack`` (its own packages and FMUs, as a fresh
clone after ``make run`` has them) on its own paper ``.ssp`` (``auvtrack build`` in the
checkout, once before timing, which also makes the warm start a user has from the second
run on). The cases (the paper lap is 0..1440 s):

  default   auvtrack run SSP --no-report --no-progress --record Vehicle.x
  serial    the same with --serial (every FMU in the master's process)
  start-up  auvtrack run SSP --serial --stop-time 0.1 --no-report --no-progress
  start-up-default  the same without --serial (the paper's Estimator in a worker process)
  job       auvtrack run SSP --no-progress: what `make run` runs, every variable recorded,
            then summary.json, the figures and report.html

``--hosts`` adds two other hosts of this checkout's ``.ssp``, the paper lap each: OSP
libcosim (``auvtrack run --engine libcosim``, libcosimpy) and Ecos (``ecos simulate
--parameterSet initial_conditions``, logging Vehicle.x), printed as their time over this
checkout's ``default``. Each round runs every case of every checkout, the order of the
checkouts reversed every other round. Printed: the median wall and CPU time (user + system
of the command and its children) and each checkout's ratio to this one.
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
QUIET = ["--no-report", "--no-progress"]
CASES = {
    "default": [*QUIET, "--record", "Vehicle.x"],
    "serial": [*QUIET, "--record", "Vehicle.x", "--serial"],
    "start-up": [*QUIET, "--serial", "--stop-time", "0.1"],
    "start-up-default": [*QUIET, "--stop-time", "0.1"],
    "job": ["--no-progress"],
}


def timed(argv: list[str], cwd: Path, env: dict | None = None) -> tuple[float, float]:
    """(wall, cpu) seconds of the command ``argv``; exits naming it if it fails (3, a paper
    claim not met, counts as run: 0.1 s is no lap)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - began
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 3):
        sys.exit(f"{' '.join(argv)}: exit {proc.returncode}: {proc.stderr.strip()[-500:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def built_ssp(checkout: Path) -> Path:
    """The paper .ssp of ``checkout``, built by its own ``auvtrack build`` if needed."""
    program = checkout / ".venv" / "bin" / "auvtrack"
    if not program.is_file():
        sys.exit(f"{checkout}: no {program.relative_to(checkout)} (run `make run` there first)")
    proc = subprocess.run([str(program), "build"], cwd=checkout, capture_output=True, text=True)
    found = re.search(r"built (\S+\.ssp)", proc.stdout)
    if proc.returncode or not found:
        sys.exit(f"{checkout}: auvtrack build: {(proc.stderr or proc.stdout).strip()[-500:]}")
    return (checkout / found.group(1)).resolve()


def run_case(checkout: Path, ssp: Path, case: str, out: Path) -> tuple[float, float]:
    program = str(checkout / ".venv" / "bin" / "auvtrack")
    return timed([program, "run", str(ssp), *CASES[case], "--out", str(out)], out.parent)


def run_libcosim(ssp: Path, out: Path) -> tuple[float, float]:
    return timed([str(HERE / ".venv" / "bin" / "auvtrack"), "run", str(ssp), "--engine",
                  "libcosim", *QUIET, "--out", str(out)], out.parent)


def run_ecos(ssp: Path, work: Path) -> tuple[float, float]:
    """Ecos in a folder of its own, with a TMPDIR of its own (ecospy 0.7.2 leaves its
    extraction there, docs/interop.md), both removed after."""
    sys.path.insert(0, str(HERE))
    from auvtrack.engines import ecos
    folder = work / "ecos"
    (folder / "tmp").mkdir(parents=True)
    try:
        config = ecos.write_csv_config(folder / "csv.xml", ["Vehicle.x"])
        argv = ecos.command(ssp, stop_time=1440, step_size=0.1,
                            parameter_set="initial_conditions", csv_config=config)
        return timed(argv, folder, dict(os.environ, TMPDIR=str(folder / "tmp")))
    finally:
        shutil.rmtree(folder)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", type=Path, action="append", default=[],
                        help="another checkout of this repository with its own .venv "
                             "(repeatable)")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds (5)")
    parser.add_argument("--cases", default=",".join(CASES),
                        help=f"comma-separated, of {', '.join(CASES)} (all)")
    parser.add_argument("--hosts", action="store_true",
                        help="also OSP libcosim and Ecos on this checkout's .ssp")
    args = parser.parse_args()
    cases = args.cases.split(",")
    if unknown := set(cases) - set(CASES):
        parser.error(f"--cases: unknown {', '.join(sorted(unknown))}")
    checkouts = [HERE, *(p.resolve() for p in args.baseline)]
    ssps = {c: built_ssp(c) for c in checkouts}
    got: dict[tuple[str, str], list] = {}
    with tempfile.TemporaryDirectory(prefix="whole_command_") as tmp:
        work = Path(tmp)
        for c in checkouts:  # each case once before timing: extractions and caches made
            run_case(c, ssps[c], "start-up", work / "warm")
        for r in range(args.rounds):
            for case in cases:
                for c in (checkouts if r % 2 == 0 else checkouts[::-1]):
                    got.setdefault((str(c), case), []).append(
                        run_case(c, ssps[c], case, work / f"out{r}"))
            if args.hosts:
                got.setdefault(("libcosim", "default"), []).append(
                    run_libcosim(ssps[HERE], work / f"lc{r}"))
                got.setdefault(("Ecos", "default"), []).append(run_ecos(ssps[HERE], work))
            print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)
    print(f"{args.rounds} interleaved rounds, medians: wall s / cpu s; ratios wall / cpu: "
          f"this checkout ({HERE}) over a baseline, another host over this checkout")
    for case in cases:
        wall, cpu = (statistics.median(x) for x in zip(*got[str(HERE), case]))
        print(f"  {case:<16} {'this checkout':<40} {wall:7.2f} / {cpu:6.2f}")
        for c in checkouts[1:]:
            w, u = (statistics.median(x) for x in zip(*got[str(c), case]))
            print(f"  {case:<16} {str(c):<40} {w:7.2f} / {u:6.2f}   "
                  f"this / it {wall / w:.3f} / {cpu / u:.3f}")
        for host in (["libcosim", "Ecos"] if args.hosts and case == "default" else []):
            w, u = (statistics.median(x) for x in zip(*got[host, case]))
            print(f"  {case:<16} {host:<40} {w:7.2f} / {u:6.2f}   "
                  f"it / this {w / wall:.3f} / {u / cpu:.3f}")


if __name__ == "__main__":
    main()
