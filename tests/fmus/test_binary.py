"""Our FMI binary (fmus/native/) as other hosts meet it.

Hosts that exit normally: the C host (auvtrack/check/hosts/fmi2_host.c) with an empty environment
from any working folder, many instances of all six FMUs in one process, freed and closed or
left alive at exit, stepped on parallel threads; a Python host on parallel threads. The
FMU's Python missing or clashing with the host's: one clear fmi2Error from fmi2Instantiate.
Statuses: a slave's exception is fmi2Error (not fmi2Fatal), log text is passed as "%s",
messages reach the host as it asked, a pointer that is not ours is refused.
"""
from __future__ import annotations

import copy
import ctypes
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import fmu_kit
import pytest
from shared import unzip
from fmpy import read_model_description

from auvtrack.check import c_host
from auvtrack.check.fmu_probe import DISCARD, ERROR, OK, Instance, InstantiateError
from fmus.build import SLAVES
from fmus.python_config import FILE, parse, render

MODELS = list(SLAVES)


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    return c_host.compile_host(tmp_path_factory.mktemp("host"), flags=["-Werror"])


@pytest.fixture(scope="module")
def folders(build_dir) -> dict[str, Path]:
    """model -> its extracted FMU folder."""
    return {m: Path(unzip(build_dir / "fmus" / f"{m}.fmu")) for m in MODELS}


