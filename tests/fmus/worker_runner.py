"""Run one FMU with fmpy.simulate_fmu and count the FMU's worker processes (needs only fmpy
and numpy, so any Python with fmpy runs it): python worker_runner.py FMU CASE.npz OUT.npy

CASE.npz as for fmu_runner.py. Prints one JSON line: {"during": worker processes that are
children of this process after the first step, "after": after simulate_fmu returned}.
"""
import json
import os
import sys

import fmpy
import numpy as np


def workers() -> int:
    """Children of this process running auvtrack_fmu_worker (directly or via ld.so)."""
    me, n = os.getpid(), 0
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                command = f.read()
        except OSError:
            continue
        if int(fields[1]) == me and fields[0] != "Z" and b"auvtrack_fmu_worker" in command:
            n += 1
    return n


fmu, case_path, out_path = sys.argv[1:4]
case = np.load(case_path, allow_pickle=False)
inputs = case["inputs"] if case["inputs"].size else None
seen = []


def step_finished(time, recorder) -> bool:
    if not seen:
        seen.append(workers())
    return True


result = fmpy.simulate_fmu(fmu, start_time=0.0, stop_time=float(case["stop_time"]),
                           output_interval=float(case["step"]),
                           start_values=json.loads(str(case["params"])), input=inputs,
                           step_finished=step_finished)
np.save(out_path, result, allow_pickle=False)
print(json.dumps({"during": seen[0], "after": workers()}))
