"""The paper system under Gauss-Seidel through the CLI: the paper's claims hold too; the new
run options work on the real FMUs (Parquet, globs, every N); an event on a parameter the
FMU declares fixed is refused."""
from __future__ import annotations

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from auvtrack import claims
from auvtrack.claims import load_columns


def auvtrack(*args):
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", *map(str, args)],
                          capture_output=True, text=True)


@pytest.mark.slow
def test_gauss_seidel_meets_the_paper_claims(paper_lap_gauss_seidel):
    out = paper_lap_gauss_seidel[0]     # `auvtrack run --algorithm gauss-seidel` (conftest)
    columns = load_columns(out / "results.csv")
    assert len(columns["time"]) == 14401
    run = json.loads((out / "run.json").read_text())
    summary = claims.evaluate(columns, claims.Limits.from_parameters(run["parameters"]))
    failed = [c for c in summary.claims if c.passed is not True]
    assert not failed, failed
    assert 30.0 <= summary.settled_distance_min and summary.settled_distance_max <= 50.0
    assert summary.settled_heading_error_max_deg <= 2.0
    assert summary.ukf_rmse <= 0.5 * summary.raw_fix_rmse


def test_parquet_globs_and_every_n_on_the_paper_system(paper_ssp, tmp_path):
    out = tmp_path / "pq"
    proc = auvtrack("run", paper_ssp, "--algorithm", "gauss-seidel", "--stop-time", 20,
                    "--record", "Vehicle.*", "--record", "Target.?", "--record-every", 10,
                    "--format", "parquet", "--out", out, "--no-progress", "--no-report")
    assert proc.returncode == 0, proc.stderr
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 21 and table.column("time").to_pylist()[-1] == pytest.approx(20.0)
    names = table.column_names
    assert "Vehicle.m11" in names and "Target.x" in names and "Sonar.range" not in names
    assert not (out / "results.csv").exists()


def test_event_on_a_fixed_parameter_is_refused(paper_ssp, tmp_path):
    events = tmp_path / "events.toml"
    events.write_text('[[event]]\ntime = 600.0\nset = { "Vehicle.m11" = 300.0 }\n')
    proc = auvtrack("run", paper_ssp, "--events", events, "--out", tmp_path / "out", "--no-progress")
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        f"auvtrack: error: {events}: event 1: 'Vehicle.m11': is not tunable (variability "
        "'fixed'): the FMU does not allow changing it during the simulation"]
