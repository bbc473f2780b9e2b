"""The work of a macro step and of `auvtrack run`'s start-up, counted, not timed (issue 23):
guards that do not drift with the machine.

* Python function calls per macro step of the paper system, all five FMUs in this process
  (``master.Session``, as ``--serial`` runs them), counted by cProfile from the row of
  step 10 to the row of step 20: the master's loop, fmpy's calls, the FMU adapters and
  the components' arithmetic. The count is exact and repeatable (the same code makes the
  same calls whatever the load); it fails when a change adds Python work to the step.
* The modules ``auvtrack run --serial`` has imported when its first macro step begins
  (every FMU in its process, so their imports count too), and the programs the whole
  command starts (fmpy's ``ldconfig -p`` alone).

A change that adds work on purpose raises the budget here, with the new measured count.
"""
from __future__ import annotations

import cProfile
import json
import subprocess
import sys

from master import Session
from master.run import native_exchange

FIRST, LAST = 10, 20  # the rows between which the calls are counted
# measured 2026-12-22 (issue 23): 248.5 calls per step (360.5 before the step's work of
# issue 23, at d4df97f; 314.5 after its first part; 238.5 after its part 4; 302.5 when the
# UKF took its two Cholesky factors and S^-1 per step from numpy.linalg's public functions,
# ~22 calls each with their argument checks and errstate, instead of scipy's LAPACK: no
# scipy; now numpy's gufuncs behind them, components.lapack, 4 calls each: the wrapper, the
# error state set and reset, the NaN check's item); 238.5 with the serial exchange in C
# (master.run.native_exchange: one call for the 5 doSteps, 9 gets and 7 sets, and only the
# observed slots filled; this observer reads none). The count is exact (the same code
# makes the same calls, whatever the machine or its load), so the budget is the count: a
# change that adds a call per step raises it here, on purpose
CALLS_PER_STEP = 238.5
CALLS_BUDGET = 238.5
# measured 2026-12-22 (issue 23): 577 modules at the first step of `auvtrack run --serial`
# (numpy 97, master 43, filterpy 29, the five FMUs' packages ~100, each FMU's components
# with components.lapack; no networkx, no scipy: 1014 before, networkx 285 and scipy 85 of
# them, with 47 numpy modules and 23 of the standard library, unittest 9 of those, that
# only scipy imported)
MODULES_AT_FIRST_STEP = 577
MODULES_BUDGET = 600


class _Window:
    """An observer that profiles the run from the row of step FIRST to that of LAST."""

    columns = ()  # it reads no slot of the values (master.output.recorder.Observer)

    def __init__(self):
        self.profile, self.rows = cProfile.Profile(), 0

    def observe(self, time, values):
        if self.rows == FIRST:
            self.profile.enable()
        elif self.rows == LAST:
            self.profile.disable()
        self.rows += 1


def calls_per_step(session: Session) -> float:
    window = _Window()
    session.run(stop_time=(LAST + 2) * 0.1, observer=window)
    # per code object: pstats would merge functions of one name, file and line (e.g.
    # lambdas made by eval), keeping the count of one of them
    calls = sum(entry.callcount for entry in window.profile.getstats())
    # the observer's own call, which cProfile counts once per row, is not the step's work
    return (calls - (LAST - FIRST)) / (LAST - FIRST)


def test_calls_per_macro_step_within_budget(paper_ssp):
    with Session(paper_ssp) as session:
        n = calls_per_step(session)
        assert n == calls_per_step(session)  # exact: a second run (reset FMUs) counts the same
    assert n <= CALLS_BUDGET, (f"{n} Python calls per macro step, budget {CALLS_BUDGET} "
                               f"(measured {CALLS_PER_STEP} when the budget was set)")


_COUNT_AT_FIRST_STEP = """
import json, os, sys
started = []
sys.addaudithook(lambda event, args: started.append(os.path.basename(args[0]))
                 if event == "subprocess.Popen" else None)
from master.run import algorithm
from auvtrack.cli import main
first = algorithm.Jacobi.step
seen = []
def step(self, k):
    if not seen:
        seen.append(len(sys.modules))
    return first(self, k)
algorithm.Jacobi.step = step
code = main(sys.argv[1:])
print("COUNT " + json.dumps(seen))
print("LOADED " + json.dumps(sorted({m.split(".")[0] for m in sys.modules} & {"scipy", "networkx"})))
print("STARTED " + json.dumps(started))
sys.exit(code)
"""


def test_modules_imported_before_the_first_step_within_budget(paper_ssp, tmp_path):
    # the serial exchange's library compiled first (once per machine: on a machine's first
    # run the command also starts the C compiler, master.native)
    assert native_exchange.library() is not None
    proc = subprocess.run([sys.executable, "-c", _COUNT_AT_FIRST_STEP, "run", str(paper_ssp),
                           "--serial", "--stop-time", "0.1", "--no-report", "--no-progress",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("COUNT ")]
    (n,) = json.loads(line[-1][6:])
    # the paper run (an acyclic system, the UKF) needs neither, not even after its first step
    loaded = [ln for ln in proc.stdout.splitlines() if ln.startswith("LOADED ")]
    assert json.loads(loaded[-1][7:]) == []
    # the one program the whole command starts: fmpy's ``ctypes.util.find_library("c")``
    # as fmpy is imported; ours no longer did (master.workers.remote's C library: a second
    # ``ldconfig -p``; run.json's platform: ``uname -p``)
    started = [ln for ln in proc.stdout.splitlines() if ln.startswith("STARTED ")]
    assert json.loads(started[-1][8:]) == ["ldconfig"]
    assert n <= MODULES_BUDGET, (f"{n} modules imported before the first step, budget "
                                 f"{MODULES_BUDGET} (measured {MODULES_AT_FIRST_STEP})")
