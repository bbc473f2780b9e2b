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

