"""A worker whose hand-over does not pay (a busy machine) moves its FMU into the master's
process mid-run, with the same results bit for bit (master.workers.remote.localize,
master.workers.handover); the adaptive spinning of the hand-over (issue 17)."""
from __future__ import annotations

import mmap
import os
import time

import psutil
import pytest

import master.simulation as simulation
import master.workers.handover as handover
import master.workers.remote as remote
from master import simulate
from master.workers.remote import available

pytestmark = pytest.mark.skipif(available() is not None, reason=str(available()))

STOP = 100.0  # 1000 macro steps


@pytest.fixture
def made(monkeypatch):
    """Every RemoteFmu simulate starts, and the worker processes they had; the start-up
    never finds the machine busy (unless a test says otherwise)."""
    monkeypatch.setattr(handover, "BUSY_CORES", 1e9)
    seen = []

    class Recorded(remote.RemoteFmu):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.worker_process = psutil.Process(self._process.pid)
            seen.append(self)
    monkeypatch.setattr(simulation, "RemoteFmu", Recorded)
    return seen


@pytest.fixture(scope="module")
def serial_results(paper_ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    simulate(paper_ssp, out, stop_time=STOP, parallel=(), warn=lambda m: None)
    return (out / "results.csv").read_bytes()


def steps_per_window(monkeypatch, n: int) -> None:
    monkeypatch.setattr(handover, "WINDOW_STEPS", n)
    monkeypatch.setattr(handover, "WINDOW_S", 0.0)


class Bar:
    """A progress bar calling ``at(k)`` after macro step k."""

    def __init__(self, at):
        self.at, self.k = at, 0

    def __call__(self, total):
        return self

    def update(self, n):
        self.k += n
        self.at(self.k)

    def close(self):
        pass


@pytest.mark.parametrize("when", ["watched", "posted"])
def test_an_fmu_moved_into_the_master_gives_the_same_results(paper_ssp, tmp_path, made,
                                                             serial_results, monkeypatch, when):
    """'watched': the watch finds that the worker does not pay (as on a busy machine) and
    the FMU moves after a step; 'posted': it moves while its next step is posted (the
    step then runs in the worker)."""
    if when == "watched":
        steps_per_window(monkeypatch, 50)
        monkeypatch.setattr(handover, "RATIO", 0.0)   # the worker never pays
        bar = None
    else:
        bar = Bar(lambda k: k == 300 and made[0].localize())
    result = simulate(paper_ssp, tmp_path / "out", stop_time=STOP, warn=lambda m: None,
                      progress=bar)
    assert result.parallel == ["Estimator"]
    fmu = made[0]
    assert fmu._local is not None                     # moved
    assert not fmu.worker_process.is_running() or fmu.worker_process.status() == "zombie"
    assert fmu._watch is None                         # watching ended with the move
    assert (tmp_path / "out" / "results.csv").read_bytes() == serial_results


def test_a_worker_that_pays_stays(paper_ssp, tmp_path, made, serial_results, monkeypatch):
    steps_per_window(monkeypatch, 50)
    monkeypatch.setattr(handover, "RATIO", 1e9)       # the worker always pays,
    monkeypatch.setattr(handover, "STALL", 2.0)       # however busy the machine
    simulate(paper_ssp, tmp_path / "out", stop_time=STOP, warn=lambda m: None)
    fmu = made[0]
    assert fmu._local is None and len(fmu._watch.windows) == 19   # 1000 steps / 50 - 1
    assert all(w > 0 and 0 <= j <= w and b > 0 for w, j, b, _ in fmu._watch.windows)
    assert (tmp_path / "out" / "results.csv").read_bytes() == serial_results


def test_a_component_named_for_a_worker_stays_there(paper_ssp, tmp_path, made, monkeypatch):
    steps_per_window(monkeypatch, 50)
    monkeypatch.setattr(handover, "RATIO", 0.0)
    simulate(paper_ssp, tmp_path / "out", stop_time=STOP, parallel=["Estimator"],
             warn=lambda m: None)
    assert made[0]._local is None and made[0]._watch is None


def test_a_move_that_fails_leaves_the_worker_stepping(paper_ssp, tmp_path, made,
                                                      serial_results, monkeypatch):
    def broken(self, serialized):
        raise RuntimeError("no")
    monkeypatch.setattr(remote._Worker, "restore", broken)
    steps_per_window(monkeypatch, 50)
    monkeypatch.setattr(handover, "RATIO", 0.0)
    simulate(paper_ssp, tmp_path / "out", stop_time=STOP, warn=lambda m: None)
    assert made[0]._local is None and made[0]._watch is None   # tried once
    assert (tmp_path / "out" / "results.csv").read_bytes() == serial_results


def test_the_watch_compares_the_wall_time_with_the_serial_cost(monkeypatch):
    steps_per_window(monkeypatch, 2)
    busy, clock, stall = [0.0], [0.0], [0.0]
    watch = handover.Watch(lambda: busy[0], lambda: clock[0], lambda: stall[0])

    def window(wall, waited, worker, stalled=0.0):
        """Two steps taking ``wall`` s in all, waiting ``waited``, the worker ``worker``,
        some task waiting for a CPU ``stalled`` of the time."""
        results = []
        for _ in range(2):
            clock[0] += wall / 2
            busy[0] += worker / 2
            stall[0] += stalled * wall / 2
            results.append(watch.joined(waited / 2))
        return results[-1]

    assert watch.joined(0.0) is False                          # the first step starts it
    assert window(1.0, 0.2, 0.6) is False       # serial would cost 0.8 + 0.6: the worker pays
    assert window(1.5, 1.0, 0.6) is False       # 0.5 + 0.6 < 1.5: the first bad window
    assert window(1.0, 0.2, 0.6) is False       # paid again: the count starts anew
    assert window(1.5, 1.0, 0.6) is False
    assert window(1.2, 0.6, 0.6) is True        # 0.6 + 0.6 <= 1.2: two bad windows in a row
    assert watch.windows[0] == pytest.approx((1.0, 0.2, 0.6, 0.0))
    watch = handover.Watch(lambda: busy[0], lambda: clock[0], lambda: stall[0])
    watch.joined(0.0)
    assert window(1.0, 0.2, 0.6, stalled=0.05) is False   # the machine has a core to spare
    assert window(1.0, 0.2, 0.6, stalled=0.5) is False    # tasks waited for a CPU half the time
    assert window(1.0, 0.2, 0.6, stalled=0.5) is True
    watch = handover.Watch(lambda: busy[0], lambda: clock[0], lambda: None)   # no PSI
    watch.joined(0.0)
    assert window(1.0, 0.2, 0.6) is False and watch.windows[0][3] is None


@pytest.mark.parametrize("busy", [True, False])
def test_a_busy_start_up_instantiates_the_fmu_in_the_master(paper_ssp, tmp_path, made,
                                                          serial_results, monkeypatch, busy):
    """Other processes kept the cores busy while the worker started: the worker ends and
    the FMU is instantiated in the master's process, as with --serial."""
    monkeypatch.setattr(handover.Usage, "others", lambda self, pid: 1.5 if busy else 0.0)
    monkeypatch.setattr(handover, "BUSY_CORES", 0.5)
    monkeypatch.setattr(handover, "STALL", 2.0)
    monkeypatch.setattr(handover, "RATIO", 1e9)
    result = simulate(paper_ssp, tmp_path / "out", stop_time=STOP, warn=lambda m: None)
    fmu = made[0]
    assert result.parallel == ([] if busy else ["Estimator"])
    assert fmu._local is None and (fmu._watch is None) == busy
    if busy:   # the worker stopped before it did anything; the FMU ran as with --serial
        assert not fmu.worker_process.is_running() or fmu.worker_process.status() == "zombie"
    assert (tmp_path / "out" / "results.csv").read_bytes() == serial_results


def test_the_machine_clocks_read_proc():
    stall, busy, own = handover.cpu_stall(), handover.machine_busy(), handover.process_cpu(os.getpid())
    if None in (stall, busy, own):
        pytest.skip("no /proc/pressure/cpu or /proc/stat here")
    assert 0 <= stall <= handover.cpu_stall() and 0 < own <= busy
    usage = handover.Usage()
    assert usage.others(os.getpid()) is None   # too soon to tell
    time.sleep(0.15)
    assert 0 <= usage.others(os.getpid()) <= os.cpu_count()


def test_spinning_backs_off_when_it_does_not_pay(monkeypatch):
    memory = mmap.mmap(-1, 4096)
    sem = remote._Semaphore(memory, 0, True)
    alive = lambda: True  # noqa: E731
    sem.release()
    assert sem.wait(True, alive) and sem._budget == remote._SPIN      # caught by spinning
    monkeypatch.setattr(remote, "_POLL_S", 0.001)
    ticks = iter(range(10 ** 6))
    monkeypatch.setattr(remote, "_clock", lambda: next(ticks))  # every wait is long
    monkeypatch.setattr(remote._LIBC, "sem_timedwait", lambda address, ts: 0)
    budgets = []
    for _ in range(4):
        sem.wait(True, alive)   # spins in vain, then blocks "long"
        budgets.append(sem._budget)
    assert budgets == [remote._SPIN // 2, remote._SPIN // 4, remote._SPIN // 8, remote._SPIN // 16]
    monkeypatch.setattr(remote, "_clock", lambda: 0.0)   # a blocking wait ending at once
    sem.wait(True, alive)
    assert sem._budget == 2 * (remote._SPIN // 16) + 8
    assert sem.wait(False, alive) and sem._budget == 2 * (remote._SPIN // 16) + 8  # spin off: kept
