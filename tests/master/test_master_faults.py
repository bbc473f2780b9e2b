"""The fault matrix (issue 24, docs/master.md "Faults at FMI calls"): the FMU of
tests/c_fmu/faulty.c fails at one FMI call (every call the master makes) in each way
(fmi2Error, fmi2Fatal, fmi2Discard, a NULL instance, SIGSEGV, a hang), in each mode
(default: the component annotated OwnProcess, so in a worker when the machine has a core
to spare; --serial; --parallel; --rollback). Each combination: one line naming the
component, the FMI call and the FMU's time, the rows so far kept, no worker left; an FMU
in the master's process that crashes or hangs takes the master with it (tested in a forked
child: what the docs say); a signal ends the master and its workers whatever they do.

Cost: the in-process cases run ``simulate`` here (~30 ms each); a case with a worker costs
its start-up (~0.3 s of CPU: Python, fmpy and numpy), so those are marked slow (they still
run in CI), as are the command-line cases.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import subprocess
import sys
import time
from contextlib import nullcontext
from pathlib import Path

import pytest
from fmpy.fmi2 import FMU2Slave

import fmu_kit
import mastertest_kit as kit
from master import MasterError, simulate
from master.ssp.xmlio import MASTER_ANNOTATION, MASTER_NS
from master.workers.remote import available, usable_cores
from shared import once, shared_folder
from test_master_remote import remaining_workers

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT = 0.3  # --fmu-timeout of the hang cases [s]
AT = 0.25      # the exchange, step and FMU-state faults fire at the first call from here on

CONNECTORS = [(f"{t}_{d}", kind, family) for t, family in
              (("r", "Real"), ("i", "Integer"), ("b", "Boolean"), ("s", "String"))
              for d, kind in (("in", "input"), ("out", "output"))]
MODES = {"default": {}, "serial": {"parallel": ()}, "parallel": {"parallel": ["F"]},
         "rollback": {"rollback": True}}

LIFE = ["fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode"]
EXCHANGE = [f"fmi2{d}{t}" for t in ("Real", "Integer", "Boolean", "String") for d in ("Get", "Set")]
STATE = ["fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate"]  # called under rollback only
END = ["fmi2Terminate", "fmi2FreeInstance"]


def kinds(function: str) -> list[str]:
    if function == "fmi2Instantiate":
        return ["null", "crash", "hang"]
    if function == "fmi2FreeInstance":  # returns void
        return ["crash", "hang"]
    return ["error", "fatal", "discard", "crash", "hang"]


CASES = ([(f, k, m) for f in LIFE + EXCHANGE + ["fmi2DoStep"] + END for k in kinds(f)
          for m in MODES]
         + [(f, k, "rollback") for f in STATE for k in kinds(f)])


def in_worker(mode: str) -> bool:
    """Whether F runs in a worker in ``mode`` (default: the annotation, honoured when a
    core is to spare; F cannot serialize its state, so it never moves back)."""
    return available() is None and (mode == "parallel" or (mode == "default" and usable_cores() > 1))


def spec(function: str, kind: str) -> str:
    """FAULTY_FMU for the case (faulty.c): SetFMUstate needs a discarded step first."""
    at = f"@{AT}" if function in EXCHANGE + STATE + ["fmi2DoStep"] else ""
    first = f"F:fmi2DoStep:discard@{AT};" if function == "fmi2SetFMUstate" else ""
    return f"{first}F:{function}:{kind}{at}"


def expected(function: str, kind: str, mode: str) -> tuple[str, float | None]:
    """(the message without the kept rows, the time of the last row kept or None)."""
    if function in LIFE:
        phase = "before" if function in LIFE[:2] else "during"
        when, fmu_t, kept = f"at t=0.0 ({phase} initialization)", "0", None
    elif function in END:
        when, fmu_t, kept = "at t=0.5", "0.5", 0.5
    else:  # the first call from AT on: the FMU at 0.3
        when, fmu_t = "at t=0.3", "0.3"
        kept = 0.2 if function in EXCHANGE else 0.3  # a get or set fails before the row of 0.3
    if kind == "crash":
        return (f"component 'F': its worker process ended (signal 11: SIGSEGV) during "
                f"{function} {when}", kept)
    if kind == "hang":
        return (f"component 'F': {function} did not return within {TIMEOUT:g} s {when} "
                "(--fmu-timeout; its worker process was killed)", kept)
    if kind == "null":
        return ("component 'F': fmi2Instantiate failed (NULL instance) at t=0.0 (before "
                "initialization): injected null in fmi2Instantiate", kept)
    step = " (step size 0.1)" if function == "fmi2DoStep" else ""
    text = (f"component 'F': {function} failed ({kind}) {when}{step}: injected {kind} in "
            f"{function} at t = {fmu_t}")
    return text + (" (rollback is off)" if function == "fmi2DoStep" and kind == "discard" else ""), kept


@pytest.fixture(scope="module")
def system(tmp_path_factory) -> Path:
    """F, the faulty FMU, each output connected to its own input of that type (so every
    get and set of every type is on the exchange's path), annotated OwnProcess."""
    def make(dest: Path) -> dict:
        fmu = fmu_kit.build_faulty(dest)
        comp = kit.component("F", "faulty", connectors=CONNECTORS)
        comp = comp.removesuffix("</ssd:Component>") + (
            f'<ssd:Annotations><ssc:Annotation type="{MASTER_ANNOTATION}">'
            f'<mst:OwnProcess xmlns:mst="{MASTER_NS}"/></ssc:Annotation></ssd:Annotations>'
            "</ssd:Component>")
        links = [kit.connection(f"F.{t}_out", f"F.{t}_in") for t in "ribs"]
        ssd = kit.system_folder(dest / "sys", {"faulty": fmu}, kit.ssd([comp], links, stop="0.5"))
        return {"ssd": str(ssd)}
    return Path(once(shared_folder(tmp_path_factory, "faulty_system"), make)["ssd"])


@pytest.fixture
def calls(monkeypatch):
    """fmi2Terminate and fmi2FreeInstance calls of in-process FMUs."""
    made = []
    for method in ("terminate", "freeInstance"):
        original = getattr(FMU2Slave, method)

        def counted(self, _original=original, _name=method):
            made.append(_name)
            return _original(self)
        monkeypatch.setattr(FMU2Slave, method, counted)
    return made


def check_kept(out: Path, kept: float | None, message: str) -> None:
    """The rows up to ``kept`` in results.incomplete.csv (and said so), or no file."""
    assert not (out / "results.csv").exists()
    if kept is None:
        assert "kept in" not in message
        assert not (out / "results.incomplete.csv").exists()
        return
    times = kit.column(out / "results.incomplete.csv", "time")
    assert times == [round(0.1 * k, 10) for k in range(round(kept * 10) + 1)]
    assert kit.column(out / "results.incomplete.csv", "F.r_out") == times  # r_out: the FMU's time


def run_case(system, tmp_path, monkeypatch, function, kind, mode):
    monkeypatch.setenv("FAULTY_FMU", spec(function, kind))
    out = tmp_path / "out"
    with pytest.raises(MasterError) as e:
        simulate(system, out, fmu_timeout=TIMEOUT if kind == "hang" else None,
                 warn=lambda w: None, **MODES[mode])
    message = str(e.value).replace(str(out), "OUT")
    text, kept = expected(function, kind, mode)
    suffix = f" (results up to t={kept!r} kept in OUT/results.incomplete.csv)" if kept is not None else ""
    assert message == text + suffix
    check_kept(out, kept, message)
    assert remaining_workers(str(tmp_path)) == {}
    return message


def fast(case) -> bool:
    function, kind, mode = case
    return kind not in ("crash", "hang") and not in_worker(mode)


def param(case, slow: bool):
    return pytest.param(*case, id="-".join(case), marks=[pytest.mark.slow] if slow else [])


# --- FMI failures in the master's process (cheap) and in workers (slow) ----------------------

@pytest.mark.parametrize("function, kind, mode", [
    param(c, slow=in_worker(c[2])) for c in CASES if c[1] not in ("crash", "hang")])
def test_fmi_failure(system, tmp_path, monkeypatch, calls, function, kind, mode, private_tempdir):
    if function == "fmi2DoStep" and kind == "discard" and mode == "rollback":  # rollback's job
        monkeypatch.setenv("FAULTY_FMU", spec(function, kind))
        r = simulate(system, tmp_path / "out", **MODES[mode])
        assert r.retried_steps == 1 and r.rows == 6 and (tmp_path / "out" / "results.csv").exists()
        return
    run_case(system, tmp_path, monkeypatch, function, kind, mode)
    if in_worker(mode):
        return
    # FMI 2.0: after fmi2Error only fmi2FreeInstance (fmi2Terminate is allowed, not needed);
    # after fmi2Fatal nothing at all; a NULL instance has nothing to free; after a discard
    # an initialized FMU ends as usual
    if kind == "fatal":
        assert calls == (["terminate"] if function == "fmi2Terminate" else [])
    elif kind == "null":
        assert calls == []
    elif function == "fmi2Terminate" or (kind == "discard" and function not in LIFE):
        assert calls == ["terminate", "freeInstance"]
    else:
        assert calls == ["freeInstance"]


@pytest.mark.slow
@pytest.mark.parametrize("function, kind, mode", [
    param(c, slow=True) for c in CASES if c[1] in ("crash", "hang") and in_worker(c[2])])
def test_worker_crash_or_hang(system, tmp_path, monkeypatch, function, kind, mode, private_tempdir):
    started = time.monotonic()
    run_case(system, tmp_path, monkeypatch, function, kind, mode)
    assert time.monotonic() - started < 15


# --- an FMU in the master's process that crashes or hangs --------------------------------------

def forked_run(system, out: Path, mode: str, faults: str, hanging: Path | None = None,
               grace: float | None = None) -> tuple[int, Path]:
    """A child of this process runs ``simulate``, its output into ``out``.log: (pid, log).
    ``grace``: as the command line runs it (``auvtrack.interrupt.install`` and ``unstuck``,
    whose grace is made that many seconds)."""
    log = out.with_suffix(".log")
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            faulthandler.disable()  # pytest's: it would print the crash's traceback
            fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            os.environ["FAULTY_FMU"] = faults
            if hanging is not None:
                os.environ["FAULTY_FMU_HANGING"] = str(hanging)
            from auvtrack import interrupt
            if grace is not None:
                interrupt.install()
                interrupt.GRACE_S = grace
            with interrupt.unstuck("an FMU call in this process") if grace else nullcontext():
                simulate(system, out, warn=lambda w: None, **MODES[mode])
            os._exit(0)
        except BaseException as e:  # noqa: BLE001
            print(f"{type(e).__name__}: {e}", flush=True)
            os._exit(1)
    return pid, log


IN_PROCESS = [c for c in CASES if c[1] in ("crash", "hang") and not in_worker(c[2])]


@pytest.mark.parametrize("function, kind, mode", [
    param(c, slow=False) for c in IN_PROCESS if c[1] == "crash"])
def test_crash_in_the_masters_process_ends_it(system, tmp_path, function, kind, mode,
                                               private_tempdir):
    # no worker between the FMU and the master: SIGSEGV ends the master's process at once,
    # silently; no results file is finished (the hidden temporary one stays, removed by the
    # next run into that folder); --parallel contains it (test_worker_crash_or_hang)
    pid, log = forked_run(system, tmp_path / "out", mode, spec(function, kind))
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGSEGV
    assert log.read_text() == ""
    assert not (tmp_path / "out" / "results.csv").exists()
    assert not (tmp_path / "out" / "results.incomplete.csv").exists()


def wait_for(path: Path, pid: int, log: Path, seconds: float = 20) -> None:
    deadline = time.monotonic() + seconds
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert path.exists(), log.read_text()


@pytest.mark.parametrize("function, kind, mode", [
    param(c, slow=False) for c in IN_PROCESS if c[1] == "hang"])
def test_hang_in_the_masters_process_ends_on_a_signal(system, tmp_path, function, kind, mode,
                                                      private_tempdir):
    # Python acts on a signal only between bytecodes of its main thread, which is inside
    # the FMU's call: the command line's watcher (auvtrack.interrupt.unstuck) ends the
    # process once the signal has waited its grace (here 0.1 s), without clean-up;
    # --parallel with --fmu-timeout names the call and goes on (test_worker_crash_or_hang)
    hanging = tmp_path / "hanging"
    pid, log = forked_run(system, tmp_path / "out", mode, spec(function, kind), hanging, grace=0.1)
    done = (0, 0)
    try:
        wait_for(hanging, pid, log)
        os.kill(pid, signal.SIGTERM)
        deadline = time.monotonic() + 10
        while (done := os.waitpid(pid, os.WNOHANG)) == (0, 0) and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        if done == (0, 0):
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    assert os.WIFEXITED(done[1]) and os.WEXITSTATUS(done[1]) == 128 + signal.SIGTERM
    assert log.read_text() == ("auvtrack: interrupted by SIGTERM; an FMU call in this process "
                               "did not return within 0.1 s, so this process ends without its "
                               "clean-up\n")


def test_hang_in_the_masters_process_holds_simulate_alone(system, tmp_path, private_tempdir):
    # without the command line's watcher (a script calling simulate, with SIGTERM made a
    # KeyboardInterrupt as the command line makes it) nothing can act on the signal
    hanging = tmp_path / "hanging"
    pid, log = forked_run(system, tmp_path / "out", "serial", spec("fmi2DoStep", "hang"),
                          hanging, grace=0)
    try:
        wait_for(hanging, pid, log)
        os.kill(pid, signal.SIGTERM)
        time.sleep(0.5)
        assert os.waitpid(pid, os.WNOHANG) == (0, 0)  # still inside the FMU's call
    finally:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)


