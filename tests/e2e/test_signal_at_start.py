"""A signal at each moment of a run's start-up (and end) ends `auvtrack run` as interrupted
(issue 24): the signal is sent from inside a test FMU's own Python (our binary, in the
master's process), at its module's import, in its constructor, in each call up to the first
step, and in fmi2Terminate, so each moment is hit every time. Before the fix, a signal in
the import or the constructor failed fmi2Instantiate: "component 'S': fmi2Instantiate failed
(failure): ... interrupted (Ctrl-C)", exit 1."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import fmu_kit
from auvtrack import cli

ROOT = Path(__file__).resolve().parents[2]
MODULE = "signalself"
MOMENTS = ("import", "constructor", "setup_experiment", "enter_initialization_mode",
           "exit_initialization_mode", "do_step", "terminate")

SLAVE = '''\
"""Sends its own process the signal $SIGNAL_SELF (e.g. SIGTERM) at the moment $SIGNAL_AT."""
import os
import signal

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


def at(moment):
    if os.environ.get("SIGNAL_AT") == moment:
        os.kill(os.getpid(), signal.Signals[os.environ["SIGNAL_SELF"]])
        # Python runs the handler at its next check: in this function or its caller


at("import")
exec("at('import, in exec')")  # as namedtuple, dataclasses and attrs run code


class SignalSelf(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        at("constructor")

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        at("setup_experiment")

    def enter_initialization_mode(self):
        at("enter_initialization_mode")

    def exit_initialization_mode(self):
        at("exit_initialization_mode")

    def do_step(self, current_time, step_size):
        at("do_step")
        self.y = current_time + step_size
        return True

    def terminate(self):
        at("terminate")
'''

SSD = '''<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="signals"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">
  <ssd:System name="sys">
    <ssd:Elements>
      <ssd:Component name="S" source="resources/SignalSelf.fmu">
        <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.5"/>
</ssd:SystemStructureDescription>
'''


@pytest.fixture(scope="module")
def system(tmp_path_factory) -> Path:
    """An SSP folder of one SignalSelf component."""
    work = tmp_path_factory.mktemp("signal_self")
    fmu = fmu_kit.build_pythonfmu(SLAVE, f"{MODULE}.py", work)
    folder = work / "ssp"
    (folder / "resources").mkdir(parents=True)
    fmu.rename(folder / "resources" / "SignalSelf.fmu")
    (folder / "SystemStructure.ssd").write_text(SSD)
    return folder


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """Python's own SIGINT handling (as a command line has; whatever an earlier test left),
    the slave's module imported afresh, temporary files in a folder of this test's."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.modules.pop(MODULE, None)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr("tempfile.tempdir", None)
    yield tmp
    signal.signal(signal.SIGINT, previous)
    sys.modules.pop(MODULE, None)


def run(system: Path, out: Path, moment: str, sig: signal.Signals, monkeypatch, capsys):
    monkeypatch.setenv("SIGNAL_AT", moment)
    monkeypatch.setenv("SIGNAL_SELF", sig.name)
    code = cli.main(["run", str(system), "--out", str(out), "--no-progress", "--step", "0.1"])
    return code, capsys.readouterr()


@pytest.mark.parametrize("moment", MOMENTS)
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP],
                         ids=lambda s: s.name)
def test_a_signal_at_each_moment_of_the_start_is_an_interruption(system, fresh, tmp_path,
                                                                 monkeypatch, capsys,
                                                                 moment, sig):
    out = tmp_path / "out"
    code, captured = run(system, out, moment, sig, monkeypatch, capsys)
    name = "SIGINT (Ctrl-C)" if sig == signal.SIGINT else sig.name
    assert code == 128 + sig, captured.err
    [line] = captured.err.splitlines()   # one line: no FMU blamed, no traceback
    assert line.startswith(f"auvtrack: interrupted by {name}"), line
    assert list(fresh.iterdir()) == []   # no extracted SSP or FMU left
    left = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    if moment == "do_step":                # recording had begun: the rows so far
        assert line.endswith(f"kept in {out}/results.incomplete.csv")
        assert left == ["results.incomplete.csv"]
    elif moment == "terminate":            # fmi2Terminate comes before the commit (a
        # failure there fails the run, docs/master.md "Faults at FMI calls"): every row is
        # kept, as the rows of a run that did not end cleanly
        assert line.endswith(f"kept in {out}/results.incomplete.csv")
        assert left == ["results.incomplete.csv"]
    else:
        assert left == []
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL   # the command's handlers go


@pytest.mark.parametrize("moment", ["import", "import, in exec"])
def test_the_command_exits_with_the_signal_status(system, tmp_path, moment):
    # the same through the process: the status a scheduler sees, and nothing on stdout; an
    # interrupt that passed through an exec() of a string must not end it by SIGINT (CPython
    # 3.11 notes it as unhandled, and `python -m` then kills itself with SIGINT at exit)
    out = tmp_path / "out"
    env = dict(os.environ, SIGNAL_AT=moment, SIGNAL_SELF="SIGTERM", TMPDIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-m", "auvtrack", "run", str(system), "--out",
                           str(out), "--no-progress", "--step", "0.1"], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=120)
    assert (proc.returncode, proc.stdout, proc.stderr) == (143, "", "auvtrack: interrupted by "
                                                           "SIGTERM\n")


def test_a_signal_while_child_processes_start_is_held_back_then_raised():
    # `auvtrack sweep` starts its Dask cluster inside `deferred`: the children it starts
    # inherit the three signals blocked, and one sent meanwhile is raised after the block
    # a thread started before, which does not block them (as a numerical library's): the
    # kernel gives it the signal, which must not be dropped
    import threading

    from auvtrack import interrupt

    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    previous = interrupt.install()
    try:
        with pytest.raises(KeyboardInterrupt):
            with interrupt.deferred():
                child = subprocess.run([sys.executable, "-c", "import signal; print(sorted(int(s) for s "
                                        "in signal.pthread_sigmask(signal.SIG_BLOCK, [])))"],
                                       capture_output=True, text=True, check=True)
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(10 ** 5):   # the handler would run here: it only notes it
                    pass
                reached = True
        assert reached and interrupt.received() == signal.SIGTERM
        blocked = {int(s) for s in child.stdout.strip("[]\n").split(", ")} & {1, 2, 15}
        assert blocked == {signal.SIGHUP, signal.SIGINT, signal.SIGTERM}
    finally:
        interrupt.restore(previous)
        stop.set()
        other.join()


def test_an_interrupted_build_tool_is_asked_to_end_not_killed(tmp_path):
    # auvtrack build's tools (the FMU builder, the C compiler) get SIGTERM when the build is
    # interrupted, and are waited for: they remove their temporary files (a compiler's
    # ccXXXX.s, the builder's folders), which SIGKILL (subprocess.run's way) leaves behind
    import threading

    from fmus.compiler import run_tool

    scratch = tmp_path / "scratch"
    tool = ("import os, signal, sys, time\n"
            f"os.mkdir({str(scratch)!r})\n"
            f"signal.signal(signal.SIGTERM, lambda *a: (os.rmdir({str(scratch)!r}), sys.exit(3)))\n"
            f"open({str(tmp_path / 'ready')!r}, 'w').close()\n"
            "time.sleep(60)\n")

    def ctrl_c_once_ready(main=threading.main_thread().ident):
        for _ in range(600):
            if (tmp_path / "ready").exists():
                signal.pthread_kill(main, signal.SIGINT)   # Ctrl-C while the tool runs
                return
            time.sleep(0.05)

    timer = threading.Thread(target=ctrl_c_once_ready)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_tool([sys.executable, "-c", tool], grace_s=20)
    finally:
        timer.join()
        signal.signal(signal.SIGINT, previous)
    assert not scratch.exists()
