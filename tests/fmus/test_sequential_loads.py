"""Our FMUs load one after another in one process, each from a fresh extraction folder
that fmpy deletes after the run: no FMU depends on modules another FMU's folder held."""
import subprocess
import sys
from pathlib import Path

from fmus.build import SLAVES


def test_every_fmu_runs_after_the_others_in_one_process(build_dir):
    fmus = [str(build_dir / "fmus" / f"{m}.fmu") for m in SLAVES]
    # the Estimator before the EkfEstimator: the latter imports components.ekf
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("sequential_runner.py")),
                           *fmus, *fmus], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert [line.split()[0] for line in lines] == [Path(f).name for f in fmus * 2]
