"""`auvtrack check` leaves nothing behind: every folder it or its child processes make
(extracted FMUs, the C host's builds and working folders) is removed, also when the FMU
crashes the check process or hangs (the child's process group is killed at the timeout);
and a crash in a check names the FMI call, confirmed the second way (``by_hand``)."""
from __future__ import annotations

import os
import tempfile

import pytest

import fmu_kit
from auvtrack.check.compliance import check_fmu


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    return fmu_kit.build_faulty(tmp_path_factory.mktemp("faulty"))


@pytest.fixture
def empty_tmp(tmp_path, monkeypatch):
    """TMPDIR (of this process and its children) set to an empty folder."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setenv("TMPDIR", str(folder))
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def shown(report) -> dict[str, tuple[str, str]]:
    return {r.name: (r.shown(report.strict), r.detail) for r in report.results}


def test_a_crash_in_the_fmu_state_names_the_call_confirmed_and_leaves_nothing(
        faulty, empty_tmp, monkeypatch):
    monkeypatch.setenv("FAULTY_FMU", "*:fmi2GetFMUstate:crash")
    report = check_fmu(faulty, timeout=60)
    got = shown(report)
    assert got["FMU state"] == (
        "fail", "the FMU crashed the process (SIGSEGV) in fmi2GetFMUstate; confirmed by "
                "fmpy's FMU2Slave driven by hand in a fresh process: the FMU crashed the "
                "process (SIGSEGV) in fmi2GetFMUstate"), report.format()
    state = next(r for r in report.results if r.name == "FMU state")
    assert state.rule.startswith("FMI 2.0 §2.1.3")
    assert got["reset"][0] == "skip" and got["reset"][1].startswith("not run")
    assert os.listdir(empty_tmp) == []


def test_a_hanging_fmu_leaves_nothing(faulty, empty_tmp, monkeypatch):
    monkeypatch.setenv("FAULTY_FMU", "*:fmi2SetFMUstate:hang")
    report = check_fmu(faulty, timeout=2)
    got = shown(report)
    assert got["FMU state"] == (
        "fail", "no answer within 2 s (the FMU hangs?); confirmed by fmpy's FMU2Slave driven "
                "by hand in a fresh process: no answer within 2 s (the FMU hangs there too)")
    assert os.listdir(empty_tmp) == []


def test_a_passing_check_leaves_nothing(faulty, empty_tmp, monkeypatch):
    monkeypatch.delenv("FAULTY_FMU", raising=False)
    report = check_fmu(faulty, timeout=60)
    assert report.passed, report.format()
    assert os.listdir(empty_tmp) == []


def test_a_terminated_check_leaves_nothing(faulty, tmp_path):
    """SIGTERM to `auvtrack check` while its child hangs in the FMU: the child's process
    group is killed and every folder removed; the command exits 128 + SIGTERM."""
    import signal
    import subprocess
    import sys
    import time

    folder, hanging = tmp_path / "tmp", tmp_path / "hanging"
    folder.mkdir()
    env = {**os.environ, "TMPDIR": str(folder), "FAULTY_FMU": "*:fmi2DoStep:hang",
           "FAULTY_FMU_HANGING": str(hanging)}
    proc = subprocess.Popen([sys.executable, "-m", "auvtrack.cli", "check", str(faulty)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not hanging.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert hanging.exists(), "the FMU never hung"
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert b"Traceback" not in stderr
    assert os.listdir(folder) == []
