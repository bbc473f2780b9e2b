"""The shipped scenario events on the paper system: the current changes at 300 s and the
target's angular rate doubles at 600 s; the FMUs apply them and the AUV keeps tracking."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvtrack.claims import load_columns

EVENTS = Path(__file__).resolve().parents[2] / "ssp" / "events" / "current_and_rate.toml"


@pytest.mark.slow
def test_current_change_and_faster_target(paper_ssp, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", str(paper_ssp),
                           "--events", str(EVENTS), "--stop-time", "1200", "--out", str(out),
                           "--no-progress", "--no-report"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    c = load_columns(out / "results.csv")
    t = c["time"]
    speed = c["Target.speed"]
    w0 = np.pi / 720
    assert speed[t <= 600].max() == pytest.approx(100 * w0)
    # the row of t = 600 s still holds the outputs of the step before the event
    assert speed[t > 600.05].min() == pytest.approx(200 * w0)      # the rate doubled
    step = np.hypot(np.diff(c["Target.x"]), np.diff(c["Target.y"]))
    assert step.max() < 200 * w0 * 0.1 * 1.01                       # no jump at the event
    # the current, from the Vehicle's outputs: (ground - water-relative velocity) rotated to
    # the inertial frame
    cur_x = (c["Vehicle.u"] - c["Vehicle.u_r"]) * np.cos(c["Vehicle.psi"]) \
        - (c["Vehicle.v"] - c["Vehicle.v_r"]) * np.sin(c["Vehicle.psi"])
    cur_y = (c["Vehicle.u"] - c["Vehicle.u_r"]) * np.sin(c["Vehicle.psi"]) \
        + (c["Vehicle.v"] - c["Vehicle.v_r"]) * np.cos(c["Vehicle.psi"])
    before, after = (t > 1) & (t < 300), t > 300.5
    assert cur_x[before] == pytest.approx(0.1 * np.cos(np.pi / 4), abs=1e-9)
    assert cur_y[before] == pytest.approx(0.1 * np.sin(np.pi / 4), abs=1e-9)
    assert cur_x[after] == pytest.approx(0.0, abs=1e-9)
    assert cur_y[after] == pytest.approx(0.2, abs=1e-9)
    d = np.hypot(c["Vehicle.x"] - c["Target.x"], c["Vehicle.y"] - c["Target.y"])
    assert d.min() > 20.0 and d[t >= 60].max() < 50.0               # still tracking