# --- the command line: signals, whatever a worker's FMU does; --fmu-timeout --------------------

def cli_run(system, tmp_path, faults: str, *options, where: str = "--parallel",
            tracebacks: bool = False) -> tuple[subprocess.Popen, Path, Path]:
    """``auvtrack run`` of the system with F in a worker (``where``; "--serial": in the
    master's process), in a temporary folder of its own (so that its workers and leftovers
    are told apart): (process, output folder, hang marker). ``tracebacks``: the master
    prints every thread's Python stack on SIGABRT (``ended`` sends one to a master that
    does not end)."""
    child_tmp = tmp_path / "child_tmp"
    child_tmp.mkdir()
    hanging, out = tmp_path / "hanging", tmp_path / "out"
    env = dict(os.environ, TMPDIR=str(child_tmp), FAULTY_FMU=faults,
               FAULTY_FMU_HANGING=str(hanging),
               PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    if tracebacks:
        env["PYTHONFAULTHANDLER"] = "1"
    # output to files, not pipes: a worker left behind would hold a pipe open
    stdout, stderr = open(tmp_path / "stdout", "w+"), open(tmp_path / "stderr", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "auvtrack.cli", "run", str(system), "--out",
                             str(out), "--no-progress", "--no-report", where,
                             *(["F"] if where == "--parallel" else []), *options], env=env, stdout=stdout, stderr=stderr)
    return proc, out, hanging


