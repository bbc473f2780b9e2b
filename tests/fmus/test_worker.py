"""The worker process (docs/design.md, "The worker process"): a host whose process runs
another Python than the FMU's gets each instance run in a worker process, with the numbers
of an in-process run, bit for bit.

- fmpy.simulate_fmu of each of the six co-simulation FMUs in a fresh venv of every other
  Python on this machine (3.12, 3.13; only fmpy installed, once per test run) equals the
  same run under the build's Python in-process, where no worker is started;
- AUVTRACK_FMU_ISOLATE=worker forces the worker in a Python host of the build's version and
  in the C host (auvtrack/check/hosts/fmi2_host.c): the same numbers; FMU state get/set and
  serialize/deserialize, reset and two instances through the worker (auvtrack.check's probe);
- a worker killed with SIGKILL: the next call is fmi2Fatal naming the signal, no hang, later
  calls fmi2Fatal, fmi2FreeInstance fine; no worker outlives its host (normal exit with the
  instance alive, SIGKILL of the host); an instance made on a thread that then ended lives on.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from fmus.build import SLAVES
from shared import MINE, other_pythons, unzip_folder, venv_with
from test_binary import folders, host  # noqa: F401 - fixtures: the C host, the FMUs unzipped

MODELS = list(SLAVES)
HERE = Path(__file__).resolve().parent
RUNNER = HERE / "worker_runner.py"
H, N = 0.1, 100                    # 10 s of the 30 s input signals
T = np.arange(301) * H
ROOT = HERE.parent.parent


# --- the cases: the inputs and parameters of tests/fmus/test_fmu_matches_component.py --------

def signals(**columns) -> np.ndarray:
    dtype = [("time", np.float64)] + [(k, np.asarray(v).dtype) for k, v in columns.items()]
    arr = np.zeros(len(T), dtype=dtype)
    arr["time"] = T
    for name, values in columns.items():
        arr[name] = values
    return arr


def _pings() -> np.ndarray:
    """Sonar-like measurements: a ping every 0.3 s, valid for the first 20 s."""
    count = (np.floor(T / 0.3 + 1e-9) + 1).astype(np.int32)
    return signals(range=30.0 + 0.1 * np.sin(T), bearing=0.4 + 0.01 * np.cos(2 * T),
                   valid=T < 20.0, ping_count=count, sensor_x=270.0 - 2.5 * T,
                   sensor_y=310.0 - 0.5 * T, sensor_psi=-0.2 + 0.01 * T)


CASES = {
    "Target": (None, {"center_x": 10.0, "center_y": -5.0, "radius": 40.0,
                      "angular_rate": 0.02, "phase": 0.3}),
    "Vehicle": (lambda: signals(F=100.0 + 50.0 * np.sin(0.05 * T), T=20.0 * np.sin(0.3 * T)),
                {"x0": 270.0, "y0": 310.0, "psi0": -0.3, "current_speed": 0.2,
                 "current_direction": 1.0, "internal_step": 0.025, "m11": 230.0}),
    "Sonar": (lambda: signals(auv_x=270.0 - 2.5 * T, auv_y=310.0 - 0.5 * T,
                              auv_psi=-0.2 + 0.01 * T, target_x=300.0 + 3.0 * np.sin(0.1 * T),
                              target_y=300.0 + 0.0 * T),
              {"seed": 42, "sample_period": 0.3, "sigma_range": 0.7}),
    "Estimator": (_pings, {"accel_psd": 0.01}),
    "Controller": (lambda: signals(target_x=300.0 + 0.4 * T, target_y=300.0 + 0.0 * T,
                                   target_valid=T >= 1.0, x=250.0 + 0.3 * T,
                                   y=290.0 + 0.0 * T, psi=0.1 * np.sin(0.2 * T),
                                   r=0.02 * np.cos(0.2 * T)),
                   {"surge_ki": 2.0, "heading_ki": 5.0}),
    "EkfEstimator": (_pings, {"accel_psd": 0.01}),
}


@pytest.fixture(scope="module")
def cases(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("cases")
    paths = {}
    for model, (inputs, params) in CASES.items():
        paths[model] = folder / f"{model}.npz"
        np.savez(paths[model], inputs=inputs() if inputs else np.array([]),
                 params=json.dumps(params), stop_time=N * H, step=H)
    return paths


def simulate(python: str, fmu: Path, case: Path, out: Path, env=None) -> tuple[np.ndarray,
                                                                                dict]:
    """worker_runner.py under PYTHON: the result and the worker counts."""
    proc = subprocess.run([python, str(RUNNER), str(fmu), str(case), str(out)],
                          capture_output=True, text=True, timeout=300, cwd="/",
                          env={**os.environ, **(env or {})})
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = np.load(out)
    assert len(result) == N + 1
    return result, json.loads(proc.stdout.strip().splitlines()[-1])


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def in_process(build_dir, cases, tmp_path_factory) -> dict[str, np.ndarray]:
    """model -> its run under the build's Python, in-process: no worker is started."""
    folder = tmp_path_factory.mktemp("in_process")
    results = {}
    for model in MODELS:
        result, workers = simulate(sys.executable, build_dir / "fmus" / f"{model}.fmu",
                                   cases[model], folder / f"{model}.npy")
        assert workers == {"during": 0, "after": 0}, (model, workers)
        results[model] = result
    return results


