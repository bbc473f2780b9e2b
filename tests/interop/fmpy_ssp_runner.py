"""FMPy's ``simulate_ssp`` on an SSP, in its own process (run as a script).

    python fmpy_ssp_runner.py SSP OUT.npy STOP_TIME STEP [--bindings]

Writes the structured array simulate_ssp returns. ``--bindings`` passes the SSD's own
parameter bindings (read by master.output.describe) as simulate_ssp's ``parameter_set``: FMPy
applies no ParameterBinding of the SSD itself. The process ends normally (exit status 0);
an FMU that crashes it at exit shows as a signal (docs/known-issues.md).
"""
import sys
from types import SimpleNamespace

import numpy as np
from fmpy.ssp.simulation import simulate_ssp

from master.output.describe import describe_ssp

if __name__ == "__main__":
    ssp, out, stop, step = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
    parameter_set = None
    if "--bindings" in sys.argv[5:]:
        parameter_set = SimpleNamespace(parameters=[
            SimpleNamespace(name=name, value=value)
            for name, value in describe_ssp(ssp).parameters.items()])
    rows = simulate_ssp(ssp, stop_time=stop, step_size=step, parameter_set=parameter_set)
    np.save(out, rows)