def stuck_state(pid: int) -> str:
    """What a process that does not end is doing: its signal masks (blocked, pending,
    ignored, caught) and each thread's name, state and kernel wait channel."""
    try:
        status = dict(line.split(":\t", 1) for line in
                      Path(f"/proc/{pid}/status").read_text().splitlines() if ":\t" in line)
        threads = []
        for task in sorted(Path(f"/proc/{pid}/task").iterdir()):
            name = (task / "comm").read_text().strip()
            state = (task / "stat").read_text().rsplit(")", 1)[1].split()[0]
            threads.append(f"{task.name} {name} {state} {(task / 'wchan').read_text()}")
    except OSError as e:
        return f"its state could not be read ({e})"
    masks = " ".join(f"{k}={status.get(k, '?').strip()}"
                     for k in ("SigBlk", "SigPnd", "ShdPnd", "SigIgn", "SigCgt"))
    return f"{masks}; threads: " + "; ".join(threads)


def ended(proc, tmp_path, timeout: float = 30, clean: bool = True) -> tuple[int, str, str]:
    try:
        code = proc.wait(timeout)
    except subprocess.TimeoutExpired:
        state = stuck_state(proc.pid)
        proc.send_signal(signal.SIGABRT)  # with PYTHONFAULTHANDLER: its threads' stacks
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        raise AssertionError(f"the master did not end within {timeout:g} s; {state}; its "
                             f"stderr: {(tmp_path / 'stderr').read_text()[-4000:]!r}") from None
    left = remaining_workers(str(tmp_path / "child_tmp"))
    for pid in left.values():  # not to leave them behind when this fails
        os.kill(pid, signal.SIGKILL)
    assert left == {}, (f"a worker outlived its master (exit status {code}, stderr "
                        f"{(tmp_path / 'stderr').read_text()[-2000:]!r})")
    assert not clean or not list((tmp_path / "child_tmp").iterdir()), "temporary files left"
    return code, (tmp_path / "stdout").read_text(), (tmp_path / "stderr").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("function, kept, stop", [
    ("fmi2Instantiate", None, signal.SIGTERM), ("fmi2ExitInitializationMode", None, signal.SIGTERM),
    ("fmi2DoStep", 0.3, signal.SIGTERM), ("fmi2DoStep", 0.3, signal.SIGINT),
    ("fmi2GetReal", 0.2, signal.SIGTERM), ("fmi2SetBoolean", 0.2, signal.SIGHUP),
    ("fmi2GetString", 0.2, signal.SIGTERM), ("fmi2Terminate", 0.5, signal.SIGTERM),
    ("fmi2FreeInstance", 0.5, signal.SIGTERM)])
