"""Start-up of whole commands, as a user runs them, this checkout against others.

    git worktree add --detach /tmp/base COMMIT
    .venv/bin/python benchmarks/startup.py --baseline /tmp/base [--rounds 7]

Each command runs in a fresh process with this venv's Python, the checkout's packages first
on ``PYTHONPATH`` (so another checkout runs its own ``auvtrack``, ``master``, ``fmus`` and
``components``, and builds and runs its own FMUs): ``auvtrack --help``, and the paper SSP's
``auvtrack run --stop-time 0.1`` (start-up and one step: build cache, SSP and FMU
extraction, FMU instantiation, initialization). Each checkout's build and extractions are
made once before timing (the warm start a user has from the second run on). The checkouts
run interleaved, round after round; printed: the median wall and CPU time (user + system of
the command and its children) of each, and the ratios to the first checkout.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def timed(checkout: Path, args: list[str], out: Path) -> tuple[float, float]:
    """(wall, cpu) seconds of ``python -m auvtrack ARGS`` with ``checkout`` first."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "auvtrack", *args], cwd=out, env=env,
                          capture_output=True, text=True)
    wall = time.perf_counter() - began
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 3):      # 3: a paper claim not met (0.1 s is no lap)
        sys.exit(f"{checkout}: auvtrack {' '.join(args)}: {proc.stderr.strip()[-500:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


COMMANDS = {
    "help": ["--help"],
    "run 0.1 s": ["run", "--stop-time", "0.1", "--no-report", "--no-progress", "--out", "o"],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", type=Path, action="append", default=[],
                        help="another checkout of this repository (repeatable)")
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds (7)")
    args = parser.parse_args()
    checkouts = [HERE, *(p.resolve() for p in args.baseline)]
    with tempfile.TemporaryDirectory(prefix="startup_") as tmp:
        out = Path(tmp)
        for checkout in checkouts:            # build and extract once: a warm start
            timed(checkout, COMMANDS["run 0.1 s"], out)
        got = {(c, name): [] for c in checkouts for name in COMMANDS}
        for _ in range(args.rounds):
            for name, command in COMMANDS.items():
                for checkout in checkouts:
                    got[checkout, name].append(timed(checkout, command, out))
    print(f"{args.rounds} interleaved rounds, medians (wall s / cpu s); ratio to {HERE}")
    for name in COMMANDS:
        first = None
        for checkout in checkouts:
            wall = statistics.median(w for w, _ in got[checkout, name])
            cpu = statistics.median(c for _, c in got[checkout, name])
            first = first or (wall, cpu)
            print(f"  {name:<10} {str(checkout):<28} {wall:6.2f} / {cpu:5.2f}   "
                  f"x{wall / first[0]:.2f} / x{cpu / first[1]:.2f}")


if __name__ == "__main__":
    main()
