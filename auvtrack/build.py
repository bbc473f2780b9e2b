"""Build the FMUs and the paper scenario's SSP archive into a build folder.

Layout of ``BUILD_DIR`` (by default the per-user cache folder, ``default_build_dir``)::

    fmus/<Name>.fmu          our FMUs (the five of the paper, EkfEstimator, and VehicleME: the
                             Vehicle as Model Exchange), for other tools
    paper/                   the SSP as a folder: SystemStructure.ssd, .ssv, resources/*.fmu
    paper.ssp                the same as an SSP archive
    paper_ekf/, paper_ekf.ssp  the same with the EKF in the Estimator's place
    .stamp                   digest of the sources the build was made from
    .lock                    held while a process builds here

A build is skipped when the stamp matches the current sources (``force`` rebuilds). Two
processes building into one folder take turns (an exclusive ``flock`` on ``.lock``); the
second then finds the build up to date. The stamp is written last, so a build that was
killed half way is redone.
"""
from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import sys
import zipfile
from contextlib import contextmanager
from pathlib import Path

import pythonfmu

import components
import fmus
from auvtrack import scenario
from auvtrack.paths import SSP_SOURCES, cache_root
from auvtrack.ssd import fmu_models
from auvtrack.version import __version__
from fmus.build import files_digest

SOURCES = {"components": Path(components.__file__).resolve().parent,
           "fmus": Path(fmus.__file__).resolve().parent,
           **{f"ssp/{v}": SSP_SOURCES / v for v in scenario.VARIANTS}}


class BuildError(Exception):
    """The FMU or SSP build failed; the message says why."""


def source_digest() -> str:
    """SHA-256 over the build's inputs (sources, SSP files, pythonfmu version, and the
    Python the FMUs are built for)."""
    files = [(f"{name}/{path.relative_to(folder).as_posix()}", path)
             for name, folder in SOURCES.items() for path in sorted(folder.rglob("*"))
             if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc"]
    return files_digest(files, f"pythonfmu {pythonfmu.__version__}\n{sys.executable}\n")


def default_build_dir() -> Path:
    """The per-user cache folder of this version of the sources and this Python,
    ``<cache_root>/<version>-<digest>``; a build there is reused until the sources or the
    Python change."""
    return cache_root() / f"{__version__}-{source_digest()[:16]}"


def ssp_path(build_dir: Path, variant: str = "paper") -> Path:
    return build_dir / f"{variant}.ssp"


def is_up_to_date(build_dir: Path) -> bool:
    stamp = build_dir / ".stamp"
    return (stamp.is_file() and stamp.read_text().strip() == source_digest()
            and all(ssp_path(build_dir, v).is_file() for v in scenario.VARIANTS))


@contextmanager
def _locked(build_dir: Path):
    """Hold ``build_dir/.lock`` (created with the folder), one process at a time."""
    try:
        build_dir.mkdir(parents=True, exist_ok=True)
        lock = open(build_dir / ".lock", "a")
    except OSError as e:
        raise BuildError(f"cannot write the build folder {build_dir}: {e.strerror or e} "
                         "(choose another with --build-dir)") from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def build(build_dir: Path | None = None, force: bool = False) -> Path:
    """Build (if needed) and return the path of the paper scenario's .ssp archive;
    ``build_dir`` defaults to ``default_build_dir()``."""
    build_dir = Path(build_dir).resolve() if build_dir is not None else default_build_dir()
    if not force and is_up_to_date(build_dir):
        return ssp_path(build_dir)
    for variant in scenario.VARIANTS:
        if not (SSP_SOURCES / variant).is_dir():
            raise BuildError(f"no SSP sources at {SSP_SOURCES / variant} (the installation "
                             "is incomplete: reinstall auvtrack)")
    with _locked(build_dir):
        if not force and is_up_to_date(build_dir):   # built by another process meanwhile
            return ssp_path(build_dir)
        try:
            _build(build_dir)
        except OSError as e:
            raise BuildError(f"cannot write the build folder {build_dir}: "
                             f"{e.strerror or e} ({e.filename or build_dir})") from None
    return ssp_path(build_dir)


def _build(build_dir: Path) -> None:
    (build_dir / ".stamp").unlink(missing_ok=True)
    fmu_dir = build_dir / "fmus"
    shutil.rmtree(fmu_dir, ignore_errors=True)
    # a fresh process: pythonfmu imports the slave modules while building (see fmus/build.py);
    # it imports the same fmus and components as this one
    here = str(SOURCES["fmus"].parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (here, os.environ.get("PYTHONPATH")) if p))
    proc = subprocess.run([sys.executable, "-m", "fmus.build", str(fmu_dir)],
                          capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise BuildError(f"building the FMUs failed: {tail}")
    for variant in scenario.VARIANTS:
        _package(SSP_SOURCES / variant, fmu_dir, build_dir / variant, ssp_path(build_dir, variant))
    (build_dir / ".stamp").write_text(source_digest() + "\n")


def _package(source: Path, fmu_dir: Path, folder: Path, archive: Path) -> None:
    """The SSP folder (source's files + the FMUs its SSD names, in resources/) and its
    archive."""
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(source, folder, ignore=shutil.ignore_patterns("__pycache__", "*.py"))
    (folder / "resources").mkdir()
    for model in set(fmu_models(source.name).values()):
        shutil.copy2(fmu_dir / f"{model}.fmu", folder / "resources" / f"{model}.fmu")
    partial = archive.with_suffix(".ssp.part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(folder).as_posix())
    partial.replace(archive)
