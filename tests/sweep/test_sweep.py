"""auvtrack sweep: campaign files, a small campaign on a 2-worker LocalCluster, resume,
failed runs, Ctrl-C, worker exit."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import distributed
import pyarrow.parquet as pq
import pytest

from auvtrack.sweep import CampaignError, load_campaign, run_campaign
from auvtrack.sweep.runner import pack_ssp

ROOT = Path(__file__).resolve().parents[2]


def write(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


SMALL = """
[campaign]
name = "small"
ssp = "{ssp}"
stop_time = 60.0
step = 0.1
[grid]
"Sonar.sigma_bearing" = [0.017453, 0.034907, 0.069813]
[seeds]
variables = ["Sonar.seed"]
range = [1, 2]
"""


# --- campaign files (no FMU) -------------------------------------------------------------

def test_runs_are_grid_times_draws_times_seeds(tmp_path):
    c = load_campaign(write(tmp_path, """
[campaign]
stop_time = 10
[parameters]
"Controller.desired_distance" = 40
[grid]
"Sonar.sigma_bearing" = [0.01, 0.02]
"Vehicle.current_speed" = { from = 0.0, to = 0.2, num = 3 }
[random]
draws = 2
seed = 5
"Sonar.sigma_range" = { uniform = [0.3, 0.8] }
"Target.phase" = { choice = [0.0, 1.0] }
[seeds]
variables = ["Sonar.seed"]
values = [3, 4]
"""))
    runs = c.runs("digest")
    assert len(runs) == 2 * 3 * 2 * 2
    assert [r.index for r in runs] == list(range(24))
    assert runs[0].parameters["Vehicle.current_speed"] == 0.0
    assert runs[5].parameters["Vehicle.current_speed"] == pytest.approx(0.1)
    assert {r.seed for r in runs} == {3, 4} and runs[1].parameters["Sonar.seed"] == 4
    assert all(0.3 <= r.parameters["Sonar.sigma_range"] <= 0.8 for r in runs)
    assert len({r.run_id for r in runs}) == 24
    assert [r.run_id for r in load_campaign(c.path).runs("digest")] == [r.run_id for r in runs]
    assert runs[0].run_id not in {r.run_id for r in c.runs("other system")}
    assert c.swept == ["Sonar.sigma_bearing", "Vehicle.current_speed", "Sonar.sigma_range",
                       "Target.phase"]


@pytest.mark.parametrize("text, message", [
    ("[campaign]\nstop = 1\n", "unknown key(s) stop"),
    ("[grids]\n", "unknown section(s) grids"),
    ("[grid]\nsigma = [1]\n", "expected \"Component.variable\""),
    ("[grid]\n\"A.b\" = []\n", "non-empty list"),
    ("[grid]\n\"A.b\" = [1, \"x\"]\n", "mixed types"),
    ("[random]\n\"A.b\" = { uniform = [0, 1] }\n", "draws = N"),
    ("[random]\ndraws = 2\n\"A.b\" = { gauss = [0, 1] }\n", "expected one of"),
    ("[seeds]\nvariables = [\"A.s\"]\nrange = [5, 1]\n", "first <= last"),
    ("[grid]\n\"A.b\" = [1]\n[parameters]\n\"A.b\" = 2\n", "more than one section"),
    ("[campaign]\nalgorithm = \"rk4\"\n", "algorithm 'rk4'"),
    ("not toml = = \n", "not valid TOML"),
    # found by tests/fuzz: each of these took all memory (the loader made every run)
    ("[seeds]\nvariables = [\"A.s\"]\nrange = [1, 1000000000000000000000]\n", "at most 1000000 seeds"),
    ("[grid]\n\"A.b\" = { from = 0, to = 1, num = 1000000000000 }\n", "n from 1 to 1000000"),
    ("[random]\ndraws = 100000000000\n\"A.b\" = { uniform = [0, 1] }\n", "1 to 1000000"),
    ("[grid]\n\"A.b\" = { from = 0, to = 1, num = 1000 }\n\"A.c\" = { from = 0, to = 1, num = 1001 }\n",
     "1001000 runs (grid points x draws x seeds); at most 1000000"),
    ("[grid]\n\"A.b\" = " + "[" * 5000 + "1" + "]" * 5000 + "\n", "nested too deeply"),
])
def test_bad_campaign_files(tmp_path, text, message):
    with pytest.raises(CampaignError, match=None) as e:
        load_campaign(write(tmp_path, text))
    assert message in str(e.value) and "c.toml" in str(e.value)


def test_the_example_campaign_loads():
    c = load_campaign(ROOT / "ssp" / "campaigns" / "example.toml")
    assert len(c.runs("x")) == 72 and c.ssp == "paper"


def test_a_folder_is_packed_as_an_archive(build_dir, tmp_path):
    import zipfile
    data = pack_ssp(build_dir / "paper")
    (tmp_path / "p.ssp").write_bytes(data)
    names = zipfile.ZipFile(tmp_path / "p.ssp").namelist()
    assert "SystemStructure.ssd" in names and any(n.endswith(".fmu") for n in names)


def test_a_system_rebuilt_during_the_sweep_fails_the_run_not_the_sweep(paper_ssp):
    """A local worker opens the client's .ssp where it is; one whose contents are no longer
    those the sweep began with is not run (its row says why)."""
    from auvtrack.sweep import worker
    row = worker.run_task(worker.SystemFile(str(paper_ssp), "0" * 32), "d" * 64, ("Vehicle.x",),
                          {"run_id": "r", "parameters": {}, "stop_time": 1.0, "step": 0.1,
                           "algorithm": "jacobi", "metrics": ["max:Vehicle.x"]})
    assert row["status"] == "failed"
    assert row["message"] == (f"{paper_ssp}: the system changed after the sweep began "
                              "(rebuilt?); run the sweep again")


def test_stale_scratch_folders_are_removed_and_live_ones_kept(tmp_path, monkeypatch):
    """A sweep first removes the scratch folders that killed clients left: marked, of a
    process that is gone, locked by none; never one of a running client."""
    from auvtrack.sweep import scratch

    def folder(name, pid):
        path = tmp_path / f"{scratch.PREFIX}{name}"
        (path / "worker-1").mkdir(parents=True)
        if pid is not None:
            (path / scratch.MARK).write_text(f"{pid}\n")
        return path

    gone, alive, unmarked = folder("gone", dead_pid()), folder("alive", os.getpid()), folder("x", None)
    held = folder("held", dead_pid())              # its client's pid reused, say: the lock says
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, os, sys, time; "
                               f"fd = os.open({str(held)!r}, os.O_RDONLY); "
                               "fcntl.flock(fd, fcntl.LOCK_EX); print(flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    try:
        holder.stdout.readline()
        assert scratch.purge_stale(tmp_path) == [gone]
    finally:
        holder.kill()
        holder.wait()
    assert not gone.exists() and alive.is_dir() and unmarked.is_dir() and held.is_dir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    with scratch.scratch_folder() as live:          # this process's own, while it runs
        assert live.parent == tmp_path and not held.exists()   # purged as it began
        assert (live / scratch.MARK).is_file() and scratch.purge_stale(tmp_path) == []
        assert live.is_dir()
    assert not live.exists()


# --- a campaign on a LocalCluster ----------------------------------------------------------

def dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid          # ended and reaped: no process has it (for now)


@pytest.fixture(scope="module")
def small(paper_ssp, tmp_path_factory):
    """The small campaign, run with TMPDIR an empty folder of its own, in which a sweep's
    scratch folder that a killed client left waits (and a folder that is not one)."""
    folder = tmp_path_factory.mktemp("sweep")
    campaign = load_campaign(write(folder, SMALL.format(ssp=paper_ssp)))
    out = folder / "out"
    tmp = tmp_path_factory.mktemp("tmpdir")
    stale = tmp / "auvtrack-sweep-stale"
    (stale / "dask-scratch-space").mkdir(parents=True)
    (stale / ".auvtrack-sweep").write_text(f"{dead_pid()}\n")
    (tmp / "auvtrack-sweep-unmarked").mkdir()
    waits = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("TMPDIR", str(tmp))
        patch.setattr(tempfile, "tempdir", str(tmp))
        patch.setattr(distributed.Future, "result", lambda self, *a, **k: waits.append(self))
        result = run_campaign(campaign, out, workers=2, progress=False, log=lambda *a: None)
    # the results came with as_completed, not by Future.result (distributed's sync, where a
    # stop signal at the wrong moment made distributed log a NameError, test_sweep_faults)
    assert waits == []
    return campaign, out, result, tmp


def test_a_sweep_leaves_nothing_in_the_temporary_folder(small):
    *_, tmp = small
    # its own scratch folder removed, the killed client's too; what is not a sweep's stays
    assert [p.name for p in tmp.iterdir()] == ["auvtrack-sweep-unmarked"]


def test_small_campaign_on_two_workers(small):
    campaign, out, result, _ = small
    assert (result.total, result.ran, result.skipped, result.ok, result.failed) == (6, 6, 0, 6, 0)
    assert result.workers == 2
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert [r["index"] for r in rows] == list(range(6))
    assert [r["seed"] for r in rows] == [1, 2] * 3
    assert [r["Sonar.sigma_bearing"] for r in rows] == [0.017453] * 2 + [0.034907] * 2 + [0.069813] * 2
    for r in rows:
        assert r["status"] == "ok" and r["message"] == ""
        assert 25.0 < r["distance_min"] <= r["distance_max"] < 60.0
        assert r["ukf_rmse"] > 0 and r["energy_J"] > 0 and r["heading_error_p99_deg"] >= 0
        assert r["claim_min_distance"] == "PASS" and r["claim_ukf_filters"] in ("PASS", "FAIL", "n/a")
        assert isinstance(r["claims_passed"], bool) and r["wall_time_s"] > 0
    assert len({r["worker"] for r in rows}) == 2       # both workers ran some
    # the same seed and noise as `auvtrack run` give the same figures
    journal = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert sum(j["session_runs"] == 0 for j in journal) == 2   # one session load per worker
    aggregate = (out / "aggregate.csv").read_text().splitlines()
    assert aggregate[0].startswith("Sonar.sigma_bearing,runs,ok,failed,")
    assert len(aggregate) == 4 and "claims_pass_rate" in aggregate[0]
    plots = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert "pass_rate.png" in plots and "ukf_rmse_vs_Sonar_sigma_bearing.png" in plots


def test_session_metrics_equal_a_fresh_run(small, paper_ssp, tmp_path):
    """A run on a reused session (a worker's later run: its instances reset, the system
    opened where the client has it) gives every metric of a fresh run, bit for bit."""
    import math

    from auvtrack import claims
    from auvtrack.sweep import metrics
    from master import simulate
    _, out, _, _ = small
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    journal = {j["run_id"]: j for j in map(json.loads, (out / "runs.jsonl").read_text().splitlines())}
    later = [r for r in rows if journal[r["run_id"]]["session_runs"] > 0]
    row = later[-1]
    params = {"Sonar.sigma_bearing": row["Sonar.sigma_bearing"], "Sonar.seed": row["seed"]}
    result = simulate(paper_ssp, tmp_path, stop_time=60.0,
                      parameters={k: repr(v) for k, v in params.items()})
    columns = claims.load_columns(result.results_path)
    fresh = metrics.compute(list(metrics.TRACKING), columns, result.parameters)
    assert set(fresh) <= set(row)
    for name, value in fresh.items():
        assert row[name] == value or (isinstance(value, float) and math.isnan(value)
                                      and math.isnan(row[name])), name
    summary = claims.evaluate(columns)
    assert row["ukf_rmse"] == summary.ukf_rmse and row["distance_max"] == summary.distance_max


def test_resume_skips_every_finished_run(small):
    campaign, out, first, _ = small
    before = (out / "runs.parquet").read_bytes()
    again = run_campaign(campaign, out, workers=2, progress=False, log=lambda *a: None)
    assert (again.ran, again.skipped, again.ok) == (0, 6, 6)
    assert again.workers == 0                   # no cluster was even started
    assert (out / "runs.parquet").read_bytes() == before        # the same table


def run_cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", "sweep", *map(str, args),
                           "--no-progress"], capture_output=True, text=True, cwd=ROOT, **kw)


def test_a_failing_run_is_recorded_and_the_rest_complete(paper_ssp, tmp_path):
    campaign = write(tmp_path, f"""
