"""Build the FMUs and the paper scenario's SSP archive into a build folder.

Layout of ``BUILD_DIR``::

    fmus/<Name>.fmu          our FMUs (the five of the paper and EkfEstimator), for other tools
    paper/                   the SSP as a folder: SystemStructure.ssd, .ssv, resources/*.fmu
    paper.ssp                the same as an SSP archive
    paper_ekf/, paper_ekf.ssp  the same with the EKF in the Estimator's place
    .stamp                   digest of the sources the build was made from

A build is skipped when the stamp matches the current sources (``force`` rebuilds).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pythonfmu

from auvtrack import scenario
from auvtrack.ssd import fmu_models
from fmus.build import files_digest

ROOT = Path(__file__).resolve().parent.parent
SSP_ROOT = ROOT / "ssp"
SOURCES = (ROOT / "components", ROOT / "fmus", *(SSP_ROOT / v for v in scenario.VARIANTS))


class BuildError(Exception):
    """The FMU or SSP build failed; the message says why."""


def source_digest() -> str:
    """SHA-256 over the build's inputs (sources, SSP files, pythonfmu version, and the
    Python the FMUs are linked to)."""
    files = [(str(path.relative_to(ROOT)), path)
             for folder in SOURCES for path in sorted(folder.rglob("*"))
             if path.is_file() and "__pycache__" not in path.parts]
    return files_digest(files, f"pythonfmu {pythonfmu.__version__}\n{sys.executable}\n")


def ssp_path(build_dir: Path, variant: str = "paper") -> Path:
    return build_dir / f"{variant}.ssp"


def is_up_to_date(build_dir: Path) -> bool:
    stamp = build_dir / ".stamp"
    return (stamp.is_file() and stamp.read_text().strip() == source_digest()
            and all(ssp_path(build_dir, v).is_file() for v in scenario.VARIANTS))


def build(build_dir: Path, force: bool = False) -> Path:
    """Build (if needed) and return the path of the paper scenario's .ssp archive."""
    build_dir = Path(build_dir)
    if not force and is_up_to_date(build_dir):
        return ssp_path(build_dir)
    for variant in scenario.VARIANTS:
        if not (SSP_ROOT / variant).is_dir():
            raise BuildError(f"no SSP sources at {SSP_ROOT / variant} (run from a source "
                             "checkout)")
    (build_dir / ".stamp").unlink(missing_ok=True)
    fmu_dir = build_dir / "fmus"
    shutil.rmtree(fmu_dir, ignore_errors=True)
    # a fresh process: pythonfmu imports the slave modules while building (see fmus/build.py)
    proc = subprocess.run([sys.executable, "-m", "fmus.build", str(fmu_dir)],
                          cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise BuildError(f"building the FMUs failed: {tail}")
    for variant in scenario.VARIANTS:
        _package(SSP_ROOT / variant, fmu_dir, build_dir / variant, ssp_path(build_dir, variant))
    (build_dir / ".stamp").write_text(source_digest() + "\n")
    return ssp_path(build_dir)


def _package(source: Path, fmu_dir: Path, folder: Path, archive: Path) -> None:
    """The SSP folder (source's files + the FMUs its SSD names, in resources/) and its
    archive."""
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(source, folder)
    (folder / "resources").mkdir()
    for model in set(fmu_models(source.name).values()):
        shutil.copy2(fmu_dir / f"{model}.fmu", folder / "resources" / f"{model}.fmu")
    partial = archive.with_suffix(".ssp.part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(folder).as_posix())
    partial.replace(archive)
