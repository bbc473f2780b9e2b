"""The exported FMUs where no Python of this machine can be seen: each co-simulation FMU of
``auvtrack export``, N runs in the C host (auvtrack/check/hosts/fmi2_host.c) started from
``/`` with an empty environment, inside a mount namespace in which every Python of the
machine, the checkout, its venv and the build cache are covered by empty tmpfs
(``auvtrack.check.selfcontained``), and once outside. Prints, per FMU, the runs that ended
0 and those whose printed outputs equal the run outside, bit for bit, and the median wall
time of one run.

    .venv/bin/python benchmarks/hidden_python_runs.py [--runs 20] [--steps 100]

Needs root or user namespaces (``unshare``) and a C compiler; exits 1 if any run failed.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import read_model_description

from auvtrack.check import c_host
from auvtrack.check.runs import host_options
from auvtrack.check.selfcontained import HIDE, hidden_folders, namespace_command


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="hidden runs per FMU (20)")
    parser.add_argument("--steps", type=int, default=100, help="steps of each run (100)")
    args = parser.parse_args()
    namespace = namespace_command()
    if isinstance(namespace, str):
        sys.exit(f"hidden_python_runs: {namespace}")
    hidden = hidden_folders()
    failed = 0
    with tempfile.TemporaryDirectory(prefix="hidden_runs_", dir="/tmp") as work:
        work = Path(work)
        subprocess.run([sys.executable, "-m", "auvtrack", "export", str(work / "export")],
                       check=True, capture_output=True)
        exe = c_host.compile_host(work)
        print(f"hidden: {', '.join(hidden)}")
        print(f"{'FMU':<14} {'exit 0':>8} {'same outputs':>13} {'median s':>9}")
        for fmu in sorted((work / "export" / "fmus").glob("*.fmu")):
            md = read_model_description(str(fmu))
            if md.coSimulation is None:
                continue
            folder = work / "unzipped" / fmu.stem
            with zipfile.ZipFile(fmu) as zf:
                zf.extractall(folder)
            options, _, _ = host_options(md, args.steps, 0.1)
            command = [str(exe), *map(str, options), str(folder)]
            outside = subprocess.run(command, env={}, cwd="/", capture_output=True, text=True)
            ok = same = 0
            times = []
            for _ in range(args.runs):
                began = time.perf_counter()
                run = subprocess.run([*namespace, "/bin/sh", "-c", HIDE, "hide", *hidden, "--",
                                      *command], env={}, cwd="/", capture_output=True, text=True)
                times.append(time.perf_counter() - began)
                ok += run.returncode == 0
                same += run.returncode == 0 and run.stdout == outside.stdout
            failed += (ok < args.runs) + (same < args.runs) + (outside.returncode != 0)
            print(f"{fmu.stem:<14} {ok:>5}/{args.runs:<2} {same:>10}/{args.runs:<2} "
                  f"{statistics.median(times):>9.2f}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