[campaign]
ssp = "{paper_ssp}"
stop_time = 10.0
format = "csv"
[grid]
"Sonar.sigma_bearing" = [0.017453, -1.0, 0.034907]
""")
    proc = run_cli(campaign, "--workers", "2", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert "2 ok, 1 failed" in proc.stdout and "1 run(s) failed" in proc.stderr
    import csv
    rows = list(csv.DictReader(open(tmp_path / "out" / "runs.csv")))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "component 'Sonar'" in rows[1]["message"] and "sigma_bearing must be >= 0" in rows[1]["message"]
    assert rows[1]["distance_min"] == "" and float(rows[2]["distance_min"]) > 0
    assert not (tmp_path / "out" / "runs.parquet").exists()


def test_unknown_parameter_is_refused_before_any_run(paper_ssp, tmp_path):
    campaign = write(tmp_path, f"""
[campaign]
ssp = "{paper_ssp}"
stop_time = 10.0
[grid]
"Sonar.sigma_bering" = [0.01]
""")
    proc = run_cli(campaign, "--out", tmp_path / "out")
    assert proc.returncode == 1
    assert proc.stderr.strip() == (f"auvtrack: error: {campaign}: parameter 'Sonar.sigma_bering': "
                                   "component 'Sonar' has no variable 'sigma_bering'")
    assert not (tmp_path / "out" / "runs.jsonl").exists()


@pytest.mark.parametrize("section, message", [
    ('[parameters]\n"Sonar.seed" = 1.5', "'1.5' is not an Integer"),
    ('[grid]\n"Sonar.seed" = ["abc", "def"]', "'abc' is not an Integer"),
    # the FMU's Integer is 32 bits: a larger seed was cut to its low bits (another seed
    # than the table's), or failed writing the runs table (a traceback)
    ('[grid]\n"Sonar.seed" = [1, 9999999999]', "9999999999 is out of the range"),
    ('[parameters]\n"Sonar.seed" = 99999999999999999999', "Integer (32 bits)"),
    ('[seeds]\nvariables = ["Sonar.seed"]\nvalues = [1, 2147483648]', "2147483648 is out of"),
])
def test_a_value_the_variable_cannot_take_is_refused_before_any_run(paper_ssp, tmp_path,
                                                                    section, message):
    campaign = write(tmp_path, f"""
