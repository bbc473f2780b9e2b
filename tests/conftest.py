"""Session fixtures shared by the FMU and end-to-end tests: one real build per test run."""
from __future__ import annotations

import pytest

from auvtrack.build import build


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory):
    """A build folder holding the five FMUs, the paper SSP folder and paper.ssp."""
    folder = tmp_path_factory.mktemp("build")
    build(folder)
    return folder


@pytest.fixture(scope="session")
def paper_ssp(build_dir):
    return build_dir / "paper.ssp"


_exit_status = 0


def pytest_sessionfinish(session, exitstatus):
    global _exit_status
    _exit_status = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """End the test process without the C exit handlers: tests load pythonfmu FMUs
    in-process, and pythonfmu 0.7.0's unload-time finalizer reads freed memory, which
    can abort the process after every test has passed (docs/known-issues.md)."""
    import os
    import sys
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_exit_status)