def test_a_signal_ends_the_master_and_a_hung_worker(system, tmp_path, function, kept, stop):
    proc, out, hanging = cli_run(system, tmp_path, spec(function, "hang"), tracebacks=True)
    deadline = time.monotonic() + 30
    while not hanging.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert hanging.exists(), (tmp_path / "stderr").read_text()
    proc.send_signal(stop)
    # 0.1-2.5 s measured with 6 busy loops beside it; once more than 15 s in a full run
    # beside three other developers' builds (not reproduced)
    code, stdout, stderr = ended(proc, tmp_path)
    assert code == 128 + stop, stderr
    line = f"auvtrack: interrupted by {stop.name}" + (" (Ctrl-C)" if stop == signal.SIGINT else "")
    if kept is not None:
        line += f"; results up to t={kept!r} kept in {out / 'results.incomplete.csv'}"
    assert stderr == line + "\n" and stdout == ""
    check_kept(out, kept, stderr)


@pytest.mark.slow
def test_cli_fmu_timeout_names_the_hung_call(system, tmp_path):
    proc, out, _ = cli_run(system, tmp_path, spec("fmi2DoStep", "hang"), "--fmu-timeout", "0.5")
    code, stdout, stderr = ended(proc, tmp_path)
    assert code == 1 and stdout == ""
    assert stderr == (f"auvtrack: error: component 'F': fmi2DoStep did not return within 0.5 s "
                      f"at t=0.3 (--fmu-timeout; its worker process was killed) (results up to "
                      f"t=0.3 kept in {out / 'results.incomplete.csv'})\n")
    check_kept(out, 0.3, stderr)


