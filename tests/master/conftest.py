"""Fixtures for the master tests: the test FMUs, built once per session (pythonfmu, and
one compiled from C with the system compiler)."""
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import pytest
from pythonfmu.builder import FmuBuilder

import fmu_kit
from shared import once, shared_folder
from fmus.build import adopt

SLAVES = Path(__file__).parent / "slaves"
C_MODEL = Path(__file__).parent / "cfmu"
BUILD_OPTIONS = {"stepper": {"canGetAndSetFMUstate": True}}


def build_c_fmu(dest: Path) -> Path:
    """Compile tests/master/cfmu/mastertest_c.c and zip it with its modelDescription.xml."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    lib = dest / "mastertest_c.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", "-Wall", "-o", str(lib),
                    str(C_MODEL / "mastertest_c.c")], check=True)
    fmu = dest / "MasterTestC.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(C_MODEL / "modelDescription.xml", "modelDescription.xml")
        z.write(lib, "binaries/linux64/mastertest_c.so")
    return fmu


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """{"source"|"gain"|"integrator"|"probe"|"stepper"|"c": path to the built .fmu}, built
    once for the whole test run (all pytest-xdist workers)."""
    def make(dest: Path) -> dict[str, str]:
        built = {}
        for script in sorted(SLAVES.glob("mastertest_*.py")):
            kind = script.stem.removeprefix("mastertest_")
            built[kind] = adopt(Path(FmuBuilder.build_FMU(script, dest=dest,
                                                          **BUILD_OPTIONS.get(kind, {}))))
        built["c"] = build_c_fmu(dest)
        built["fatal"] = fmu_kit.build_ticker(dest, "fatal")  # fmi2Fatal in the step to 0.2 s
        return {kind: str(path) for kind, path in built.items()}
    made = once(shared_folder(tmp_path_factory, "master_fmus"), make)
    return {kind: Path(path) for kind, path in made.items()}


@pytest.fixture(autouse=True)
def private_tempdir(tmp_path, monkeypatch):
    """Each test gets its own temp folder, so leftover checks see only its own runs."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder
