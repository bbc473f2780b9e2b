"""End to end: the `auvtrack` CLI builds nothing here (the session fixture did), runs the
paper SSP with the fmpy master on the five real FMUs, and the results meet the paper."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from auvtrack.claims import load_columns


def auvtrack(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


@pytest.fixture
def paper_run(paper_lap):
    """The default scenario, 1440 s at 0.1 s, seed 1 (conftest: run once per test run)."""
    return paper_lap


@pytest.mark.slow
def test_paper_claims_hold(paper_run):
    out, stdout = paper_run
    c = load_columns(out / "results.csv")
    t = c["time"]
    assert len(t) == 14401 and t[0] == 0.0 and t[-1] == pytest.approx(1440.0)
    d = np.hypot(c["Vehicle.x"] - c["Target.x"], c["Vehicle.y"] - c["Target.y"])
    late = t >= 60.0
    assert d.min() > 20.0                                    # never closer than l_l
    assert 30.0 <= d[late].min() and d[late].max() <= 50.0   # Fig. 9
    assert np.degrees(np.abs(c["Controller.psi_e"][late])).max() <= 2.0   # Fig. 8
    assert d.max() <= 60.0 and c["Sonar.valid"].min() == 1.0  # always within sonar range
    coast = c["Controller.distance"] <= 40.0
    assert coast.sum() > 0 and np.all(c["Controller.F"][coast] == 0.0)
    assert c["Controller.F"].max() > 0.0
    ukf = np.hypot(c["Estimator.x"] - c["Target.x"], c["Estimator.y"] - c["Target.y"])[late]
    summary = json.loads((out / "summary.json").read_text())
    assert math.sqrt(np.mean(ukf ** 2)) == pytest.approx(summary["ukf_rmse"])
    assert summary["ukf_rmse"] <= 0.5 * summary["raw_fix_rmse"]
    assert 0.5 < summary["raw_fix_rmse"] < 1.5              # sigma 0.5 m, 1 deg at ~40 m
    assert summary["all_passed"] and stdout.count("PASS") == 6 and "FAIL" not in stdout
    assert (out / "report.html").is_file() and (out / "fig9_distance.png").is_file()


@pytest.mark.slow
def test_first_row_is_the_state_after_initialization(paper_run):
    out, _ = paper_run
    c = load_columns(out / "results.csv")
    row = {name: values[0] for name, values in c.items()}
    assert (row["Vehicle.x"], row["Vehicle.y"]) == (270.0, 310.0)
    assert row["Vehicle.psi"] == math.atan2(-10.0, 30.0)
    assert (row["Target.x"], row["Target.y"]) == (300.0, 300.0)
    # connected inputs carry the sources' initial values, not a default 0
    assert row["Sonar.auv_x"] == 270.0 and row["Sonar.target_y"] == 300.0
    assert row["Sonar.valid"] == 1.0 and row["Sonar.ping_count"] == 1.0
    assert row["Estimator.initialized"] == 1.0 and abs(row["Estimator.x"] - 300.0) < 3.0
    assert row["Controller.target_valid"] == 1.0
    assert row["Controller.T"] != 0.0 and row["Vehicle.T"] == row["Controller.T"]


def test_same_seed_same_bytes_other_seed_other_noise(paper_ssp, tmp_path):
    runs = {}
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        proc = auvtrack("run", paper_ssp, "--stop-time", 30, "--param", f"Sonar.seed={seed}",
                        "--out", tmp_path / name, "--no-progress", "--no-report")
        assert proc.returncode == 0, proc.stderr
        runs[name] = (tmp_path / name / "results.csv").read_bytes()
    assert runs["a"] == runs["b"]
    assert runs["a"] != runs["c"]
    a, c = load_columns(tmp_path / "a" / "results.csv"), load_columns(tmp_path / "c" / "results.csv")
    assert np.array_equal(a["Target.x"], c["Target.x"])      # the noise differs, not the target
    assert not np.array_equal(a["Sonar.range"], c["Sonar.range"])


def test_help_explains_run():
    proc = auvtrack("run", "--help")
    assert proc.returncode == 0
    for word in ("--stop-time", "--param", "--algorithm", "results.csv", "exit status"):
        assert word in proc.stdout