def run(host, fmu_dirs, *options, cwd="/", env=None) -> subprocess.CompletedProcess:
    return subprocess.run([str(host), *options, *map(str, fmu_dirs)], env=env or {}, cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def real_outputs(folder: Path) -> list[int]:
    md = read_model_description(str(folder))
    return [v.valueReference for v in md.modelVariables
            if v.causality == "output" and v.type == "Real"]


# --- hosts that exit normally --------------------------------------------------------------

@pytest.mark.parametrize("cwd", ["/", "/usr/share", "new"])
def test_all_six_two_instances_each_freed_closed_and_exit_from_any_folder(host, folders, cwd,
                                                                         tmp_path):
    where = str(tmp_path) if cwd == "new" else cwd
    proc = run(host, folders.values(), "--instances", "2", "--steps", "20", cwd=where)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.count(" t=2") == 12, proc.stdout


def test_exit_with_every_instance_alive(host, folders):
    proc = run(host, folders.values(), "--instances", "2", "--leave-alive")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.count(" t=1") == 12, proc.stdout


def test_all_six_stepped_on_parallel_threads(host, folders):
    proc = run(host, folders.values(), "--instances", "2", "--threads", "--steps", "50")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.count(" t=5") == 12, proc.stdout


@pytest.mark.parametrize("model", MODELS)
def test_parallel_threads_give_the_sequential_results(host, folders, model):
    vrs = ",".join(map(str, real_outputs(folders[model])))
    outputs = {}
    for mode in ((), ("--threads",)):
        proc = run(host, [folders[model]], "--instances", "3", "--steps", "30", "--real", vrs,
                   *mode)
        assert proc.returncode == 0, proc.stderr[-3000:]
        lines = [re.sub(r"^\S+_\d+ ", "", line) for line in proc.stdout.splitlines()]
        outputs[mode] = sorted(lines)
    assert outputs[()] == outputs[("--threads",)]
    assert len(set(outputs[()])) == len(outputs[()]) // 3   # the three instances agree


def test_python_host_on_parallel_threads(folders):
    """Two instances of one FMU stepped by two Python threads at once (each call takes the
    GIL inside our binary) give the results of one instance stepped alone."""
    folder = folders["Vehicle"]
    md = read_model_description(str(folder))
    outs = [v.name for v in md.modelVariables if v.causality == "output"]

    def stepped(name: str, results: dict) -> None:
        inst = Instance(str(folder), md, name)
        assert inst.initialize().status == OK
        assert inst.set("F", 900.0).status == OK
        for k in range(300):
            assert inst.call("doStep", k * 0.1, 0.1).status == OK
        results[name] = inst.get(outs)
        inst.free()

    results: dict = {}
    threads = [threading.Thread(target=stepped, args=(f"t{i}", results)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stepped("alone", results)
    assert results["t0"] == results["t1"] == results["alone"]


# --- the FMU's Python missing, or another Python in the host --------------------------------

def configuration(folder: Path, tmp_path: Path, **keys) -> Path:
    """A file for AUVTRACK_FMU_PYTHON: the FMU's own configuration with ``keys`` changed."""
    config = parse((folder / "resources" / FILE).read_text())
    config.update(keys)
    path = tmp_path / "other.cfg"
    path.write_text(render(config))
    return path


def instantiate_error(host, folder, cfg: Path) -> str:
    proc = run(host, [folder], env={"AUVTRACK_FMU_PYTHON": str(cfg)})
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "FAIL" in proc.stdout and "fmi2Instantiate" in proc.stdout, proc.stdout
    return proc.stderr


def test_missing_libpython_is_one_clear_error(host, folders, tmp_path):
    cfg = configuration(folders["Target"], tmp_path, libpython="/nowhere/libpython3.so")
    err = instantiate_error(host, folders["Target"], cfg)
    assert "status 3" in err and "cannot load Python" in err and "/nowhere/libpython3.so" in err
    assert "AUVTRACK_FMU_PYTHON" in err and "python -m fmus.python_config" in err


def test_missing_standard_library_is_one_clear_error(host, folders, tmp_path):
    cfg = configuration(folders["Target"], tmp_path, path=["/nowhere/lib/python3"])
    err = instantiate_error(host, folders["Target"], cfg)
    assert "the standard library of Python" in err and "/nowhere/lib/python3" in err


def test_missing_packages_name_the_module(host, folders, tmp_path):
    empty = tmp_path / "site-packages"
    empty.mkdir()
    cfg = configuration(folders["Estimator"], tmp_path, site=[str(empty)])
    err = instantiate_error(host, folders["Estimator"], cfg)
    assert "cannot import the FMU's module" in err
    assert re.search(r"No module named '(numpy|filterpy|scipy)'", err), err


def test_a_configuration_of_another_python_version_is_refused(host, folders, tmp_path):
    cfg = configuration(folders["Target"], tmp_path, version="3.99")
    err = instantiate_error(host, folders["Target"], cfg)
    assert "describes Python 3.99" in err and "compiled for Python 3." in err


def other_python() -> str | None:
    """A Python of another major.minor on this machine, if any."""
    mine = f"{sys.version_info.major}.{sys.version_info.minor}"
    candidates = [shutil.which(f"python3.{m}") for m in range(8, 16)]
    candidates += [str(p) for p in Path.home().glob(".pyenv/versions/3.*/bin/python3")]
    for exe in filter(None, candidates):
        out = subprocess.run([exe, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                             capture_output=True, text=True)
        version = out.stdout.strip()
        if out.returncode == 0 and version and version != mine \
                and tuple(map(int, version.split("."))) >= (3, 8):
            return exe
    return None


# a bare ctypes host; on Linux (x86-64, AArch64) the first variadic argument of the logger,
# the text behind the "%s" format, arrives like a sixth argument
INSTANTIATE_IN_ANOTHER_PYTHON = r"""
import ctypes, sys
lib = ctypes.CDLL(sys.argv[1])
messages = []
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                          ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p)
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("finished", ctypes.c_void_p), ("env", ctypes.c_void_p)]
def log(env, name, status, category, message, text):
    messages.append([status, message.decode(), text.decode()])
callbacks = Callbacks(LOGGER(log), None, None, None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
c = lib.fmi2Instantiate(b"x", 1, sys.argv[2].encode(), sys.argv[3].encode(),
                        ctypes.byref(callbacks), 0, 0)
print("NULL" if c is None else "INSTANCE")
print(repr(messages))
"""


def instantiate_in_other_python(exe, folder: Path, env=None, uri=None) -> tuple[str, list]:
    md = read_model_description(str(folder))
    binary = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    proc = subprocess.run([exe, "-c", INSTANTIATE_IN_ANOTHER_PYTHON, str(binary), md.guid,
                           uri or (folder / "resources").as_uri()], capture_output=True,
                          text=True, timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr
    answer, messages = proc.stdout.splitlines()
    return answer, eval(messages)


def test_the_resource_uri_scheme_and_host_in_any_case(folders):
    """RFC 3986 3.1 and 3.2.2: a URI's scheme and host are case-insensitive, so
    FILE://LOCALHOST/... names the same folder as file://localhost/... (was refused)."""
    resources = (folders["Target"] / "resources").as_uri()
    assert resources.startswith("file:///")
    uri = "FILE://LOCALHOST" + resources[len("file://"):]
    assert instantiate_in_other_python(sys.executable, folders["Target"], uri=uri) == (
        "INSTANCE", [])


def test_a_host_running_another_python_runs_the_fmu_in_a_worker(folders):
    """Another Python in the host: the instance runs in a worker process (test_worker.py
    has the numbers), without a message."""
    exe = other_python()
    if exe is None:
        pytest.skip("no Python of another version on this machine")
    assert instantiate_in_other_python(exe, folders["Estimator"]) == ("INSTANCE", [])


def test_a_host_running_another_python_gets_one_clear_error_without_the_worker(folders):
    exe = other_python()
    if exe is None:
        pytest.skip("no Python of another version on this machine")
    answer, messages = instantiate_in_other_python(exe, folders["Estimator"],
                                                   env={"AUVTRACK_FMU_ISOLATE": "never"})
    assert answer == "NULL"
    [(status, fmt, text)] = messages  # one message
    theirs = subprocess.run([exe, "-c", "import sys; print(sys.version.split()[0])"],
                            capture_output=True, text=True).stdout.strip()
    mine = f"{sys.version_info.major}.{sys.version_info.minor}"
    assert (status, fmt) == (ERROR, "%s")
    assert f"already runs Python {theirs}" in text and f"compiled for Python {mine}" in text
    assert "AUVTRACK_FMU_ISOLATE is never" in text


# --- statuses, logging, foreign pointers ----------------------------------------------------

TALKER = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Status


class Talker(Fmi2Slave):
    """Logs an info message every step; raises in do_step from t >= 0.2 when fail is set."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.fail = 0.0
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("fail", causality=Fmi2Causality.input))

    def do_step(self, current_time, step_size):
        self.log("100%s done %n at %d", Fmi2Status.ok)
        if self.fail and current_time >= 0.2 - 1e-9:
            raise ValueError("the talker fails on purpose")
        self.x = current_time + step_size
        return True
'''


@pytest.fixture(scope="module")
def talker(tmp_path_factory):
    fmu = fmu_kit.build_pythonfmu(TALKER, "talker.py", tmp_path_factory.mktemp("talker"))
    return read_model_description(str(fmu)), unzip(fmu)


def test_a_slave_exception_is_an_error_naming_it_and_the_instance_lives_on(talker):
    md, folder = talker
    inst = Instance(folder, md, "talk")
    assert inst.initialize().status == OK
    assert inst.set("fail", 1.0).status == OK
    assert inst.call("doStep", 0.0, 0.1).status == OK
    assert inst.call("doStep", 0.1, 0.1).status == OK
    failed = inst.call("doStep", 0.2, 0.1)
    assert failed.status == ERROR                       # refused, not fatal
    [(status, text)] = [m for m in failed.messages if m[0] == ERROR]
    assert text.startswith("fmi2DoStep: ValueError: the talker fails on purpose (")
    assert "talker.py, line" in text
    assert inst.get(["x"])["x"] == pytest.approx(0.2)  # still answers
    assert inst.set("fail", 0.0).status == OK
    assert inst.call("doStep", 0.2, 0.1).status == OK
    inst.free()


def test_log_text_is_passed_verbatim_and_only_as_the_host_asked(talker):
    md, folder = talker
    quiet = Instance(folder, md, "quiet", logging_on=False)
    quiet.initialize()
    assert quiet.call("doStep", 0.0, 0.1).messages == []
    chatty = Instance(folder, md, "chatty", logging_on=True)
    chatty.initialize()
    assert chatty.call("doStep", 0.0, 0.1).messages == [(OK, "100%s done %n at %d")]
    assert chatty.call("setDebugLogging", True, ["logStatusError"]).status == OK
    assert chatty.call("doStep", 0.1, 0.1).messages == []
    assert chatty.call("setDebugLogging", True, ["logAll"]).status == OK
    assert len(chatty.call("doStep", 0.2, 0.1).messages) == 1
    for inst in (quiet, chatty):
        inst.free()


def test_foreign_pointers_and_a_wrong_guid_are_refused(talker):
    md, folder = talker
    inst = Instance(folder, md, "strict")
    inst.initialize()
    c, junk = inst.fmu.component, ctypes.cast(ctypes.create_string_buffer(64), ctypes.c_void_p)
    refused = inst.call("fmi2SetFMUstate", c, junk)
    assert (refused.status, refused.messages) == (
        ERROR, [(ERROR, "fmi2SetFMUstate: not an FMU state of this FMU")])
    assert inst.call("fmi2DoStep", junk, 0.0, 0.1, 1).status == ERROR
    assert inst.call("fmi2CancelStep", c).status == ERROR
    assert inst.call("fmi2GetStatus", c, 0, ctypes.byref(ctypes.c_int())).status == DISCARD
    inst.free()
    wrong = copy.copy(md)
    wrong.guid = "{not-this-one}"
    with pytest.raises(InstantiateError, match=r"GUID \{not-this-one\} is not this FMU's"):
        Instance(folder, wrong, "wrong-guid")
