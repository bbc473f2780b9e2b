"""Session fixtures shared by the FMU and end-to-end tests: one real build per test run.

Under pytest-xdist (``make test`` runs the suite on every core) each worker is a session
of its own; the builds are made once for the whole run all the same, in a folder the
workers share (``shared_folder``), by the first worker that needs them while the others
wait (``auvtrack.build`` takes turns with a lock and skips an up-to-date build;
``shared.once`` does the same for the tests' own FMUs)."""
from __future__ import annotations

import fnmatch
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
import warnings

import pytest

from auvtrack.build import build
import shared
from shared import once, shared_folder


@pytest.fixture(autouse=True)
def default_ctrl_c():
    """Each test starts with Python's own SIGINT handling, which the processes it starts
    inherit (an ignored SIGINT would be inherited, and an FMU could not hand a Ctrl-C back
    to its host). Something in a pytest-xdist worker has left SIGINT ignored for the tests
    after it (not found yet): a test that leaves it changed is named in a warning."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    left = signal.getsignal(signal.SIGINT)
    if left is not signal.default_int_handler:
        warnings.warn(f"the test left SIGINT's handler as {left!r}")
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session", autouse=True)
def fmu_extractions(tmp_path_factory):
    """The FMUs the tests run are extracted into one folder of the test run's
    (``master.extracted``), shared by its workers and the processes they start, never
    into the user's cache; and the tests' own extractions (``shared.unzip``) into one
    of this worker's."""
    shared.UNZIP_ROOT = tmp_path_factory.mktemp("unzipped")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("AUVTRACK_FMU_CACHE", str(shared_folder(tmp_path_factory, "extracted")))
        yield


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory, pytestconfig):
    """A build folder holding the FMUs (self-contained), the paper SSP folder and
    paper.ssp: a new one for the test run, or with ``--quick`` the per-user build cache
    (``auvtrack build``'s default folder, rebuilt only when the sources changed)."""
    if pytestconfig.getoption("--quick"):
        return build().parent
    if pytestconfig.getoption("--build-dir"):     # a test that runs pytest again: its build
        return build(pytestconfig.getoption("--build-dir")).parent
    folder = shared_folder(tmp_path_factory, "build")
    build(folder)
    return folder


@pytest.fixture(scope="session")
def tool_coupled_dir(tmp_path_factory):
    """A build folder of tool-coupled FMUs (``auvtrack build --tool-coupled``)."""
    folder = shared_folder(tmp_path_factory, "build_tool_coupled")
    build(folder, tool_coupled=True)
    return folder


@pytest.fixture(scope="session")
def paper_ssp(build_dir):
    return build_dir / "paper.ssp"


def whole_lap(paper_ssp, tmp_path_factory, name: str, *options: str) -> tuple[Path, str]:
    """(output folder, stdout) of `auvtrack run paper.ssp --no-progress OPTIONS`, run once
    per test run (in the folder ``name`` the workers share)."""
    folder = shared_folder(tmp_path_factory, name)

    def make(dest: Path) -> dict:
        proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", str(paper_ssp),
                               "--out", str(dest / "out"), "--no-progress", *options],
                              capture_output=True, text=True)
        return {"returncode": proc.returncode, "stdout": proc.stdout, "stderr": proc.stderr}
    made = once(folder, make)
    assert made["returncode"] == 0, made["stderr"][-3000:]
    return folder / "out", made["stdout"]


@pytest.fixture(scope="session")
def paper_lap(paper_ssp, tmp_path_factory) -> tuple[Path, str]:
    """The whole default paper lap (1440 s at 0.1 s, seed 1, Jacobi) with its report, for
    the tests that check the claims or compare another tool's or variant's lap with it."""
    return whole_lap(paper_ssp, tmp_path_factory, "paper_lap")


