"""Our master on libcosim's clock, for the comparison with libcosim (run as a script).

libcosim keeps time as integer nanoseconds: it steps from t_k = k h_ns / 1e9 with the step
t_{k+1} - t_k (as doubles), where our master steps from start + k h with h itself. The FMUs
see last-bit differences in their doStep arguments, and the Estimator's UKF (alpha 1e-3:
sigma-point weights near 1e6) amplifies them to ~1e-7 m over the paper run. This runner
replaces the master's Jacobi step (only in its own process) by one on libcosim's clock, to
show that with the same doStep arguments the two masters agree exactly.

    python clock_runner.py SSP OUT [STOP_TIME [Comp.var=value ...]]
Ends with os._exit after flushing (pythonfmu 0.7.0, docs/known-issues.md).
"""
import os
import sys

import master.algorithm as algorithm
from master import simulate


def advance_on_nanoseconds(self, k, m):
    assert m == 1 and self.uniform, "clock_runner: plain Jacobi only"
    ex, h_ns = self.ex, round(self.exp.step_size * 1e9)
    start_ns = round(self.exp.start_time * 1e9)
    t0, t1 = (start_ns + k * h_ns) / 1e9, (start_ns + (k + 1) * h_ns) / 1e9
    for i in range(len(ex.slaves)):
        ex.step(i, t0, t1 - t0)
    ex.read()
    ex.write()


if __name__ == "__main__":
    algorithm.Jacobi.advance = advance_on_nanoseconds
    stop = float(sys.argv[3]) if len(sys.argv) > 3 else None
    params = dict(a.split("=", 1) for a in sys.argv[4:])
    result = simulate(sys.argv[1], sys.argv[2], stop_time=stop, parameters=params)
    print(result.results_path)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