@pytest.mark.slow
def test_cli_worker_crash_is_one_line(system, tmp_path):
    proc, out, _ = cli_run(system, tmp_path, spec("fmi2SetInteger", "crash"))
    code, stdout, stderr = ended(proc, tmp_path)
    assert code == 1 and stdout == ""
    assert stderr == (f"auvtrack: error: component 'F': its worker process ended (signal 11: "
                      f"SIGSEGV) during fmi2SetInteger at t=0.3 (results up to t=0.2 kept in "
                      f"{out / 'results.incomplete.csv'})\n")


@pytest.mark.slow
def test_sigterm_ends_the_master_whose_own_fmu_hangs(system, tmp_path):
    # the FMU in the master's process: after its grace (5 s) the watcher ends the process
    # without clean-up, but for the run's temporary folder (master.scratch)
    proc, out, hanging = cli_run(system, tmp_path, spec("fmi2DoStep", "hang"), where="--serial")
    deadline = time.monotonic() + 30
    while not hanging.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert hanging.exists(), (tmp_path / "stderr").read_text()
    proc.send_signal(signal.SIGTERM)
    code, stdout, stderr = ended(proc, tmp_path, timeout=15, clean=False)
    assert code == 128 + signal.SIGTERM and stdout == ""
    assert stderr == ("auvtrack: interrupted by SIGTERM; an FMU call in this process did not "
                      "return within 5 s, so this process ends without its clean-up\n")
    assert not (out / "results.csv").exists()
    assert [p.name for p in (tmp_path / "child_tmp").iterdir() if p.name.startswith("master-")] == []