@pytest.fixture(scope="session")
def paper_lap_gauss_seidel(paper_ssp, tmp_path_factory) -> tuple[Path, str]:
    """The same lap under Gauss-Seidel (``--algorithm gauss-seidel --no-report``)."""
    return whole_lap(paper_ssp, tmp_path_factory, "paper_lap_gauss_seidel",
                     "--algorithm", "gauss-seidel", "--no-report")


def pytest_addoption(parser):
    parser.addoption("--quick", action="store_true",
                     help="the developers' inner loop (make test-quick): leave out the tests "
                          "marked slow, and take the paper FMUs from the per-user build cache")
    parser.addoption("--build-dir", help="the build folder of the paper FMUs (built there if "
                     "it is not up to date; default: one new folder per test run)")
    parser.addoption("--timeline", metavar="FILE",
                     help="append one JSON line per test (worker, test, start, end; seconds "
                          "since the epoch) to FILE: where the workers waited")
    parser.addoption("--leak-check", action="store_true",
                     help="fail the run if it leaves anything in the temporary folder ($TMPDIR) "
                          "but pytest's own base folders (make test gives it a private one)")


# what third-party tools leave in the temporary folder after their own runs, each
# named with its tool; nothing of ours may be left there
THEIR_LEFTOVERS = {
    "dask-scratch-space": "Dask's worker scratch space (its default local_directory), kept "
                          "for later clusters",
}


def pytest_sessionstart(session):
    if session.config.getoption("--leak-check") and not os.environ.get("PYTEST_XDIST_WORKER"):
        session.config._tmp_before = set(os.listdir(tempfile.gettempdir()))


def pytest_sessionfinish(session, exitstatus):
    before = getattr(session.config, "_tmp_before", None)
    if before is None:
        return
    left = sorted(name for name in set(os.listdir(tempfile.gettempdir())) - before
                  if not name.startswith("pytest-of-")
                  and not any(fnmatch.fnmatch(name, p) for p in THEIR_LEFTOVERS))
    if left:
        report = session.config.pluginmanager.get_plugin("terminalreporter")
        report.ensure_newline()
        report.write_line(f"the tests left {len(left)} file(s) or folder(s) in {tempfile.gettempdir()}: "
                          + ", ".join(left[:20]) + (" ..." if len(left) > 20 else ""), red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_collection_modifyitems(config, items):
    group_by_module_fixtures(items)
    slow = {item for item in items if item.get_closest_marker("slow")}
    if not config.getoption("--quick"):
        # the long tests first (in their order), so that pytest-xdist's workers do not
        # end the run waiting for one that started last
        items[:] = [item for item in items if item in slow] + \
                   [item for item in items if item not in slow]
        return
    if slow:
        config.hook.pytest_deselected(items=[item for item in items if item in slow])
        items[:] = [item for item in items if item not in slow]


def group_by_module_fixtures(items) -> None:
    """Tests that share a module-scoped fixture (a run of the paper lap, the corpus's 39
    runs, an installed wheel) go to one pytest-xdist worker (``--dist loadgroup``), which
    makes the fixture once; the others go wherever a worker is free."""
    import pytest

    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        defs = info.name2fixturedefs.values() if info else ()
        if any(d[-1].scope == "module" for d in defs if d):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


_STARTED: dict[str, float] = {}
_TIMELINE: dict[str, str | None] = {}


def pytest_configure(config):
    # under pytest-xdist the workers write the timeline (the controller sees their tests too)
    controller = not hasattr(config, "workerinput") and bool(
        getattr(config.option, "numprocesses", None))
    _TIMELINE["path"] = None if controller else config.getoption("--timeline")


def pytest_runtest_logstart(nodeid, location):
    if _TIMELINE.get("path"):
        _STARTED[nodeid] = time.time()


def pytest_runtest_logfinish(nodeid, location):
    import json
    path = _TIMELINE.get("path")
    if path and nodeid in _STARTED:
        with open(path, "a") as f:
            f.write(json.dumps({"worker": os.environ.get("PYTEST_XDIST_WORKER", "main"),
                                "test": nodeid, "start": _STARTED.pop(nodeid),
                                "end": time.time()}) + "\n")
