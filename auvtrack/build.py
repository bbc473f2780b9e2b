"""Build the FMUs and the paper scenario's SSP archive into a build folder.

Layout of ``BUILD_DIR``::

    fmus/<Name>.fmu          the five FMUs, for use in other tools
    paper/                   the SSP as a folder: SystemStructure.ssd, .ssv, resources/*.fmu
    paper.ssp                the same as an SSP archive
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

from fmus.build import SLAVES, files_digest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = (ROOT / "components", ROOT / "fmus", ROOT / "ssp" / "paper")
SSP_SOURCE = ROOT / "ssp" / "paper"


class BuildError(Exception):
    """The FMU or SSP build failed; the message says why."""


def source_digest() -> str:
    """SHA-256 over the build's inputs (sources, SSP files, pythonfmu version, and the
    Python the FMUs are linked to)."""
    files = [(str(path.relative_to(ROOT)), path)
             for folder in SOURCES for path in sorted(folder.rglob("*"))
             if path.is_file() and "__pycache__" not in path.parts]
    return files_digest(files, f"pythonfmu {pythonfmu.__version__}\n{sys.executable}\n")


def ssp_path(build_dir: Path) -> Path:
    return build_dir / "paper.ssp"


def is_up_to_date(build_dir: Path) -> bool:
    stamp = build_dir / ".stamp"
    return (stamp.is_file() and stamp.read_text().strip() == source_digest()
            and ssp_path(build_dir).is_file())


def build(build_dir: Path, force: bool = False) -> Path:
    """Build (if needed) and return the path of the paper scenario's .ssp archive."""
    build_dir = Path(build_dir)
    if not force and is_up_to_date(build_dir):
        return ssp_path(build_dir)
    if not SSP_SOURCE.is_dir():
        raise BuildError(f"no SSP sources at {SSP_SOURCE} (run from a source checkout)")
    (build_dir / ".stamp").unlink(missing_ok=True)
    fmu_dir = build_dir / "fmus"
    shutil.rmtree(fmu_dir, ignore_errors=True)
    # a fresh process: pythonfmu imports the slave modules while building (see fmus/build.py)
    proc = subprocess.run([sys.executable, "-m", "fmus.build", str(fmu_dir)],
                          cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise BuildError(f"building the FMUs failed: {tail}")
    folder = build_dir / "paper"
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(SSP_SOURCE, folder)
    (folder / "resources").mkdir()
    for model in SLAVES:
        shutil.copy2(fmu_dir / f"{model}.fmu", folder / "resources" / f"{model}.fmu")
    archive = ssp_path(build_dir)
    partial = archive.with_suffix(".ssp.part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(folder).as_posix())
    partial.replace(archive)
    (build_dir / ".stamp").write_text(source_digest() + "\n")
    return archive
