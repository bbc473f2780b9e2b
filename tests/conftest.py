"""Session fixtures shared by the FMU and end-to-end tests: one real build per test run.

Under pytest-xdist (``make test`` runs the suite on every core) each worker is a session
of its own; the builds are made once for the whole run all the same, in a folder the
workers share (``shared_folder``), by the first worker that needs them while the others
wait (``auvtrack.build`` takes turns with a lock and skips an up-to-date build;
``shared.once`` does the same for the tests' own FMUs)."""
from __future__ import annotations

import pytest

from auvtrack.build import build
from shared import shared_folder


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory):
    """A build folder holding the FMUs (self-contained), the paper SSP folder and paper.ssp."""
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


def pytest_addoption(parser):
    parser.addoption("--quick", action="store_true",
                     help="the developers' inner loop (make test-quick): leave out the tests "
                          "marked slow and those that need the paper scenario's FMUs built "
                          "(the build_dir fixture)")


def pytest_collection_modifyitems(config, items):
    if not config.getoption("--quick"):
        return
    slow = {item for item in items
            if item.get_closest_marker("slow") or "build_dir" in item.fixturenames
            or "tool_coupled_dir" in item.fixturenames}
    if slow:
        config.hook.pytest_deselected(items=[item for item in items if item in slow])
        items[:] = [item for item in items if item not in slow]