[campaign]
ssp = "{paper_ssp}"
stop_time = 1.0
{section}
""")
    proc = run_cli(campaign, "--workers", "1", "--out", tmp_path / "out")
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"auvtrack: error: {campaign}: "
                                                   "parameter 'Sonar.seed' = "), proc.stderr
    assert message in lines[0]
    assert not (tmp_path / "out" / "runs.jsonl").exists()


def terminal_signals() -> None:
    """In the child, before exec: Ctrl-C as a terminal's shell hands it to a command (an
    ignored SIGINT would be inherited from whatever this test process was left with)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_keeps_what_finished(paper_ssp, tmp_path):
    campaign = write(tmp_path, f"""
[campaign]
ssp = "{paper_ssp}"
stop_time = 60.0
[seeds]
variables = ["Sonar.seed"]
range = [1, 40]
""")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "auvtrack.cli", "sweep", str(campaign),
                             "--workers", "2", "--out", str(out), "--no-progress", "--no-plots"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=terminal_signals)
    journal = out / "runs.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (journal.is_file() and journal.read_text().count("\n") >= 2):
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)       # as a terminal's Ctrl-C: every process of the group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    # the workers ignore it: no tracebacks, one line
    assert err == (f"auvtrack: interrupted by SIGINT (Ctrl-C); {len(rows)} of 40 runs finished, "
                   f"kept in {out}/runs.parquet (journal {out}/runs.jsonl); the same command "
                   "runs the rest\n")
    assert 2 <= len(rows) < 40 and all(r["status"] == "ok" for r in rows)
    kept = [r["index"] for r in rows]       # whichever runs finished (2 workers: any order)
    assert len(set(kept)) == len(kept) and set(kept) <= set(range(40))
    # running the same command again does the rest, and only the rest
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "sweep", str(campaign),
                           "--workers", "2", "--out", str(out), "--no-progress", "--no-plots"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["index"] for r in rows) == list(range(40))


