"""Fixtures for the master tests: the test FMUs, built once per session with pythonfmu."""
import tempfile
from pathlib import Path

import pytest
from pythonfmu.builder import FmuBuilder

SLAVES = Path(__file__).parent / "slaves"


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """{"source"|"gain"|"integrator"|"probe": path to the built .fmu}."""
    dest = tmp_path_factory.mktemp("master_fmus")
    return {script.stem.removeprefix("mastertest_"): Path(FmuBuilder.build_FMU(script, dest=dest))
            for script in sorted(SLAVES.glob("mastertest_*.py"))}


@pytest.fixture(autouse=True)
def private_tempdir(tmp_path, monkeypatch):
    """Each test gets its own temp folder, so leftover checks see only its own runs."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder
