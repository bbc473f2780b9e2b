"""FMUs in worker processes (``simulate(parallel=...)``, ``master.workers.remote``): the same results
as the serial run, the OwnProcess annotation, failures and crashes inside a worker, and no
worker process outliving its run (not even a master that dies)."""
from __future__ import annotations

import ast
import json
import logging
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import mastertest_kit as kit
import pytest
from pythonfmu.builder import FmuBuilder

from fmus.build import adopt
from master import MasterError, simulate
from master.ssp.flatten import flatten
from master.ssp.package import open_source
from master.ssp.ssd import load_ssd
from master.ssp.xmlio import MASTER_ANNOTATION, MASTER_NS
from master.workers import handover, native
from master.workers.remote import available, usable_cores

pytestmark = pytest.mark.skipif(available() is not None, reason=str(available()))

ROOT = Path(__file__).resolve().parents[2]
FAULTY = Path(__file__).parent / "slaves" / "remotetest_faulty.py"


# --- worker processes, seen through /proc -----------------------------------------------

def workers(marker: str, parent: int | None = None) -> dict[str, int]:
    """Live ``python -m master.workers.remote`` processes whose command line holds ``marker``
    (e.g. the temp folder their FMU was extracted to), children of ``parent`` if given:
    instance name -> pid."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            state, ppid = (entry / "stat").read_text().rsplit(")", 1)[1].split()[:2]
        except OSError:
            continue
        if state == "Z" or len(argv) < 4 or argv[1:3] != [b"-m", b"master.workers.remote"]:
            continue
        spec = argv[3].decode()
        if marker in spec and (parent is None or int(ppid) == parent):
            found[ast.literal_eval(spec)["instanceName"]] = int(entry.name)
    return found


def remaining_workers(marker: str, timeout: float = 5.0) -> dict[str, int]:
    """The workers of ``marker`` still running once none is left or ``timeout`` passed."""
    deadline = time.monotonic() + timeout
    while (left := workers(marker)) and time.monotonic() < deadline:
        time.sleep(0.02)
    return left


class Spy:
    """``simulate``'s progress factory and bar: after the first step notes the workers of
    this process (``seen``: instance name -> pid); ``action(n, bar)`` runs after step n."""

    def __init__(self, marker: str, action=None):
        self.marker, self.action = marker, action
        self.seen: dict[str, int] | None = None
        self.n = 0

    def __call__(self, total: int) -> "Spy":
        return self

    def update(self, n: int) -> None:
        self.n += n
        if self.seen is None:
            self.seen = workers(self.marker, parent=os.getpid())
        if self.action is not None:
            self.action(self.n, self)

    def close(self) -> None:
        pass


@pytest.fixture
def marker(private_tempdir) -> str:
    """What the command lines of this test's workers hold: the master's temp folder."""
    return str(private_tempdir)


@pytest.fixture(scope="module")
def faulty(tmp_path_factory) -> Path:
    """The FMU of slaves/remotetest_faulty.py (crashes only in workers, see there)."""
    return adopt(Path(FmuBuilder.build_FMU(FAULTY, dest=tmp_path_factory.mktemp("faulty"))))


def faulty_system(fmus, faulty, folder: Path, params) -> Path:
    """Src -> I -> K, K the faulty FMU with ``params`` (K.u = I.x = 0.1 k after step k)."""
    comps = [kit.component("Src", "source"), kit.component("I", "integrator"),
             kit.component("K", "faulty", inline=params,
                           connectors=[("u", "input", "Real"), ("x", "output", "Real")])]
    path = kit.system_folder(folder, fmus, kit.ssd(comps, [kit.connection("Src.y", "I.u"),
                                                           kit.connection("I.x", "K.u")]),
                             kinds=["source", "integrator"])
    (folder / "faulty.fmu").write_bytes(faulty.read_bytes())
    return path


def system(fmus, folder: Path, components, connections=(), **kw) -> Path:
    return kit.system_folder(folder, fmus, kit.ssd(components, connections, **kw))


def failures(path, tmp_path, parallel, **kw) -> list[str]:
    """The MasterError messages of a serial and a ``parallel`` run of ``path`` (into
    tmp_path/serial and tmp_path/parallel, each folder written as OUT)."""
    messages = []
    for name, remote in (("serial", ()), ("parallel", parallel)):
        out = tmp_path / name
        with pytest.raises(MasterError) as e:
            simulate(path, out, parallel=remote, **kw)
        messages.append(str(e.value).replace(str(out), "OUT"))
    return messages


def same_run(path, tmp_path, parallel, marker, **kw):
    """Run ``path`` serially and with ``parallel``; assert the workers were those and the
    results are byte for byte the same; both results."""
    serial = simulate(path, tmp_path / "serial", parallel=(), **kw)
    spy = Spy(marker)
    remote = simulate(path, tmp_path / "parallel", parallel=parallel, progress=spy, **kw)
    assert serial.parallel == [] and remote.parallel == [n for n in remote.components if n in parallel]
    assert set(spy.seen) == set(parallel)
    assert remote.results_path.read_bytes() == serial.results_path.read_bytes()
    assert remote.retried_steps == serial.retried_steps
    return serial, remote


# --- the same results ----------------------------------------------------------------------

# Src -> G (gain) -> I, the integrator of the test
CHAIN = [kit.component("Src", "source"), kit.component("G", "gain")]
CHAIN_LINKS = [kit.connection("Src.y", "G.u"), kit.connection("G.y", "I.u")]


# every exchanged type crosses a process boundary both ways: Src -> P (probe: Real, Integer,
# Boolean) -> G (gain) -> I (integrator) -> C (the C FMU, with units and Booleans) -> S (stepper)
MIXED = ([kit.component("Src", "source", inline=[("c", "Real", "2.0"), ("label", "String", "far")]),
          kit.component("P", "probe"),
          kit.component("G", "gain", inline=[("k", "Real", "0.5"), ("b", "Real", "0.25")]),
          kit.component("I", "integrator", inline=[("x0", "Real", "1.0")]),
          kit.component("C", "c", inline=[("k", "Real", "3")]),
          kit.component("S", "stepper")],
         [kit.connection("Src.y", "P.ri"), kit.connection("Src.n", "P.ii"),
          kit.connection("Src.flag", "P.bi"), kit.connection("P.ro", "G.u"),
          kit.connection("G.y", "I.u"), kit.connection("I.x", "C.u"),
          kit.connection("P.bo", "C.b_in"), kit.connection("C.y", "S.u")])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("parallel", [["P", "I", "S"], ["C"]])
def test_parallel_results_equal_serial(fmus, tmp_path, marker, algorithm, parallel):
    path = system(fmus, tmp_path / "sys", *MIXED)
    serial, remote = same_run(path, tmp_path, parallel, marker, algorithm=algorithm)
    assert remote.parallel == [n for n in ["P", "I", "C", "S"] if n in parallel]
    assert serial.rows == remote.rows == 11
    # the values did travel: S integrates C.y = 3 I.x with I.x rising from 1
    assert kit.column(remote.results_path, "S.steps")[-1] == 10
    assert kit.column(remote.results_path, "S.x")[-1] > 3.0


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_parallel_step_multiples_equal_serial(fmus, tmp_path, marker, algorithm):
    # S steps every 2 macro steps, on an input that changes every step
    comps = [kit.component("Src", "source", inline=[("c", "Real", "1.0")]),
             kit.component("I", "integrator"), kit.component("S", "stepper"),
             kit.component("I2", "integrator")]
    conns = [kit.connection("Src.y", "I.u"), kit.connection("I.x", "S.u"),
             kit.connection("S.x", "I2.u")]
    path = system(fmus, tmp_path / "sys", comps, conns, stop="0.5")
    _, remote = same_run(path, tmp_path, ["S", "I2"], marker, algorithm=algorithm,
                         step_multiples={"S": 2, "I2": 3})
    assert kit.column(remote.results_path, "S.steps") == [0, 0, 1, 1, 2, 3]


def test_parallel_events_and_recorded_variables_equal_serial(fmus, tmp_path, marker):
    # an event sets a remote FMU's parameter mid-run; parameters of remote FMUs recorded
    events = tmp_path / "events.toml"
    events.write_text('[[event]]\ntime = 0.5\nset = { "G.k" = 4.0, "G.b" = -1.0 }\n')
    path = system(fmus, tmp_path / "sys", CHAIN + [kit.component("I", "integrator")], CHAIN_LINKS)
    _, remote = same_run(path, tmp_path, ["G", "I"], marker, events=events,
                         record=["G.*", "I.*"], record_every=3)
    assert "G.k" in remote.columns and "I.discard_at" in remote.columns
    assert kit.column(remote.results_path, "time") == pytest.approx([0, 0.3, 0.6, 0.9, 1.0])
    assert kit.column(remote.results_path, "G.k") == [2.0, 2.0, 4.0, 4.0, 4.0]
    assert kit.column(remote.results_path, "G.y") == [2.0, 2.0, 3.0, 3.0, 3.0]


def test_recorded_string_of_a_worker_fmu_equals_serial(fmus, tmp_path, marker):
    # Strings have no shared buffers: each get is a request to the worker
    comps = [kit.component("Src", "source", inline=[("label", "String", "sonar-1")]),
             kit.component("I", "integrator")]
    path = system(fmus, tmp_path / "sys", comps, [kit.connection("Src.y", "I.u")])
    _, remote = same_run(path, tmp_path, ["Src"], marker, record=["Src.label", "I.x"])
    header, rows = kit.read_csv(remote.results_path)
    assert header[:2] == ["time", "Src.label"]
    assert {row[1] for row in rows} == {"sonar-1"}


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("parallel", [["S", "C"], ["C", "S2"]])  # S discards in a worker, here
def test_parallel_rollback_equal_serial(fmus, tmp_path, marker, algorithm, parallel):
    # S discards every 0.1 s step (max_step 0.03); all FMUs have FMU state (stepper, C)
    comps = [kit.component("S", "stepper", inline=[("max_step", "Real", "0.03"), ("u", "Real", "1.0")]),
             kit.component("C", "c"), kit.component("S2", "stepper")]
    conns = [kit.connection("S.x", "C.u"), kit.connection("C.y", "S2.u")]
    path = system(fmus, tmp_path / "sys", comps, conns, stop="0.3")
    serial, remote = same_run(path, tmp_path, parallel, marker, algorithm=algorithm,
                              rollback=True, warn=lambda w: None)
    assert serial.retried_steps == remote.retried_steps == 3
    assert kit.column(remote.results_path, "S.steps") == [0, 4, 8, 12]


def test_paper_scenario_runs_the_estimator_in_a_worker_by_default(paper_ssp, tmp_path, marker,
                                                                  caplog, monkeypatch):
    """The default placement, on a machine the hand-over judges idle whatever the other
    tests are doing (the judgement itself, busy or not: test_master_fallback.py)."""
    if usable_cores() < 2:
        pytest.skip(f"{usable_cores()} usable CPU core: the annotation is not honoured")
    monkeypatch.setattr(handover, "BUSY_CORES", 1e9)   # the start-up never finds it busy
    monkeypatch.setattr(handover, "STALL", 2.0)        # nor does any window while stepping
    monkeypatch.setattr(handover, "RATIO", 1e9)
    serial = simulate(paper_ssp, tmp_path / "serial", stop_time=30, parallel=())
    spy = Spy(marker)
    with caplog.at_level(logging.INFO, logger="master"):
        default = simulate(paper_ssp, tmp_path / "default", stop_time=30, progress=spy)
    moved = [r.getMessage() for r in caplog.records if "the master's process" in r.getMessage()]
    assert moved == []
    assert default.parallel == ["Estimator"] and serial.parallel == []
    assert set(spy.seen) == {"Estimator"}
    assert default.steps == 300
    assert default.results_path.read_bytes() == serial.results_path.read_bytes()


# --- the OwnProcess annotation ----------------------------------------------------------------

def annotated(component_xml: str, annotation_type: str = MASTER_ANNOTATION,
              element: str = "OwnProcess") -> str:
    """``component_xml`` (an ssd:Component) with our master annotation."""
    ann = (f'<ssd:Annotations><ssc:Annotation type="{annotation_type}">'
           f'<mst:{element} xmlns:mst="{MASTER_NS}"/></ssc:Annotation></ssd:Annotations>')
    assert component_xml.endswith("</ssd:Component>")
    return component_xml.removesuffix("</ssd:Component>") + ann + "</ssd:Component>"


ANNOTATED = ([kit.component("Src", "source"),
              annotated(kit.component("I", "integrator", inline=[("x0", "Real", "1")])),
              annotated(kit.component("G", "gain"), annotation_type="com.example.other"),
              annotated(kit.component("G2", "gain"), element="Elsewhere"),
              kit.system("Sub", [annotated(kit.component("J", "integrator"))])],
             [kit.connection("Src.y", "I.u"), kit.connection("I.x", "G.u")])


def test_own_process_annotation_is_read_from_a_valid_ssd(fmus, tmp_path):
    path = system(fmus, tmp_path / "sys", *ANNOTATED)
    doc = load_ssd(open_source(path, tmp_path / "work"))  # schema-validated
    flags = {c.name: c.own_process for c in flatten(doc).components}
    assert flags == {"Src": False, "I": True, "G": False, "G2": False, "Sub.J": True}


@pytest.mark.parametrize("cores, parallel, expected", [
    (3, None, ["I", "Sub.J"]),   # a core for the master and each annotated component
    (2, None, []),               # too few cores: the annotation is not honoured
    (3, (), []),                 # () disables it
    (1, ["G"], ["G"]),           # names given: exactly those, whatever the cores
])
def test_own_process_annotation_chooses_the_workers(fmus, tmp_path, marker, monkeypatch,
                                                    cores, parallel, expected):
    monkeypatch.setattr("master.simulation.usable_cores", lambda: cores)
    path = system(fmus, tmp_path / "sys", *ANNOTATED)
    spy = Spy(marker)
    r = simulate(path, tmp_path / "out", parallel=parallel, progress=spy)
    assert r.parallel == expected
    assert sorted(spy.seen) == expected
    serial = simulate(path, tmp_path / "serial", parallel=())
    assert r.results_path.read_bytes() == serial.results_path.read_bytes()


@pytest.mark.parametrize("options", [{"algorithm": "gauss-seidel"}, {"rollback": True},
                                     {"step_multiples": {"I": 2}}])
def test_own_process_annotation_is_ignored_where_steps_cannot_overlap(
        fmus, tmp_path, marker, monkeypatch, options):
    # Gauss-Seidel waits for each FMU in turn; rollback saves states by request; a step
    # multiple steps FMUs one by one: a worker would only add its hand-overs
    monkeypatch.setattr("master.simulation.usable_cores", lambda: 3)
    path = system(fmus, tmp_path / "sys", *ANNOTATED)
    assert simulate(path, tmp_path / "default", **options).parallel == []
    named = simulate(path, tmp_path / "named", parallel=["I"], **options)
    assert named.parallel == ["I"]


# --- errors -----------------------------------------------------------------------------------

def test_unknown_parallel_component(fmus, tmp_path, marker):
    path = system(fmus, tmp_path / "sys", CHAIN + [kit.component("I", "integrator")], CHAIN_LINKS)
    with pytest.raises(MasterError, match=r"^--parallel 'Nope': no component 'Nope' "
                                          r"\(components: Src, G, I\)$"):
        simulate(path, tmp_path / "out", parallel=["I", "Nope"])
    assert not (tmp_path / "out" / "results.csv").exists()
    assert workers(marker) == {}


@pytest.fixture(params=["C", "Python"])
def loop(request, monkeypatch) -> str:
    """The loop the workers step in (``master.workers.native``: C where it can)."""
    if request.param == "Python":
        monkeypatch.setenv(native.ENVIRONMENT, "python")
    return request.param


@pytest.mark.parametrize("kind, params, log", [
    ("integrator", [("discard_at", "Real", "0.25")], "integrator refuses the step at t=0.3"),
    ("integrator", [("fail_at", "Real", "0.15")], "integrator blew up at t=0.2"),
    ("c", [("max_step", "Real", "0.03")], "step size 0.1 exceeds max_step 0.03"),
])
def test_fmu_failure_in_a_worker_reads_as_in_serial(fmus, tmp_path, marker, loop, kind, params,
                                                    log):
    connectors = [c for c in kit.CONNECTORS[kind] if c[0] in ("u", "x")]
    path = system(fmus, tmp_path / "sys",
                  CHAIN + [kit.component("I", kind, inline=params, connectors=connectors)],
                  CHAIN_LINKS)
    messages = failures(path, tmp_path, ["I"], rollback=False)
    for name in ("serial", "parallel"):
        out = tmp_path / name
        assert not (out / "results.csv").exists() and (out / "results.incomplete.csv").exists()
    assert messages[0] == messages[1]
    assert messages[1].startswith("component 'I': fmi2DoStep failed (")
    assert log in messages[1]
    assert remaining_workers(marker) == {}


def test_fmu_that_cannot_load_in_a_worker_reads_as_in_serial(fmus, tmp_path, marker):
    folder = tmp_path / "sys"
    system(fmus, folder, [kit.component("Src", "source"),
                          kit.component("C", "c", connectors=[("u", "input", "Real")])],
           [kit.connection("Src.y", "C.u")])
    with zipfile.ZipFile(folder / "c.fmu", "w") as z:  # a binary that is no library
        z.write(Path(__file__).parent / "cfmu" / "modelDescription.xml", "modelDescription.xml")
        z.writestr("binaries/linux64/mastertest_c.so", b"not a library")
    messages = []
    for name, parallel in (("serial", ()), ("parallel", ["C"])):  # the serial one first
        with pytest.raises(MasterError) as e:
            simulate(folder, tmp_path / name, parallel=parallel, warn=lambda w: None)
        messages.append(re.sub(r"master-\w+", "master-X", str(e.value)))
    assert messages[0] == messages[1]
    assert re.match(r"^component 'C': cannot load .*c\.fmu: Failed to load shared library .*"
                    r"mastertest_c\.so", messages[1]), messages[1]
    assert remaining_workers(marker) == {}


@pytest.mark.parametrize("params, match", [
    ([("crash_at", "Real", "0.25")],
     r"^component 'K': its worker process ended \(exit code 23\) during fmi2DoStep at t=0\.3 "
     r"\(results up to t=0\.3 kept in .*results\.incomplete\.csv\)$"),
    ([("crash_in_init", "Boolean", "true")],
     r"^component 'K': its worker process ended \(exit code 23\) during "
     r"fmi2ExitInitializationMode at t=0\.0 \(during initialization\)$"),
])
def test_fmu_crashing_its_worker_stops_the_run(fmus, faulty, tmp_path, marker, params, match):
    path = faulty_system(fmus, faulty, tmp_path / "sys", params + [("exit_code", "Integer", "23")])
    with pytest.raises(MasterError, match=match):
        simulate(path, tmp_path / "out", parallel=["K"])
    assert not (tmp_path / "out" / "results.csv").exists()
    assert remaining_workers(marker) == {}


@pytest.mark.parametrize("algorithm", [
    pytest.param("jacobi", marks=pytest.mark.xfail(strict=True, reason=(
        "a worker sets the inputs of a Jacobi step at the start of its next step, so a "
        "refused input stops the run one step later than in serial (t=0.3, not t=0.2)"))),
    "gauss-seidel"])
def test_input_refused_in_a_worker_reads_as_in_serial(fmus, faulty, tmp_path, marker, loop,
                                                      algorithm):
    # K refuses u = I.x = 0.3 (after the step from t=0.2), in fmi2SetReal
    path = faulty_system(fmus, faulty, tmp_path / "sys", [("refuse_above", "Real", "0.25")])
    messages = failures(path, tmp_path, ["K"], algorithm=algorithm)
    assert re.match(r"^component 'K': fmi2SetReal failed \(error\) at t=0\.2: .*"
                    r"is above 0\.25.* \(results up to t=0\.2 kept in ", messages[0]), messages[0]
    assert messages[1] == messages[0]
    assert remaining_workers(marker) == {}


def test_killed_worker_stops_the_run(fmus, tmp_path, marker):
    comps = [kit.component("Src", "source"), kit.component("I1", "integrator"),
             kit.component("I2", "integrator")]
    path = system(fmus, tmp_path / "sys", comps,
                  [kit.connection("Src.y", "I1.u"), kit.connection("I1.x", "I2.u")])
    killed = []

    def kill(n, spy):
        if n == 3:
            killed.append(spy.seen["I1"])
            os.kill(spy.seen["I1"], signal.SIGKILL)

    spy = Spy(marker, kill)
    # the kill comes while the workers' step from t=0.3 runs (Jacobi starts it before the
    # master records t=0.3) or after it finished: the run stops at the first call that
    # finds the worker gone, the step's or the next exchange's
    with pytest.raises(MasterError, match=r"^component 'I1': its worker process ended \(signal 9: "
                                          r"SIGKILL\) during fmi2(DoStep|GetReal) at t=0\.[34] \(results up "
                                          r"to t=0\.[34] kept in ") as e:
        simulate(path, tmp_path / "out", parallel=["I1", "I2"], progress=spy)
    last = float(re.search(r"up to t=(0\.[34])", str(e.value)).group(1))
    assert killed and set(spy.seen) == {"I1", "I2"}
    times = kit.column(tmp_path / "out" / "results.incomplete.csv", "time")
    assert times == [0.0, 0.1, 0.2, 0.3, 0.4][:round(last * 10) + 1]
    assert remaining_workers(marker) == {}


# --- no orphans -------------------------------------------------------------------------------

@pytest.mark.parametrize("outcome", ["done", "failed", "interrupted"])
def test_no_worker_outlives_its_run(fmus, tmp_path, marker, outcome):
    params = [("discard_at", "Real", "0.45")] if outcome == "failed" else []
    comps = CHAIN + [kit.component("I", "integrator", inline=params)]
    path = system(fmus, tmp_path / "sys", comps, CHAIN_LINKS)

    def interrupt(n, spy):
        if outcome == "interrupted" and n == 2:
            raise KeyboardInterrupt

    spy = Spy(marker, interrupt)
    expected = {"done": None, "failed": MasterError, "interrupted": KeyboardInterrupt}[outcome]
    if expected is None:
        simulate(path, tmp_path / "out", parallel=["G", "I"], progress=spy)
    else:
        with pytest.raises(expected):
            simulate(path, tmp_path / "out", parallel=["G", "I"], progress=spy)
    assert set(spy.seen) == {"G", "I"}
    assert remaining_workers(marker) == {}


DYING_MASTER = """\
import os, signal, sys
sys.path.insert(0, {tests!r})
from master import simulate
from test_master_remote import Spy

