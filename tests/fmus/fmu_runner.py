"""Run one FMU with fmpy.simulate_fmu in a fresh process (so that the FMU's bundled copy of
the components runs, not the test process's): python fmu_runner.py FMU CASE.npz OUT.npy

CASE.npz holds: 'inputs' (structured array with 'time' and input names, or empty),
'params' (JSON text of start values), 'stop_time', 'step'.
"""
import json
import sys

import fmpy
import numpy as np

fmu, case_path, out_path = sys.argv[1:4]
case = np.load(case_path, allow_pickle=False)
inputs = case["inputs"] if case["inputs"].size else None
result = fmpy.simulate_fmu(fmu, start_time=0.0, stop_time=float(case["stop_time"]),
                           output_interval=float(case["step"]),
                           start_values=json.loads(str(case["params"])), input=inputs)
np.save(out_path, result, allow_pickle=False)