# --- other Pythons, each a fresh venv with only fmpy ------------------------------------------

# the two newest (3.12 and 3.13 here): fmpy is pip-installed into a venv of each
OTHERS = dict(sorted(other_pythons().items(),
                     key=lambda item: tuple(map(int, item[0].split("."))))[-2:])


def fmpy_python(tmp_path_factory, version: str) -> str:
    """The python of a fresh venv of ``version`` with only fmpy (and what it depends on)."""
    made = venv_with(tmp_path_factory, OTHERS[version], version, ("fmpy",),
                     imports=("fmpy", "fmpy.simulation", "numpy"))
    if "error" in made:
        pytest.skip(made["error"])
    return made["python"]


@pytest.mark.slow
@pytest.mark.parametrize("version", sorted(OTHERS) or ["none"])
@pytest.mark.parametrize("model", MODELS)
def test_fmpy_under_another_python_runs_in_a_worker_bit_for_bit(build_dir, cases, in_process,
                                                                tmp_path_factory,
                                                                tmp_path, model, version):
    if version == "none":
        pytest.skip(f"no Python other than {MINE} on this machine")
    python = fmpy_python(tmp_path_factory, version)
    result, workers = simulate(python, build_dir / "fmus" / f"{model}.fmu", cases[model],
                               tmp_path / "out.npy")
    assert workers == {"during": 1, "after": 0}, workers
    assert same_bits(result, in_process[model])


# --- the worker forced ----------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_forced_worker_in_a_python_host_of_the_build_version(build_dir, cases, in_process,
                                                              tmp_path, model):
    result, workers = simulate(sys.executable, build_dir / "fmus" / f"{model}.fmu",
                               cases[model], tmp_path / "out.npy",
                               env={"AUVTRACK_FMU_ISOLATE": "worker"})
    assert workers == {"during": 1, "after": 0}, workers
    assert same_bits(result, in_process[model])


@pytest.mark.parametrize("model", MODELS)
def test_forced_worker_in_the_c_host_gives_the_same_numbers(host, folders, model):
    folder = folders[model]
    md = read_model_description(str(folder))
    vrs = ",".join(str(v.valueReference) for v in md.modelVariables if v.type == "Real")
    outputs = {}
    for mode in ("never", "worker"):
        proc = subprocess.run([str(host), "--steps", "60", "--instances", "2", "--real", vrs,
                               str(folder)], env={"AUVTRACK_FMU_ISOLATE": mode}, cwd="/",
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-3000:]
        outputs[mode] = proc.stdout
    assert outputs["worker"] == outputs["never"]
    assert outputs["worker"].count(" t=6") == 2


def test_an_unknown_isolation_is_one_clear_error(host, folders):
    proc = subprocess.run([str(host), str(folders["Target"])], cwd="/", capture_output=True,
                          env={"AUVTRACK_FMU_ISOLATE": "sometimes"}, text=True, timeout=60)
    assert proc.returncode == 2 and "fmi2Instantiate" in proc.stdout
    assert "AUVTRACK_FMU_ISOLATE is sometimes" in proc.stderr and "worker" in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("model", ["Vehicle", "EkfEstimator"])
