"""FMPy's ``simulate_ssp`` runs our paper .ssp; its results differ from ours where
docs/interop.md says, and for the reasons it gives."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from interop_kit import HERE, auvtrack, run_all
from auvtrack.claims import load_columns

RUNNER = HERE / "fmpy_ssp_runner.py"


@pytest.fixture(scope="module")
def runs(paper_ssp, tmp_path_factory):
    """60 s at 0.1 s: simulate_ssp with the SSD's bindings passed as its parameter_set, 1 s
    without them, and our master."""
    work = tmp_path_factory.mktemp("fmpy_ssp")
    run_all([sys.executable, str(RUNNER), str(paper_ssp), str(work / "bound.npy"), "60", "0.1",
             "--bindings"],
            [sys.executable, str(RUNNER), str(paper_ssp), str(work / "plain.npy"), "1", "0.1"],
            auvtrack("run", paper_ssp, "--stop-time", 60, "--out", work / "ours",
                     "--no-progress", "--no-report"))
    return (np.load(work / "bound.npy"), np.load(work / "plain.npy"),
            load_columns(work / "ours" / "results.csv"))


def test_same_columns_and_the_row_at_t_is_the_state_at_t_plus_h(runs):
    fmpy, _, ours = runs
    assert list(fmpy.dtype.names) == list(ours)
    assert len(fmpy) == 600 and fmpy["time"][0] == 0.0 and fmpy["time"][-1] == pytest.approx(59.9)
    # the Target has no inputs: its values are the same, one row apart
    assert np.max(np.abs(fmpy["Target.x"] - ours["Target.x"][1:])) < 1e-9
    assert ours["Target.x"][0] == 300.0 and fmpy["Target.x"][0] != 300.0


def test_no_initialization_every_connector_starts_at_zero(runs):
    fmpy, _, ours = runs
    # ours: the first row is the state after initialization, with a real first ping
    assert ours["Sonar.range"][0] == pytest.approx(31.6, abs=1.5)
    assert ours["Estimator.initialized"][0] == 1.0 and abs(ours["Controller.T"][0]) > 0
    # FMPy: the Sonar's first step sees 0.0 on every input, the AUV and the target both at
    # (0, 0): its first range is noise only; the Estimator starts from that ping, the
    # Controller steers at a target hundreds of metres away at full torque
    assert fmpy["Sonar.range"][0] < 2.0 and fmpy["Sonar.ping_count"][0] == 1
    assert not fmpy["Estimator.initialized"][0] and fmpy["Estimator.x"][0] == 0.0
    assert fmpy["Controller.T"][0] == 0.0 and fmpy["Vehicle.T"][1] == 0.0
    assert fmpy["Controller.distance"][:10].max() > 100.0
    assert np.abs(fmpy["Controller.T"][:10]).max() == 200.0
    # the loop recovers: after 30 s the AUV holds the target at about 40 m
    d = np.hypot(fmpy["Vehicle.x"] - fmpy["Target.x"], fmpy["Vehicle.y"] - fmpy["Target.y"])
    assert 30.0 <= d[fmpy["time"] >= 30.0].min() and d[fmpy["time"] >= 30.0].max() <= 50.0


def test_the_ssds_parameter_bindings_are_not_applied(runs):
    _, plain, ours = runs
    # initial_conditions.ssv puts the AUV at (270, 310); simulate_ssp keeps the FMU's (0, 0)
    assert ours["Vehicle.x"][0] == 270.0
    assert abs(plain["Vehicle.x"][0]) < 0.1 and abs(plain["Vehicle.y"][0]) < 0.1
