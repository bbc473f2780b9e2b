"""Swaps, both ways: someone's C Target replaces ours through a second SSD; our EKF
estimator FMU replaces the UKF (out/paper_ekf.ssp). Both loops meet the paper's claims."""
from __future__ import annotations

import json
import math
import shutil

import fmu_kit
import numpy as np
import pytest
from interop_kit import HERE, auvtrack, run_all
from lxml import etree

from auvtrack.claims import load_columns

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
C_TARGET = HERE / "c_target"


def line_target_ssp(build_dir, dest):
    """Our generated paper SSP folder with the Target component's source replaced by the C
    FMU (and the circle's parameter bindings dropped: the line's defaults are used)."""
    folder = dest / "line_ssp"
    shutil.copytree(build_dir / "paper", folder)
    fmu = fmu_kit.compile_c_fmu(C_TARGET / "line_target.c", C_TARGET / "modelDescription.xml",
                                "LineTarget", dest)
    shutil.copy2(fmu, folder / "resources" / "LineTarget.fmu")
    (folder / "resources" / "Target.fmu").unlink()
    ssd = folder / "SystemStructure.ssd"
    tree = etree.parse(str(ssd))
    (target,) = tree.xpath("//ssd:Component[@name='Target']", namespaces={"ssd": SSD_NS})
    target.set("source", "resources/LineTarget.fmu")
    for bindings in target.findall(f"{{{SSD_NS}}}ParameterBindings"):
        target.remove(bindings)
    tree.write(str(ssd), xml_declaration=True, encoding="UTF-8")
    return folder


@pytest.fixture(scope="module")
def line_runs(build_dir, tmp_path_factory):
    work = tmp_path_factory.mktemp("swap_c")
    ssp = line_target_ssp(build_dir, work)
    run_all(auvtrack("run", ssp, "--stop-time", 300, "--out", work / "master", "--no-progress",
                     "--no-report", "--strict"),
            auvtrack("run", ssp, "--engine", "libcosim", "--stop-time", 300,
                     "--out", work / "libcosim", "--no-progress", "--no-report", "--strict"))
    return work


@pytest.mark.parametrize("engine", ["master", "libcosim"])
def test_c_line_target_is_followed_at_40_m(line_runs, engine):
    out = line_runs / engine
    summary = json.loads((out / "summary.json").read_text())
    assert summary["all_passed"], summary
    c = load_columns(out / "results.csv")
    t = c["time"]
    late = t >= 60.0
    assert np.all(c["Target.y"] == 300.0) and np.all(c["Target.heading"] == 0.0)
    assert c["Target.x"][-1] == pytest.approx(300.0 + 0.4363323129985824 * 300.0)
    d = np.hypot(c["Vehicle.x"] - c["Target.x"], c["Vehicle.y"] - c["Target.y"])
    assert 38.0 <= d[late].min() and d[late].max() <= 42.0
    assert np.degrees(np.abs(c["Controller.psi_e"][late])).max() <= 2.0
    # behind the target, pointing at it: the current (0.1 m/s towards 45 deg) sets the AUV
    # about 8 m to the side of the line (measured: seen from the target at 168.5 deg,
    # heading -11.6 deg)
    end = t >= 240.0
    seen_from_target = np.degrees(np.arctan2(c["Vehicle.y"] - c["Target.y"],
                                             c["Vehicle.x"] - c["Target.x"]))[end]
    assert np.all((160.0 < seen_from_target) & (seen_from_target < 180.0))
    heading = np.degrees(np.angle(np.exp(1j * c["Vehicle.psi"][end])))
    assert np.all((-20.0 < heading) & (heading < 0.0))
    # the estimator (a constant-velocity filter) locks onto the straight line
    assert summary["ukf_rmse"] < 0.5 * summary["raw_fix_rmse"]
    assert math.hypot(c["Estimator.vx"][-1] - 0.4363, c["Estimator.vy"][-1]) < 0.05


@pytest.mark.slow
def test_ekf_variant_meets_the_paper_claims(build_dir, tmp_path):
    out = tmp_path / "ekf"
    (proc,) = run_all(auvtrack("run", build_dir / "paper_ekf.ssp", "--out", out,
                               "--no-progress", "--no-report", "--strict"))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["all_passed"] and "FAIL" not in proc.stdout
    assert 39.0 <= summary["settled_distance_min"] and summary["settled_distance_max"] <= 42.0
    assert summary["ukf_rmse"] < 0.2            # the estimator's RMSE (here the EKF's)
    run = json.loads((out / "run.json").read_text())
    assert "Estimator.alpha" not in run["parameters"]     # the EKF has no sigma points