# --- a get of the master's process while a worker steps (Execution.step_all_and_post) -------

@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> Path:
    """L -> R -> L, two instances of the faulty FMU (Real, Integer, Boolean each way): R's
    inputs are got from L while R steps in its worker."""
    def make(dest: Path) -> dict:
        fmu = fmu_kit.build_faulty(dest)
        comps = [kit.component(name, "faulty", connectors=CONNECTORS[:6]) for name in "LR"]
        links = [kit.connection(f"{a}.{t}_out", f"{b}.{t}_in") for a, b in ("LR", "RL")
                 for t in "rib"]
        ssd = kit.system_folder(dest / "sys", {"faulty": fmu}, kit.ssd(comps, links, stop="0.5"))
        return {"ssd": str(ssd)}
    return Path(once(shared_folder(tmp_path_factory, "faulty_pair"), make)["ssd"])


@pytest.mark.slow
@pytest.mark.parametrize("faults, message", [
    ("L:fmi2GetReal:error@0.25",                   # L's get, R stepping: after R's join
     "component 'L': fmi2GetReal failed (error) at t=0.3: injected error in fmi2GetReal at "
     "t = 0.3 (results up to t=0.2 kept in OUT/results.incomplete.csv)"),
    ("R:fmi2DoStep:error@0.15;L:fmi2GetReal:error@0.25",  # R's step failed meanwhile: first
     "component 'R': fmi2DoStep failed (error) at t=0.2 (step size 0.1): injected error in "
     "fmi2DoStep at t = 0.2 (results up to t=0.2 kept in OUT/results.incomplete.csv)")])
def test_a_get_failing_while_a_worker_steps_reads_as_in_serial(pair, tmp_path, monkeypatch,
                                                                faults, message,
                                                                private_tempdir):
    monkeypatch.setenv("FAULTY_FMU", faults)
    for mode in ({"parallel": ()}, {"parallel": ["R"]}):
        out = tmp_path / "out"
        with pytest.raises(MasterError) as e:
            simulate(pair, out, warn=lambda w: None, **mode)
        assert str(e.value).replace(str(out), "OUT") == message, mode
        assert remaining_workers(str(tmp_path)) == {}


