"""The paper loop with the Vehicle as an FMI 2.0 Model Exchange FMU (issue 15): the paper
SSD of the build with the Vehicle component's source swapped for ``fmus/VehicleME.fmu``
(same interface, no internal_step), integrated by the master (CVode, its defaults);
the paper's claims (``auvtrack.claims``) still hold, and the poses agree with the
co-simulation Vehicle's run."""
from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

import master
from auvtrack import claims
from auvtrack.claims import load_columns


def me_variant(build_dir, folder):
    """The build's paper SSP folder, copied, its Vehicle an ME FMU."""
    shutil.copytree(build_dir / "paper", folder)
    shutil.copy(build_dir / "fmus" / "VehicleME.fmu", folder / "resources")
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    assert text.count('source="resources/Vehicle.fmu"') == 1
    ssd.write_text(text.replace('source="resources/Vehicle.fmu"',
                                'source="resources/VehicleME.fmu"'))
    return ssd


def runs(build_dir, tmp_path, stop_time=None, **options):
    me = master.simulate(me_variant(build_dir, tmp_path / "paper_me"), tmp_path / "me",
                         stop_time=stop_time, parallel=(), warn=lambda w: None, **options)
    cs = master.simulate(build_dir / "paper" / "SystemStructure.ssd", tmp_path / "cs",
                         stop_time=stop_time, parallel=(), warn=lambda w: None, **options)
    return me, load_columns(me.results_path), load_columns(cs.results_path)


def test_vehicle_me_in_the_paper_loop_agrees_with_the_cs_vehicle(build_dir, tmp_path):
    me, columns, cs = runs(build_dir, tmp_path, stop_time=60.0)
    assert me.steps == 600
    # CVode rtol 1e-6 against the CS Vehicle's own integration, through the closed
    # loop: measured 7.4e-5 m over 60 s
    for name in ("Vehicle.x", "Vehicle.y"):
        assert np.abs(columns[name] - cs[name]).max() < 5e-4, name
    summary = claims.evaluate(columns, claims.Limits.from_parameters(me.parameters))
    assert not [c for c in summary.claims if c.passed is False]


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_vehicle_me_meets_the_paper_claims(build_dir, tmp_path, request, algorithm):
    """The whole lap with VehicleME, beside the CS Vehicle's whole lap of the same
    algorithm (conftest's paper_lap, paper_lap_gauss_seidel: run once per test run)."""
    me = master.simulate(me_variant(build_dir, tmp_path / "paper_me"), tmp_path / "me",
                         parallel=(), warn=lambda w: None, algorithm=algorithm)
    columns = load_columns(me.results_path)
    lap = "paper_lap" if algorithm == "jacobi" else "paper_lap_gauss_seidel"
    cs = load_columns(request.getfixturevalue(lap)[0] / "results.csv")
    assert len(columns["time"]) == 14401
    summary = claims.evaluate(columns, claims.Limits.from_parameters(me.parameters))
    failed = [c for c in summary.claims if c.passed is not True]
    assert not failed, failed
    assert np.abs(columns["Vehicle.x"] - cs["Vehicle.x"]).max() < 1e-2


def test_the_solver_option_on_the_command_line(build_dir, tmp_path):
    ssd = me_variant(build_dir, tmp_path / "paper_me")

    def run(*options):
        return subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", str(ssd),
                               "--stop-time", "5", "--out", str(tmp_path / "out"),
                               "--no-progress", "--no-report", "--serial", *options],
                              capture_output=True, text=True)
    done = run("--solver", "Vehicle=cvode:rtol=1e-8,max-step=0.05")
    assert done.returncode == 0, done.stderr
    refused = run("--solver", "Target=cvode")
    assert refused.returncode == 1
    assert refused.stderr.strip().splitlines()[-1].endswith(
        "--solver 'Target=cvode': component 'Target' is not a Model Exchange FMU (those here: "
        "Vehicle)")
