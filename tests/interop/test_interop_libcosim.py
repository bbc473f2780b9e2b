"""OSP libcosim runs our paper .ssp unchanged (``auvtrack run --engine libcosim``, in a child
process) and agrees with our master, row by row (docs/interop.md)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import zipfile

import numpy as np
import pytest

import fmu_kit
from interop_kit import HERE, ROOT, auvtrack, differences, input_columns, run_all
from auvtrack.claims import load_columns
from auvtrack.engines import libcosim
from master import simulate
from shared import MINE, other_pythons, venv_with

LENGTHS = ("Vehicle.x", "Vehicle.y", "Target.x", "Target.y", "Estimator.x", "Estimator.y",
           "Sonar.range", "Controller.distance")
ANGLES = ("Vehicle.psi", "Sonar.bearing", "Controller.psi_e", "Controller.psi_d")


def one_line_error(proc, code=1):
    assert proc.returncode == code, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auvtrack: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def test_short_run_matches_our_master_exactly(paper_ssp, tmp_path):
    """20 s with another seed (a --param through libcosim's initial values): libcosim and our
    master (both on a whole-nanosecond clock) agree in every bit of every shared value."""
    lc, ours = tmp_path / "lc", tmp_path / "ours"
    procs = run_all(
        auvtrack("run", paper_ssp, "--engine", "libcosim", "--stop-time", 20,
                 "--param", "Sonar.seed=7", "--out", lc, "--no-progress", "--no-report"),
        auvtrack("run", paper_ssp, "--stop-time", 20, "--param", "Sonar.seed=7", "--out", ours,
                 "--no-progress", "--no-report"))
    assert "200 steps of 0.1 s" in procs[0].stdout
    exact = differences(ours / "results.csv", lc / "results.csv", input_columns(paper_ssp))
    assert max(exact.values()) == 0.0, exact
    # same layout: the header is ours, the rows are ours without the first
    head = lambda p: (p / "results.csv").read_text().splitlines()[0]
    assert head(lc) == head(ours)
    c = load_columns(lc / "results.csv")
    assert c["time"][0] == 0.1 and c["time"][-1] == 20.0 and len(c["time"]) == 200
    assert c["time"][2] == 0.3          # libcosim's clock: integer nanoseconds
    run = json.loads((lc / "run.json").read_text())
    assert run["algorithm"].startswith("libcosim") and run["steps"] == 200
    assert run["parameters"]["Sonar.seed"] == 7 and run["parameters"]["Vehicle.x0"] == 270.0


@pytest.mark.slow
def test_full_paper_run_agrees_with_our_master(paper_ssp, paper_lap, tmp_path):
    """The whole paper run (1440 s, 14400 steps): every column of every shared row, bit for
    bit (the issue asks for 1e-9 m and 1e-9 rad). Both masters keep time in whole
    nanoseconds and pass doStep t_{k+1} - t_k; with a float clock (start + k h, step h) the
    UKF amplified the last-bit step differences to 3.4e-7 m (docs/interop.md)."""
    lc, ours = tmp_path / "lc", paper_lap[0]
    procs = run_all(
        auvtrack("run", paper_ssp, "--engine", "libcosim", "--out", lc, "--no-progress",
                 "--no-report", "--strict"))
    exact = differences(ours / "results.csv", lc / "results.csv", input_columns(paper_ssp))
    print("max |ours - libcosim|:", json.dumps(exact))
    assert len(exact) == 57
    assert max(exact[k] for k in LENGTHS) <= 1e-9 and max(exact[k] for k in ANGLES) <= 1e-9
    assert max(exact.values()) == 0.0, exact
    assert "PASS" in procs[0].stdout and "FAIL" not in procs[0].stdout
    summary = json.loads((lc / "summary.json").read_text())
    assert summary["all_passed"]


def test_the_libcosim_process_exits_normally(paper_ssp, tmp_path):
    """The child process that runs libcosim (the worker) ends normally, with Python's own
    finalization and the FMUs' unload-time code, not ``os._exit``: its exit status is 0
    after its result. (``auvtrack run --engine libcosim`` fails on any other status, so the
    other tests here need it too.) With pythonfmu 0.7.0's binary in the FMUs this died of
    SIGABRT at exit in 4 of 20 runs (docs/interop.md, the host matrix)."""
    request = libcosim.worker_request(paper_ssp, tmp_path / "o", stop_time=5)
    proc = subprocess.run(libcosim.WORKER, input=json.dumps(request), capture_output=True,
                          text=True, cwd=tmp_path, env=libcosim.worker_environment(),
                          timeout=300)
    status = (signal.Signals(-proc.returncode).name if proc.returncode < 0
              else f"exit status {proc.returncode}")
    assert proc.returncode == 0, f"the libcosim process ended with {status}: {proc.stderr[-2000:]}"
    reports = proc.stdout.splitlines()
    assert reports[-1].startswith("result ") and reports[-2] == "progress 50", reports[-3:]
    assert json.loads(reports[-1].partition(" ")[2])["rows"] == 50


def test_master_only_options_are_refused(paper_ssp, tmp_path):
    for option in (["--rollback"], ["--algorithm", "gauss-seidel"], ["--record", "Vehicle.*"],
                   ["--step-multiple", "Sonar=2"], ["--real-time"]):
        proc = subprocess.run(auvtrack("run", paper_ssp, "--engine", "libcosim", *option,
                                       "--out", tmp_path / "o"),
                              capture_output=True, text=True, cwd=ROOT)
        line = one_line_error(proc, code=2)
        assert option[0] in line and "libcosim" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("param, message", [
    ("Sonar.sed=7", "libcosim knows no variable 'Sonar.sed'"),
    ("Sonar.range=7", "'Sonar.range' cannot be set (causality output)"),
    ("Sonar.seed=seven", "'seven' is not an Integer"),
    ("Nobody.x=1", "no component 'Nobody'"),
])
def test_bad_param_is_one_line(paper_ssp, tmp_path, param, message):
    proc = subprocess.run(auvtrack("run", paper_ssp, "--engine", "libcosim", "--stop-time", 1,
                                   "--param", param, "--out", tmp_path / "o"),
                          capture_output=True, text=True, cwd=ROOT)
    assert message in one_line_error(proc)
    assert not list((tmp_path / "o").glob("results*")) and not list((tmp_path / "o").glob(".results-*"))


SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="Crash">
  <ssd:System name="Crash">
    <ssd:Elements>
      <ssd:Component name="Circle" type="application/x-fmu-sharedlibrary" source="resources/CircleC_crash.fmu">
        <ssd:Connectors>
          <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1">
    <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>
      <osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm></ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def test_an_fmu_that_crashes_libcosims_process_is_one_line(tmp_path):
    fmu = fmu_kit.build_c_fmu(tmp_path, crash=True)
    ssp = tmp_path / "crash.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", SSD)
        zf.write(fmu, "resources/CircleC_crash.fmu")
    out, scratch = tmp_path / "out", tmp_path / "tmp"
    scratch.mkdir()
    proc = subprocess.run(auvtrack("run", ssp, "--engine", "libcosim", "--out", out),
                          capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, "TMPDIR": str(scratch)})
    assert "libcosim crashed its process (SIGSEGV)" in one_line_error(proc)
    assert not list(out.glob("results*")) and not list(out.glob(".results-*"))
    assert list(scratch.iterdir()) == []     # libcosim's extracted FMUs removed too


def test_step_that_is_not_whole_nanoseconds(paper_ssp, tmp_path):
    proc = subprocess.run(auvtrack("run", paper_ssp, "--engine", "libcosim", "--stop-time",
                                   "1e-8", "--step", "5e-10", "--out", tmp_path / "o"),
                          capture_output=True, text=True, cwd=ROOT)
    assert "whole nanoseconds" in one_line_error(proc)


# one other Python of this machine (3.12, the one the issue names, where there is one), in a
# fresh venv with only libcosimpy
_OTHERS = other_pythons()
LIBCOSIM_PYTHONS = {v: _OTHERS[v] for v in (["3.12"] if "3.12" in _OTHERS else
                                             sorted(_OTHERS, key=lambda v: v.split(".")[1].zfill(3))[-1:])}


@pytest.mark.slow
@pytest.mark.parametrize("version", sorted(LIBCOSIM_PYTHONS) or ["none"])
def test_libcosim_under_another_python_runs_our_ssp_with_our_numbers(paper_ssp, tmp_path,
                                                                     tmp_path_factory, version):
    """libcosimpy in a venv of another Python than the FMUs' (nothing of ours installed:
    ``libcosim_plain_runner.py``) runs the exported paper SSP, its FMUs each in a worker
    process (docs/design.md, "The worker process"): 20 s, every recorded value bit for bit
    ours."""
    if version == "none":
        pytest.skip(f"no Python other than {MINE} on this machine")
    made = venv_with(tmp_path_factory, LIBCOSIM_PYTHONS[version], version, ("libcosimpy",),
                     imports=("libcosimpy.CosimExecution", "libcosimpy.CosimObserver"))
    if "error" in made:
        pytest.skip(made["error"])
    names = [*LENGTHS, *ANGLES]
    theirs_csv = tmp_path / "theirs.csv"
    proc = subprocess.run([made["python"], str(HERE / "libcosim_plain_runner.py"),
                           str(paper_ssp), "200", str(theirs_csv), *names],
                          capture_output=True, text=True, timeout=600, cwd="/")
    assert proc.returncode == 0, proc.stderr[-2000:]
    ours = simulate(paper_ssp, stop_time=20, record=names, parallel=()).data
    theirs = load_columns(theirs_csv)
    assert len(theirs["time"]) == 200 and theirs["time"][-1] == 20.0
    for name in names:
        assert np.array_equal(theirs[name], np.asarray(ours[name])[1:]), name
