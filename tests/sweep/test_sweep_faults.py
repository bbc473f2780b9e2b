"""`auvtrack sweep` stopped or hurt from outside: SIGTERM to its process group (as
`timeout` sends it) keeps every finished run and a rerun does exactly the rest; a Dask
worker process killed mid-sweep loses no run (issue 17); a run that kills every worker it
is given is recorded as failed, and the sweep goes on."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import fmu_kit

ROOT = Path(__file__).resolve().parents[2]
RUNS = 40


def campaign(tmp_path: Path, ssp) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(f"""
[campaign]
ssp = "{ssp}"
stop_time = 60.0
[seeds]
variables = ["Sonar.seed"]
range = [1, {RUNS}]
""")
    return path


def sweep(path: Path, out: Path, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "auvtrack.cli", "sweep", str(path), "--workers",
                             "2", "--out", str(out), "--no-progress", "--no-plots"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def journal(out: Path) -> list[dict]:
    path = out / "runs.jsonl"
    lines = path.read_text().splitlines() if path.is_file() else []
    return [json.loads(line) for line in lines if line.strip()]


def wait_for_runs(out: Path, proc, n: int) -> list[dict]:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        rows = journal(out)
        if len(rows) >= n:
            return rows
        time.sleep(0.1)
    raise AssertionError(f"fewer than {n} runs finished")


@pytest.mark.slow
def test_sigterm_keeps_the_finished_runs_and_a_rerun_does_the_rest(paper_ssp, tmp_path):
    path, out = campaign(tmp_path, paper_ssp), tmp_path / "out"
    proc = sweep(path, out, start_new_session=True)
    wait_for_runs(out, proc, 3)
    os.killpg(proc.pid, signal.SIGTERM)          # the whole group, as `timeout` does
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert err == (f"auvtrack: interrupted by SIGTERM; {len(rows)} of {RUNS} runs finished, "
                   f"kept in {out}/runs.parquet (journal {out}/runs.jsonl); the same command "
                   "runs the rest\n")
    assert 3 <= len(rows) < RUNS and all(r["status"] == "ok" for r in rows)
    kept = {r["run_id"] for r in journal(out)}
    assert kept == {r["run_id"] for r in rows}   # the table is the journal
    proc = sweep(path, out)
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert f"{RUNS - len(rows)} runs in " in stdout and f"({len(rows)} finished earlier)" in stdout
    done = journal(out)
    assert len(done) == RUNS and len({r["run_id"] for r in done}) == RUNS   # each run once
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["index"] for r in rows) == list(range(RUNS))
    assert all(r["status"] == "ok" for r in rows)


@pytest.mark.slow
def test_a_killed_worker_loses_no_run(paper_ssp, tmp_path):
    """... and leaves nothing in the temporary folder (TMPDIR an empty folder of its own):
    the killed worker's files were in the sweep's scratch folder, which the client removes."""
    path, out = campaign(tmp_path, paper_ssp), tmp_path / "out"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = sweep(path, out, env={**os.environ, "TMPDIR": str(tmp)})
    first = wait_for_runs(out, proc, 2)
    pid = int(first[0]["worker"].rsplit(":", 1)[1])
    os.kill(pid, signal.SIGKILL)                 # one Dask worker process, mid-sweep
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert re.search(rf"{RUNS} runs in .* \(0 finished earlier\); {RUNS} ok, 0 failed", stdout), stdout
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["index"] for r in rows) == list(range(RUNS))     # each run once
    assert all(r["status"] == "ok" for r in rows)
    done = journal(out)
    assert len(done) == RUNS and len({r["run_id"] for r in done}) == RUNS
    workers = {r["worker"] for r in done}
    assert len(workers) >= 2 and any(int(w.rsplit(":", 1)[1]) != pid for w in workers)
    assert list(tmp.iterdir()) == []


FAULTY_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="faulty">
  <ssd:System name="sys">
    <ssd:Elements>
      <ssd:Component name="F" source="faulty.fmu">
        <ssd:Connectors>
          <ssd:Connector name="i_in" kind="input"><ssc:Integer/></ssd:Connector>
          <ssd:Connector name="r_out" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"""


@pytest.mark.slow
def test_a_run_that_kills_every_worker_is_a_failed_run(tmp_path):
    """Each run's FMU crashes (SIGSEGV) in its step at t=0.3 (faulty.c, ``FAULTY_FMU``,
    which the workers inherit): it kills every worker Dask gives it, and with
    distributed's allowed failures at 0 the first death is the last (KilledWorker). Each
    run is recorded as failed with that reason; the sweep is done (exit status 0: failed
    runs are rows, auvtrack sweep --help) and says so on stderr."""
    folder = tmp_path / "sys"
    folder.mkdir()
    (folder / "faulty.fmu").write_bytes(fmu_kit.build_faulty(tmp_path).read_bytes())
    (folder / "SystemStructure.ssd").write_text(FAULTY_SSD)
    path, out = tmp_path / "c.toml", tmp_path / "out"
    path.write_text(f"""
[campaign]
ssp = "{folder / 'SystemStructure.ssd'}"
stop_time = 0.5
step = 0.1
metrics = ["final:F.r_out"]
[grid]
"F.i_in" = [1, 2]
""")
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "sweep", str(path), "--workers",
                           "2", "--out", str(out), "--no-progress", "--no-plots"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "FAULTY_FMU": "F:fmi2DoStep:crash@0.25",
                               "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"})
    assert proc.returncode == 0, (proc.stdout, proc.stderr)
    assert proc.stderr.endswith("auvtrack: 2 run(s) failed; see the 'message' column\n")
    assert re.search(r"2 runs in .*; 0 ok, 2 failed", proc.stdout), (proc.stdout, proc.stderr)
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["failed", "failed"]
    assert all(r["message"].startswith("the worker failed: KilledWorker: ") for r in rows), rows