def test_worker_processes_exit_cleanly(paper_ssp, tmp_path, monkeypatch):
    """The workers close their sessions at exit and end normally: every worker exits with
    status 0 and leaves no files (in a temporary folder of this test's own, which the
    worker processes inherit, so that other tests' sweeps running meanwhile are not seen).
    Here the system goes as bytes (as to another cluster's workers): each worker writes
    them once into its Dask folder, and its session's folder is there too."""
    import hashlib
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    from auvtrack.sweep import metrics, worker

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setitem(dask.config.config, "temporary-directory", str(tmp_path))
    data = paper_ssp.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    record = tuple(metrics.recorded_variables(["distance_min"]))
    spec = {"run_id": "x", "parameters": {}, "stop_time": 1.0, "step": 0.1,
            "algorithm": "jacobi", "metrics": ["distance_min"]}
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address="127.0.0.1:0",
                           silence_logs=logging.CRITICAL)
    client = Client(cluster)
    try:
        f = client.scatter(data, broadcast=True)
        rows = client.gather([client.submit(worker.run_task, f, digest, record, spec, pure=False)
                              for _ in range(4)])
        assert all(r["status"] == "ok" for r in rows)
        folders = client.run(lambda dask_worker: dask_worker.local_directory)
        for folder in folders.values():       # the bytes, once, and the session, per worker
            folder = Path(folder)
            assert folder.is_relative_to(tmp_path)
            assert [p.name for p in folder.glob("*.ssp")] == [f"{digest[:16]}.ssp"]
            assert len(list(folder.glob("master-session-*"))) == 1
        processes = [n.process.process for n in cluster.workers.values()]
    finally:
        client.close()
        cluster.close()
    assert [p.exitcode for p in processes] == [0, 0]
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith(".ssp")
                or p.name.startswith(("master-session-", "worker-"))]
