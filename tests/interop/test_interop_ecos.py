"""Ecos (PyPI ecospy) runs our paper .ssp with its own program, ``ecos simulate``, in a
process that ends normally, and agrees with our master (docs/interop.md)."""
from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest
from lxml import etree

from auvtrack.claims import load_columns
from auvtrack.engines import ecos

try:
    ecos.check()
    UNAVAILABLE = None
except ecos.EcosUnavailable as e:
    UNAVAILABLE = str(e)
pytestmark = pytest.mark.skipif(UNAVAILABLE is not None, reason=f"Ecos cannot run: {UNAVAILABLE}")

TRAJECTORIES = ("Vehicle.x", "Vehicle.y", "Vehicle.psi", "Target.x", "Target.y")
# Ecos prints Reals with six decimals (up to 5e-7 off), passes doStep h = 0.1 itself where
# our master passes t_{k+1} - t_k of its nanosecond clock (last-bit differences that the UKF
# carries to the pose: 3.4e-7 m measured the same way against libcosim, docs/interop.md).
# Measured: Vehicle x, y 7.8e-7, 7.5e-7 m, psi 5.1e-7 rad; Target 5e-7 m (rounding only).
TOLERANCE = 1e-6
SSD_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


def run_ecos(ssp, folder, **options) -> subprocess.CompletedProcess:
    """``ecos simulate`` in ``folder``, in a process of its own; it must end normally. Its
    TMPDIR is ``folder/tmp``: Ecos 0.7 leaves the .ssp it extracted there
    (``ecos_ssp_<uuid>``) after every run, a successful one too."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tmp").mkdir(exist_ok=True)
    proc = subprocess.run(ecos.command(ssp, **options), cwd=folder, capture_output=True,
                          text=True, timeout=600,
                          env={**os.environ, "TMPDIR": str(folder / "tmp")})
    assert proc.returncode == 0, (f"ecos exit status {proc.returncode}: "
                                  f"{(proc.stderr or proc.stdout)[-2000:]}")
    return proc


@pytest.mark.slow
def test_paper_run_agrees_with_our_master(paper_ssp, paper_lap, tmp_path):
    """The whole paper run (1440 s, 14400 steps of 0.1 s) in Ecos, beside ours; the vehicle
    and target trajectories agree within 1e-6 m (and rad) on every one of the 14401 rows.
    (Slow: 5.5 s on an idle machine, 40 s while other jobs held both cores.)"""
    folder = tmp_path / "ecos"
    folder.mkdir()
    config = ecos.write_csv_config(folder / "log.xml", TRAJECTORIES)
    run_ecos(paper_ssp, folder, stop_time=1440, step_size=0.1,
             parameter_set="initial_conditions", csv_config=config, log_level="warn")
    theirs = ecos.read_results(ecos.result_file(folder, paper_ssp))
    mine = load_columns(paper_lap[0] / "results.csv")
    assert len(theirs["time"]) == len(mine["time"]) == 14401
    assert np.max(np.abs(theirs["time"] - mine["time"])) < 1e-9
    assert (theirs["Vehicle.x"][0], theirs["Vehicle.y"][0]) == (270.0, 310.0)
    diff = {name: float(np.max(np.abs(theirs[name] - mine[name]))) for name in TRAJECTORIES}
    print("max |ours - Ecos|:", diff)
    assert max(diff.values()) <= TOLERANCE, diff
    # the target moves on time alone: there, only the rounding to six decimals differs
    assert max(diff["Target.x"], diff["Target.y"]) <= 5e-7 + 1e-9, diff
    assert abs(theirs["Vehicle.x"][-1] - 270.0) > 1.0   # it did move


def test_ecos_applies_the_one_named_parameter_set(build_dir, tmp_path):
    """Ecos gathers the SSD's parameter sets by name, inline or .ssv, and applies only the
    one --parameterSet names: our inline sets are named "paper", the Vehicle's .ssv
    "initial_conditions". A copy of our SSP with an inline Target radius of 50 m shows it."""
    ssp = tmp_path / "radius50"
    shutil.copytree(build_dir / "paper", ssp)
    tree = etree.parse(str(ssp / "SystemStructure.ssd"))
    (radius,) = tree.xpath("//ssd:Component[@name='Target']//ssv:Parameter[@name='radius']"
                           "/ssv:Real", namespaces=SSD_NS)
    radius.set("value", "50.0")
    tree.write(str(ssp / "SystemStructure.ssd"), xml_declaration=True, encoding="UTF-8")
    seen = {}
    for name in (None, "paper", "initial_conditions", "no_such_set"):
        folder = tmp_path / f"run_{name}"
        run_ecos(ssp, folder, stop_time=1.0, step_size=0.1, parameter_set=name, log_level="warn")
        c = ecos.read_results(ecos.result_file(folder, ssp))
        seen[name] = (c["Target.radius"][0], c["Vehicle.x"][0])
    assert seen == {None: (100.0, 0.0), "paper": (50.0, 0.0),
                    "initial_conditions": (100.0, 270.0), "no_such_set": (100.0, 0.0)}



def test_our_master_chooses_parameter_sets_by_name_as_ecos_does(build_dir, tmp_path):
    """``--parameter-set NAME`` (ours) and ``--parameterSet NAME`` (Ecos) apply the same
    sets of our SSP: on a copy whose Vehicle has, after its initial_conditions.ssv, an inline
    set "paper" that puts it at x0 = 5, initial_conditions gives x = 270 and paper 5 in both.
    Before, ours refused the Vehicle's own .ssv ("parameter 'x0': expected
    Component.variable") and knew no inline set by name."""
    from master import simulate
    ssp = tmp_path / "named"
    shutil.copytree(build_dir / "paper", ssp)
    tree = etree.parse(str(ssp / "SystemStructure.ssd"))
    (bindings,) = tree.xpath("//ssd:Component[@name='Vehicle']/ssd:ParameterBindings",
                             namespaces=SSD_NS)
    bindings.append(etree.fromstring(
        f'<ssd:ParameterBinding xmlns:ssd="{SSD_NS["ssd"]}" xmlns:ssv="{SSD_NS["ssv"]}">'
        '<ssd:ParameterValues><ssv:ParameterSet version="1.0" name="paper"><ssv:Parameters>'
        '<ssv:Parameter name="x0"><ssv:Real value="5.0"/></ssv:Parameter>'
        '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>'))
    tree.write(str(ssp / "SystemStructure.ssd"), xml_declaration=True, encoding="UTF-8")
    theirs, ours = {}, {}
    for name in ("initial_conditions", "paper"):
        folder = tmp_path / f"ecos_{name}"
        run_ecos(ssp, folder, stop_time=1.0, step_size=0.1, parameter_set=name, log_level="warn")
        theirs[name] = ecos.read_results(ecos.result_file(folder, ssp))["Vehicle.x"][0]
        r = simulate(ssp, tmp_path / f"ours_{name}", stop_time=0.2, parameter_sets=[name])
        ours[name] = load_columns(r.results_path)["Vehicle.x"][0]
    assert theirs == ours == {"initial_conditions": 270.0, "paper": 5.0}


def test_result_file_and_usage_errors(paper_ssp, tmp_path):
    """Ecos names its CSV after the SSP file, in its working folder; a second
    --parameterSet is a usage error (exit status 114)."""
    assert ecos.result_file(tmp_path, paper_ssp) == tmp_path / "paper.csv"
    argv = ecos.command(paper_ssp, stop_time=1, step_size=0.1, parameter_set="a") + [
        "--parameterSet", "b"]
    proc = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=60,
                          env={**os.environ, "TMPDIR": str(tmp_path)})
    assert proc.returncode == 114 and "--parameterSet" in proc.stderr
    with pytest.raises(ValueError, match="not a Component.variable"):
        ecos.write_csv_config(tmp_path / "bad.xml", ["Vehicle"])
