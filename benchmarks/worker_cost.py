"""What the worker process costs (docs/design.md, "The worker process"): per FMU, the time of
one co-simulation step in the host's process and through the worker, and the worker's
start-up.

    python benchmarks/worker_cost.py [--build-dir build] [--steps 2000] [--repeat 5]
                                     [--other-python PYTHON_WITH_FMPY]

Each figure comes from a child process (fmpy's FMU2Slave over ctypes, so the same host code
for every mode) that instantiates one FMU, initializes it and then times, after 200 warm-up
steps, REPEAT rounds of STEPS steps, keeping the fastest round:

- ``doStep``: fmi2DoStep alone (one round trip through the worker);
- ``step``: what a master does per step: fmi2SetReal of every Real input, fmi2DoStep,
  fmi2GetReal of every Real output (three round trips);
- ``start``: fmi2Instantiate through fmi2ExitInitializationMode, in a fresh process (the
  worker's: spawning it, its Python starting and importing the FMU's modules).

Modes: ``in-process`` (the build's Python, AUVTRACK_FMU_ISOLATE=never), ``worker`` (the same
Python, AUVTRACK_FMU_ISOLATE=worker), and with --other-python ``worker (3.x)``: that Python
(another version, with fmpy), where the worker is chosen by itself. Figures only, no
assertion: wall time on a shared machine scatters; run it on a quiet one.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

MODELS = ("Target", "Vehicle", "Sonar", "Estimator", "Controller", "EkfEstimator")

CHILD = r"""
import json, sys, tempfile, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, steps, repeat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
md = read_model_description(fmu)
folder = extract(fmu, tempfile.mkdtemp(prefix="worker_cost_"))
real = lambda causality: [v.valueReference for v in md.modelVariables
                          if v.causality == causality and v.type == "Real"]
inputs, outputs = real("input"), real("output")
start = time.perf_counter()
s = FMU2Slave(guid=md.guid, unzipDirectory=folder,
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
s.instantiate(loggingOn=False)
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.exitInitializationMode()
started = time.perf_counter() - start
h, t = 0.01, 0.0
values = [0.0] * len(inputs)
for _ in range(200):
    s.doStep(t, h); t += h
def best(step):
    global t
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        for _ in range(steps):
            step(); t += h
        times.append((time.perf_counter_ns() - t0) / steps / 1000)
    return min(times)
def full():
    if inputs:
        s.setReal(inputs, values)
    s.doStep(t, h)
    s.getReal(outputs)
out = {"start": started, "doStep": best(lambda: s.doStep(t, h)), "step": best(full)}
s.terminate(); s.freeInstance()
print(json.dumps(out))
"""


def measure(python: str, fmu: Path, mode: str | None, steps: int, repeat: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "AUVTRACK_FMU_ISOLATE"}
    if mode:
        env["AUVTRACK_FMU_ISOLATE"] = mode
    proc = subprocess.run([python, "-c", CHILD, str(fmu), str(steps), str(repeat)],
                          capture_output=True, text=True, env=env, cwd="/", timeout=900)
    if proc.returncode != 0:
        sys.exit(f"{fmu.name} ({mode}): {proc.stderr.strip()[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def version_of(python: str) -> str:
    return subprocess.run([python, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                          capture_output=True, text=True, check=True).stdout.strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build-dir", type=Path, default=Path("build"))
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--other-python", help="another Python version, with fmpy installed")
    args = parser.parse_args(argv)
    fmus = args.build_dir / "fmus"
    if not (fmus / "Target.fmu").is_file():
        sys.exit(f"no FMUs in {fmus}: run `auvtrack build --build-dir {args.build_dir}`")
    modes = [("in-process", sys.executable, "never"), ("worker", sys.executable, "worker")]
    if args.other_python:
        modes.append((f"worker ({version_of(args.other_python)})", args.other_python, None))
    rows = {}
    for model in MODELS:
        rows[model] = {label: measure(python, fmus / f"{model}.fmu", mode, args.steps,
                                      args.repeat) for label, python, mode in modes}
        print(f"measured {model}", file=sys.stderr)
    labels = [label for label, _, _ in modes]
    print(f"us per call (best of {args.repeat} x {args.steps} steps); start in ms; "
          f"ratio = worker / in-process")
    header = f"{'FMU':<13}" + "".join(f"{'doStep ' + l:>26}" for l in labels)
    header += "".join(f"{'step ' + l:>24}" for l in labels)
    header += "".join(f"{'start ' + l:>24}" for l in labels)
    print(header)
    for model, by in rows.items():
        base = by["in-process"]
        line = f"{model:<13}"
        for key, width in (("doStep", 26), ("step", 24)):
            for label in labels:
                v = by[label][key]
                cell = f"{v:.1f}" if label == "in-process" else f"{v:.1f} (x{v / base[key]:.1f})"
                line += f"{cell:>{width}}"
        for label in labels:
            line += f"{by[label]['start'] * 1000:>24.0f}"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
