"""Files the commands cannot read or write (permissions, a read-only folder) and malformed
companions of a results folder: one error line naming the file, exit 1, no traceback.

Root reads and writes whatever the permissions say, so as root the command runs with the
capabilities that let it do so dropped (``setpriv``)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile

import pytest

DROP = "-dac_override,-dac_read_search"


def as_user(*args):
    """`auvtrack ARGS` under the file permissions (no override when run as root)."""
    command = [sys.executable, "-m", "auvtrack.cli", *map(str, args)]
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("running as root without setpriv: the permissions cannot be tested")
        command = ["setpriv", f"--inh-caps={DROP}", f"--bounding-set={DROP}", *command]
    return subprocess.run(command, capture_output=True, text=True)


def assert_one_line(proc, *words):
    assert proc.returncode == 1, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auvtrack: error: "), proc.stderr
    for word in words:
        assert word in lines[0], lines[0]
    assert "Traceback" not in proc.stderr


@pytest.fixture(scope="module")
def run_folder(paper_ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "out"
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", str(paper_ssp),
                           "--stop-time", "2", "--out", str(out), "--no-progress",
                           "--no-report"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def copy_of(run_folder, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    return folder


@pytest.mark.parametrize("command", ["report", "plot"])
def test_unreadable_results(run_folder, tmp_path, command):
    folder = copy_of(run_folder, tmp_path)
    (folder / "results.csv").chmod(0)
    extra = ["Vehicle.x"] if command == "plot" else []
    assert_one_line(as_user(command, folder, *extra), "results.csv", "cannot read",
                    "Permission denied")


@pytest.mark.parametrize("command", ["report", "plot"])
def test_a_results_folder_that_cannot_be_written(run_folder, tmp_path, command):
    """(was an OSError traceback from removing the hidden partial file, hiding the first)"""
    folder = copy_of(run_folder, tmp_path)
    folder.chmod(0o555)
    try:
        extra = ["Vehicle.x"] if command == "plot" else []
        proc = as_user(command, folder, *extra)
    finally:
        folder.chmod(0o755)
    name = "plot_Vehicle.x.png" if command == "plot" else "fig4_trajectory.png"
    assert_one_line(proc, f"cannot write {folder / name}", "Permission denied")


def test_unreadable_ssp_is_not_blamed_on_the_extraction_cache(paper_ssp, tmp_path):
    ssp = tmp_path / "paper.ssp"
    shutil.copy(paper_ssp, ssp)
    ssp.chmod(0)
    out = tmp_path / "out"
    proc = as_user("run", ssp, "--stop-time", 1, "--out", out, "--no-progress")
    assert_one_line(proc, f"{ssp}: cannot read: Permission denied")
    assert not (out / "results.csv").exists()


@pytest.mark.parametrize("name", ["events.toml", "events.csv"])
def test_unreadable_events_file(paper_ssp, tmp_path, name):
    events = tmp_path / name
    events.write_text("time,variable,value\n")
    events.chmod(0)
    proc = as_user("run", paper_ssp, "--events", events, "--stop-time", 1,
                   "--out", tmp_path / "out", "--no-progress")
    assert_one_line(proc, f"{events}: cannot read: Permission denied")


def test_an_events_folder(paper_ssp, tmp_path):
    proc = as_user("run", paper_ssp, "--events", tmp_path, "--stop-time", 1,
                   "--out", tmp_path / "out", "--no-progress")
    assert_one_line(proc, f"{tmp_path}: is a folder")


def test_unreadable_campaign(tmp_path):
    campaign = tmp_path / "c.toml"
    campaign.write_text("[campaign]\n")
    campaign.chmod(0)
    assert_one_line(as_user("sweep", campaign, "--out", tmp_path / "out"),
                    f"{campaign}: cannot read: Permission denied")


def test_check_an_unreadable_fmu_or_a_folder(tmp_path):
    fmu = tmp_path / "x.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
    fmu.chmod(0)
    assert_one_line(as_user("check", fmu), f"{fmu}: cannot read: Permission denied")
    folder = tmp_path / "unpacked.fmu"
    folder.mkdir()
    assert_one_line(as_user("check", folder), f"{folder}: is a folder")


@pytest.mark.parametrize("record, words", [
    ("{", ("not a run record", "not JSON")),
    ("[1, 2]", ("not a run record",)),
    ('{"parameters": 5}', ("not a run record",)),
    ('{"parameters": {"Controller.limit_distance": "abc"}}', ("not a number", "abc")),
])
def test_report_with_a_malformed_run_record(run_folder, tmp_path, record, words):
    """(each was a JSONDecodeError, AttributeError or ValueError traceback)"""
    folder = copy_of(run_folder, tmp_path)
    (folder / "run.json").write_text(record)
    assert_one_line(as_user("report", folder), f"{folder / 'run.json'}: ", *words)
    assert not (folder / "report.html").exists()


def test_report_of_results_without_rows(run_folder, tmp_path):
    """(was an IndexError traceback)"""
    folder = copy_of(run_folder, tmp_path)
    csv = folder / "results.csv"
    csv.write_text(csv.read_text().splitlines()[0] + "\n")
    assert_one_line(as_user("report", folder), "results.csv: no rows")


@pytest.mark.parametrize("output, words", [
    ("plot", ("the suffix names no image format",)),        # no suffix
    ("plot.foo", ("the suffix names no image format",)),
    ("missing/plot.png", ("cannot write", "No such file or directory")),
])
def test_plot_output_that_cannot_be_written(run_folder, tmp_path, output, words):
    """(each was a ValueError or FileNotFoundError traceback)"""
    proc = as_user("plot", run_folder, "Vehicle.x", "-o", tmp_path / output)
    code = 2 if "suffix" in words[0] else 1
    assert proc.returncode == code, proc.stderr
    assert proc.stderr.strip().startswith("auvtrack: error: ") and words[0] in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not list(tmp_path.rglob("*plot*"))


def test_plot_output_that_is_a_folder(run_folder, tmp_path):
    proc = as_user("plot", run_folder, "Vehicle.x", "-o", tmp_path)
    assert proc.returncode == 2 and "is a folder" in proc.stderr, proc.stderr