# --- faults from outside the FMI statuses (faulty.c's other kinds) ----------------------------

def wait_until_stepping(proc, out: Path, tmp_path: Path, seconds: float = 30) -> None:
    """Until the run records (its hidden temporary results file exists)."""
    deadline = time.monotonic() + seconds
    while (not list(out.glob(".results-*.tmp")) and proc.poll() is None
           and time.monotonic() < deadline):
        time.sleep(0.02)
    assert list(out.glob(".results-*.tmp")), (tmp_path / "stderr").read_text()
    time.sleep(0.2)


@pytest.mark.slow
@pytest.mark.parametrize("faults, stop", [
    ("F:fmi2Instantiate:ignore", signal.SIGTERM),             # SIG_IGN for the three
    ("F:fmi2ExitInitializationMode:catch", signal.SIGINT)])   # handlers that do nothing
def test_an_fmu_taking_the_stop_signals_in_the_masters_process(system, tmp_path, faults, stop):
    # the FMU installs handlers of its own (as runtimes embedded in FMUs do): the master sets
    # its own again after each start-up call, so a signal still stops the run cleanly
    # (before, the run went on; only SIGKILL ended it, leaving its temporary files)
    proc, out, _ = cli_run(system, tmp_path, faults, "--stop-time", "1e6", where="--serial")
    wait_until_stepping(proc, out, tmp_path)
    proc.send_signal(stop)
    code, stdout, stderr = ended(proc, tmp_path, timeout=15)
    assert code == 128 + stop and stdout == "", stderr
    assert stderr.startswith(f"auvtrack: interrupted by {stop.name}") and stderr.endswith(
        f"kept in {out / 'results.incomplete.csv'}\n") and stderr.count("\n") == 1, stderr


def gone(pid: int, seconds: float = 5) -> bool:
    """Whether process ``pid`` has ended (a zombie not yet reaped by its new parent too)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.02)
    return False


@pytest.mark.slow
@pytest.mark.parametrize("faults, code", [
    ("F:fmi2DoStep:fork@0.25", 0),                              # the run then ends as usual
    ("F:fmi2DoStep:fork@0.25;F:fmi2DoStep:crash@0.25", 1)])     # its worker crashes after
def test_a_child_forked_by_an_fmu_in_a_worker_ends_with_the_worker(system, tmp_path, monkeypatch,
                                                                    faults, code):
    # the child (a copy of the worker, sleeping 60 s) is in the worker's process group:
    # the master kills the group with the worker (before, it outlived the run)
    child = tmp_path / "child"
    monkeypatch.setenv("FAULTY_FMU_CHILD", str(child))
    proc, out, _ = cli_run(system, tmp_path, faults)
    try:
        result = ended(proc, tmp_path)
    finally:
        pid = int(child.read_text()) if child.exists() else None
        if pid is not None and not gone(pid, 0):
            os.kill(pid, signal.SIGKILL)
    assert result[0] == code, result[2]
    assert pid is not None and gone(pid)


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["fmi2DoStep:exit@0.25", "fmi2ExitInitializationMode:exit"])
def test_an_fmu_calling_exit_in_the_masters_process_is_an_error(system, tmp_path, fault):
    # C's exit() skips Python's finalization: the run ended with status 0 and nothing
    # printed, as if it had succeeded (master.fmi.exitguard)
    # (its temporary folder stays, as after a crash: nothing of Python runs after exit())
    proc, out, _ = cli_run(system, tmp_path, f"F:{fault}", where="--serial")
    code, stdout, stderr = ended(proc, tmp_path, timeout=30, clean=False)
    assert code == 1, (code, stderr)
    assert stderr == ("auvtrack: error: an FMU in this process ended it by calling exit() "
                      "during the run; the run did not finish (run the FMUs in worker "
                      "processes, --parallel COMP, to see which one) (exit status 0)\n")
    assert not (out / "results.csv").exists()
