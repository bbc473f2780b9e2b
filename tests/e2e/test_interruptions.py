"""`auvtrack run` stopped from outside: SIGTERM and SIGHUP end it the way Ctrl-C does, a
SIGKILLed run's temporary file goes with the next run into its folder, and two runs into
one folder at once: the second is refused (issue 17)."""
from __future__ import annotations

import csv
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

ROOT = Path(__file__).resolve().parents[2]


def start_run(ssp, out: Path, tmp: Path, *args) -> subprocess.Popen:
    """`auvtrack run` in a process group of its own, temporary files under ``tmp``."""
    tmp.mkdir(exist_ok=True)
    return subprocess.Popen([sys.executable, "-m", "auvtrack.cli", "run", str(ssp), "--out",
                             str(out), "--no-progress", "--no-report", *map(str, args)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=dict(os.environ, TMPDIR=str(tmp)))


def wait_recording(out: Path, proc: subprocess.Popen, rows: int = 200) -> Path:
    """The run's temporary results file, once it holds about ``rows`` rows."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        found = list(out.glob(".results-*.tmp"))
        if found and found[0].stat().st_size > rows * 1000:
            return found[0]
        time.sleep(0.05)
    raise AssertionError("the run did not start recording")


def descendants(proc: subprocess.Popen) -> list[psutil.Process]:
    return psutil.Process(proc.pid).children(recursive=True)


def gone(processes: list[psutil.Process], timeout: float = 10.0) -> list[psutil.Process]:
    """Those of ``processes`` still alive after ``timeout``."""
    _, alive = psutil.wait_procs(processes, timeout=timeout)
    return alive


def times(path: Path) -> list[float]:
    with open(path, newline="") as f:
        return [float(row["time"]) for row in csv.DictReader(f)]


@pytest.mark.parametrize("how", ["SIGTERM", "SIGHUP", "SIGTERM to the group"])
def test_a_stop_signal_ends_a_run_like_ctrl_c(paper_ssp, tmp_path, how):
    sig = signal.Signals[how.split()[0]]
    out = tmp_path / "out"
    # --parallel: the Estimator stays in its worker process even where the hand-over does
    # not pay (a busy machine would otherwise move it into the master, and no child is left)
    proc = start_run(paper_ssp, out, tmp_path / "tmp", "--stop-time", 20000,
                     "--parallel", "Estimator")
    wait_recording(out, proc)
    children = descendants(proc)
    assert children, "the Estimator's worker process"
    (os.killpg if "group" in how else os.kill)(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    match = re.fullmatch(rf"auvtrack: interrupted by {sig.name}; results up to t=(\S+) kept in "
                         rf"{re.escape(str(out))}/results\.incomplete\.csv\n", err)
    assert match, err
    assert sorted(p.name for p in out.iterdir()) == ["results.incomplete.csv"]
    kept = times(out / "results.incomplete.csv")
    assert kept[0] == 0.0 and kept[-1] == float(match[1]) and len(kept) > 200
    assert gone(children) == []                  # the worker processes ended
    assert list((tmp_path / "tmp").iterdir()) == []   # no extracted SSP or FMU left


def test_a_killed_runs_temporary_file_goes_with_the_next_run(paper_ssp, tmp_path):
    out = tmp_path / "out"
    proc = start_run(paper_ssp, out, tmp_path / "tmp", "--stop-time", 20000)
    stale = wait_recording(out, proc)
    children = descendants(proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert stale.exists()                        # what SIGKILL leaves behind
    assert gone(children) == []                  # its worker ends by itself
    proc = start_run(paper_ssp, out, tmp_path / "tmp", "--stop-time", 10)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert not list(out.glob(".results-*")) and (out / "results.csv").is_file()
    assert times(out / "results.csv")[-1] == 10.0


def test_a_second_run_into_the_same_folder_is_refused(paper_ssp, tmp_path):
    out = tmp_path / "out"
    first = start_run(paper_ssp, out, tmp_path / "tmp", "--stop-time", 600)
    wait_recording(out, first, rows=50)
    second = start_run(paper_ssp, out, tmp_path / "tmp2", "--stop-time", 10)
    _, err = second.communicate(timeout=120)
    assert second.returncode == 1
    assert err == (f"auvtrack: error: output folder {out} is in use by another run (it holds "
                   "the folder's lock); wait for that run to end or choose another folder\n")
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert times(out / "results.csv") == [k / 10 for k in range(6001)]   # whole, untouched
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "run.json", "summary.json"]
    # once the first has ended, the folder is free again
    again = start_run(paper_ssp, out, tmp_path / "tmp2", "--stop-time", 10)
    _, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert times(out / "results.csv")[-1] == 10.0


_HANDLED_THEN_WAITING = """
import os, sys, time
from auvtrack import interrupt
interrupt.install()
with interrupt.unstuck("a call"):
    try:
        print("ready", flush=True)
        time.sleep(60)
    except KeyboardInterrupt:
        print("handled", flush=True)
        time.sleep(interrupt.GRACE_S + 1.5)  # a clean-up that waits, as for a slow worker
print("done", flush=True)
"""


@pytest.mark.slow
def test_unstuck_leaves_a_main_thread_that_handled_the_signal():
    """``interrupt.unstuck`` ends the process only when the main thread has not run the
    signal's handler within the grace. A main thread that handled it and then waits in one
    call (its frame at one instruction, as a Python loop that polls can also show) is not
    stuck: it was taken for stuck before, and ended without its clean-up."""
    proc = subprocess.Popen([sys.executable, "-c", _HANDLED_THEN_WAITING], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "ready\n"
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert (proc.returncode, out, err) == (0, "handled\ndone\n", "")