def test_state_reset_and_two_instances_through_the_worker(build_dir, model):
    """auvtrack.check's probe: FMU state get/set and serialize/deserialize reproduce the
    steps, fmi2Reset too, two instances (two workers) each as one alone."""
    proc = subprocess.run([sys.executable, "-m", "auvtrack.check.fmu_probe",
                           str(build_dir / "fmus" / f"{model}.fmu"), "--steps", "20"],
                          capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env={**os.environ, "AUVTRACK_FMU_ISOLATE": "worker"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    checks = {item["check"]: item for item in map(json.loads, proc.stdout.splitlines())
              if "check" in item}
    assert {name: c["status"] for name, c in checks.items()} == {
        "simulation": "pass", "FMU state": "pass", "reset": "pass", "two instances": "pass",
        "logging off": "pass"}, checks
    assert "serialize/deserialize" in checks["FMU state"]["detail"]


# --- failures and lifetime ----------------------------------------------------------------------

# A Python host (the build's version, AUVTRACK_FMU_ISOLATE=worker) on one FMU; prints JSON.
HOST = r"""
import json, os, signal, sys, threading, time
from fmpy import extract, read_model_description
from auvtrack.check.fmu_instance import Instance
fmu, what, into = sys.argv[1:4]
md = read_model_description(fmu)
folder = extract(fmu, unzipdir=into)

def worker_pids():
    pids = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
            command = open(f"/proc/{pid}/cmdline", "rb").read()
        except OSError:
            continue
        if int(stat[1]) == os.getpid() and stat[0] != "Z" and b"auvtrack_fmu_worker" in command:
            pids.append(int(pid))
    return pids

def started(name):
    inst = Instance(folder, md, name)
    assert inst.initialize().status == 0
    return inst

if what == "thread":   # made on a thread that ends; stepped on the main thread
    box = []
    t = threading.Thread(target=lambda: box.append(started("on_thread")))
    t.start(); t.join()
    inst = box[0]
else:
    inst = started("main")
for k in range(5):
    assert inst.call("doStep", k * 0.1, 0.1).status == 0
[pid] = worker_pids()
out = {"worker": pid}
if what == "kill":
    os.kill(pid, signal.SIGKILL)
    time.sleep(0.2)
    start = time.monotonic()
    died = inst.call("doStep", 0.5, 0.1)
    out["seconds"] = time.monotonic() - start
    out["died"] = [died.status, died.messages]
    later = inst.call("doStep", 0.6, 0.1)
    out["later"] = [later.status, later.messages]
    inst.free()
    out["left"] = worker_pids()
elif what == "thread":
    for k in range(5, 10):
        assert inst.call("doStep", k * 0.1, 0.1).status == 0
    out["alive"] = True
print(json.dumps(out), flush=True)
if what == "sleep":
    time.sleep(600)
"""


def run_host(fmu: Path, what: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", HOST, str(fmu), what, unzip_folder()], capture_output=True,
                          text=True, cwd=ROOT, env={**os.environ, "AUVTRACK_FMU_ISOLATE":
                                                    "worker"}, **kwargs)


def gone(pid: int, within: float = 10.0) -> bool:
    """The process PID ended (or is a zombie) within WITHIN s."""
    end = time.monotonic() + within
    while time.monotonic() < end:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.05)
    return False


def test_a_worker_killed_mid_run_is_fmi2_fatal_naming_the_signal(build_dir):
    proc = run_host(build_dir / "fmus" / "Vehicle.fmu", "kill", timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.splitlines()[-1])
    status, [(level, text)] = out["died"]
    assert status == level == 4                                   # fmi2Fatal
    assert text.startswith(f"fmi2DoStep: the FMU's worker process (pid {out['worker']}) was "
                           "killed by signal 9 (Killed)"), text
    assert out["seconds"] < 5
    assert out["later"] == [4, [[4, "fmi2DoStep: the instance failed fatally before; only "
                                    "fmi2FreeInstance may be called"]]]
    assert out["left"] == []


def test_no_worker_outlives_a_host_that_exits_with_the_instance_alive(build_dir):
    proc = run_host(build_dir / "fmus" / "Target.fmu", "exit", timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert gone(json.loads(proc.stdout.splitlines()[-1])["worker"])


def test_no_worker_outlives_a_host_killed_with_sigkill(build_dir):
    host = subprocess.Popen([sys.executable, "-c", HOST, str(build_dir / "fmus" / "Target.fmu"),
                             "sleep", unzip_folder()], stdout=subprocess.PIPE, text=True, cwd=ROOT,
                            env={**os.environ, "AUVTRACK_FMU_ISOLATE": "worker"})
    try:
        pid = json.loads(host.stdout.readline())["worker"]
        assert not gone(pid, within=0.2)
        host.send_signal(signal.SIGKILL)
        host.wait(timeout=30)
        assert gone(pid)
    finally:
        host.kill()
        host.wait()


def test_an_instance_made_on_a_thread_that_ended_lives_on(build_dir):
    """PR_SET_PDEATHSIG fires when the spawning thread ends: not asked for then."""
    proc = run_host(build_dir / "fmus" / "Controller.fmu", "thread", timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout.splitlines()[-1])["alive"] is True


@pytest.mark.slow
def test_statuses_logging_and_foreign_pointers_through_the_worker(tmp_path, build_dir):
    """test_binary.py's tests of statuses, log messages (verbatim, as the host asked),
    foreign pointers, a wrong GUID and parallel threads, in a process where every instance
    runs in a worker: the same answers (on this test run's build)."""
    tests = ("slave_exception or log_text or foreign_pointers or python_host_on_parallel")
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           str(HERE / "test_binary.py"), "-k", tests,
                           "--basetemp", str(tmp_path / "t"), "--build-dir", str(build_dir)],
                          capture_output=True, text=True, timeout=900, cwd=ROOT,
                          env={**os.environ, "AUVTRACK_FMU_ISOLATE": "worker"})
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "4 passed" in proc.stdout, proc.stdout[-3000:]