def die(n, spy):
    if n == 3:
        print(" ".join(map(str, spy.seen.values())), flush=True)
        os.kill(os.getpid(), signal.SIGKILL)  # the master dies abruptly

simulate(sys.argv[1], sys.argv[2], parallel=["G", "I"], progress=Spy(sys.argv[3], die))
print("the run ended", flush=True)
"""


def test_no_worker_outlives_a_master_that_dies(fmus, tmp_path):
    path = system(fmus, tmp_path / "sys", CHAIN + [kit.component("I", "integrator")], CHAIN_LINKS)
    child_tmp = tmp_path / "child_tmp"
    child_tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(child_tmp),
               PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    script = DYING_MASTER.format(tests=str(Path(__file__).parent))
    # output to files, not pipes: orphaned workers would hold a pipe open
    with open(tmp_path / "stdout", "w+") as stdout, open(tmp_path / "stderr", "w+") as stderr:
        code = subprocess.run([sys.executable, "-c", script, str(path), str(tmp_path / "out"),
                               str(child_tmp)], env=env, stdout=stdout, stderr=stderr,
                              timeout=60).returncode
    printed = (tmp_path / "stdout").read_text()
    assert code == -signal.SIGKILL, (tmp_path / "stderr").read_text()
    assert len(printed.split()) == 2, printed  # both workers ran when the master died
    left = remaining_workers(str(child_tmp))
    for pid in left.values():  # not to leave them behind when this fails
        os.kill(pid, signal.SIGKILL)
    assert left == {}


# --- the CLI ----------------------------------------------------------------------------------

def cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", *map(str, args),
                           "--no-progress", "--no-report"], capture_output=True, text=True)


def assert_one_line_error(proc, code: int, *words: str) -> None:
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auvtrack: error: "), proc.stderr
    for word in words:
        assert word in lines[0], lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout


def test_cli_serial_and_parallel_exclude_each_other(paper_ssp, tmp_path):
    out = tmp_path / "out"
    proc = cli(paper_ssp, "--serial", "--parallel", "Estimator", "--out", out)
    assert_one_line_error(proc, 2, "--serial", "--parallel")
    assert not out.exists()


def test_cli_unknown_parallel_component(paper_ssp, tmp_path):
    out = tmp_path / "out"
    proc = cli(paper_ssp, "--parallel", "Nope", "--out", out)
    assert_one_line_error(proc, 1, "'Nope'", "Estimator")
    assert not (out / "results.csv").exists()


def test_cli_run_record_names_the_parallel_components(paper_ssp, tmp_path):
    out = tmp_path / "out"
    proc = cli(paper_ssp, "--parallel", "Estimator", "--stop-time", "1", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "run.json").read_text())["parallel"] == ["Estimator"]
