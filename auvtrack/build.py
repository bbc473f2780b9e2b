"""Build the FMUs and the paper scenario's SSP archive into a build folder.

Layout of ``BUILD_DIR`` (by default the per-user cache folder, ``default_build_dir``)::

    fmus/<Name>.fmu          our FMUs (the five of the paper, EkfEstimator, and VehicleME: the
                             Vehicle as Model Exchange), for other tools; self-contained
                             unless built tool-coupled (docs/design.md, "Self-contained FMUs")
    runtime/                 the relocatable Python runtime the self-contained FMUs carry
                             (linked from ``<cache_root>/runtimes/``, reused across builds)
                             (the FMUs' C binaries from ``<cache_root>/binaries/``, compiled
                             once per machine)
    paper/                   the SSP as a folder: SystemStructure.ssd, .ssv, resources/*.fmu
    paper.ssp                the same as an SSP archive
    paper_ekf/, paper_ekf.ssp  the same with the EKF in the Estimator's place
    .stamp                   digest of the sources the build was made from
    .lock                    held while a process builds here

A build is skipped when the stamp matches the current sources and kind (``force``
rebuilds); the stamp of a self-contained build also covers the installed packages. Two
processes building into one folder take turns (an exclusive ``flock`` on ``.lock``); the
second then finds the build up to date. The stamp is written last, so a build that was
killed half way is redone.
"""
from __future__ import annotations

import fcntl
import os
import re
import shutil
import sys
import sysconfig
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path

import pythonfmu

import components
import fmus
from auvtrack import scenario
from auvtrack.errors import BuildError
from auvtrack.paths import SSP_SOURCES, cache_root
from auvtrack.ssd import fmu_models
from auvtrack.version import __version__
from fmus.build import files_digest
from fmus.compiler import run_tool

SOURCES = {"components": Path(components.__file__).resolve().parent,
           "fmus": Path(fmus.__file__).resolve().parent,
           **{f"ssp/{v}": SSP_SOURCES / v for v in scenario.VARIANTS}}


def source_digest(tool_coupled: bool = False) -> str:
    """SHA-256 over the build's inputs (sources, SSP files, pythonfmu version, the Python
    the FMUs are built for, the kind of FMU; for self-contained FMUs, which carry them, the
    installed distributions and their versions)."""
    files = [(f"{name}/{path.relative_to(folder).as_posix()}", path)
             for name, folder in SOURCES.items() for path in sorted(folder.rglob("*"))
             if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc"]
    salt = f"pythonfmu {pythonfmu.__version__}\n{sys.executable}\n"
    if tool_coupled:
        salt += "tool-coupled\n"
    else:
        salt += "self-contained\n" + _installed()
    return files_digest(files, salt)


def _installed() -> str:
    """The distributions installed for this Python: their dist-info folders' names
    (name-version), one a line."""
    folders = {sysconfig.get_paths()[key] for key in ("purelib", "platlib")}
    return "".join(sorted(f"{info.name}\n" for folder in folders
                          for info in Path(folder).glob("*.dist-info")))


def default_build_dir(tool_coupled: bool = False) -> Path:
    """The per-user cache folder of this version of the sources, this Python and this kind
    of FMU, ``<cache_root>/<version>-<digest>``; a build there is reused until one of them
    changes."""
    return cache_root() / f"{__version__}-{source_digest(tool_coupled)[:16]}"


def runtime_cache() -> Path:
    """Where the runtimes of self-contained builds are kept for later builds."""
    return cache_root() / "runtimes"


def binary_cache() -> Path:
    """Where the C binaries the FMUs carry are kept for later builds (a wheel has its own)."""
    return cache_root() / "binaries"


def ssp_path(build_dir: Path, variant: str = "paper") -> Path:
    return build_dir / f"{variant}.ssp"


def is_up_to_date(build_dir: Path, tool_coupled: bool = False) -> bool:
    stamp = build_dir / ".stamp"
    return (stamp.is_file() and stamp.read_text().strip() == source_digest(tool_coupled)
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


KIND_FILE = ".kind"   # "tool-coupled" or "self-contained": what the folder was built as


def holds_tool_coupled(build_dir: Path) -> bool:
    """Whether ``build_dir`` was last built with tool-coupled FMUs."""
    try:
        return (Path(build_dir) / KIND_FILE).read_text().strip() == "tool-coupled"
    except OSError:
        return False


def build(build_dir: Path | None = None, force: bool = False,
          tool_coupled: bool | None = None) -> Path:
    """Build (if needed) and return the path of the paper scenario's .ssp archive;
    ``build_dir`` defaults to ``default_build_dir(tool_coupled)``. Self-contained FMUs
    unless ``tool_coupled`` (small FMUs that run in this Python); None: the kind the
    folder was built as (``auvtrack build --tool-coupled --build-dir X``, then ``auvtrack
    run --build-dir X`` keeps X tool-coupled), self-contained for a new folder."""
    if tool_coupled is None:
        tool_coupled = build_dir is not None and holds_tool_coupled(build_dir)
    cached = build_dir is None
    build_dir = (Path(build_dir).resolve() if build_dir is not None
                 else default_build_dir(tool_coupled))
    if not force and is_up_to_date(build_dir, tool_coupled):
        if cached:
            _mark_used(build_dir)
        return ssp_path(build_dir)
    for variant in scenario.VARIANTS:
        if not (SSP_SOURCES / variant).is_dir():
            raise BuildError(f"no SSP sources at {SSP_SOURCES / variant} (the installation "
                             "is incomplete: reinstall auvtrack)")
    with _locked(build_dir):
        if not force and is_up_to_date(build_dir, tool_coupled):   # built meanwhile
            return ssp_path(build_dir)
        try:
            _build(build_dir, tool_coupled)
        except OSError as e:
            raise BuildError(f"cannot write the build folder {build_dir}: "
                             f"{e.strerror or e} ({e.filename or build_dir})") from None
    if cached:
        prune_cache(build_dir)
    return ssp_path(build_dir)


# the per-user cache keeps, besides the build in use, the builds used within a day and the
# KEEP_BUILDS used last (another version, another venv, other installed packages: each has
# its build, ~340 MB, and none was ever removed: 15 GB after a day of development)
KEEP_BUILDS = 2
KEEP_S = 86400.0
_BUILD_NAME = re.compile(r"^.+-[0-9a-f]{16}$")


def _mark_used(build_dir: Path) -> None:
    """A run's use of a cached build: its stamp's time (best effort: a read-only cache)."""
    try:
        os.utime(build_dir / ".stamp")
    except OSError:
        pass


def prune_cache(current: Path) -> list[Path]:
    """Remove the cached builds beside ``current`` (a folder of ``default_build_dir``) that
    were not used within ``KEEP_S`` and are not among the ``KEEP_BUILDS`` used last (one
    being built, its lock held, stays), then the runtimes no build links any more; called
    after a new build into the cache. Returns what was removed."""
    now, builds = time.time(), []
    for folder in current.parent.iterdir():
        if folder == current or not _BUILD_NAME.match(folder.name) or not folder.is_dir():
            continue
        try:
            stamp = folder / ".stamp"
            used = (stamp if stamp.is_file() else folder).stat().st_mtime
        except OSError:
            continue
        builds.append((used, folder))
    builds.sort(reverse=True)
    removed = []
    for used, folder in builds[KEEP_BUILDS:]:
        if now - used < KEEP_S:
            continue
        try:
            with open(folder / ".lock", "a") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                shutil.rmtree(folder, ignore_errors=True)
                removed.append(folder)
        except OSError:   # being built (BlockingIOError), or not ours to remove
            continue
    from fmus.runtime.cache import prune

    # a runtime's files are hard links in each build's runtime/ that uses it (a copy on
    # another file system: that build has its own, and a later build lays it out again)
    return removed + prune(runtime_cache(), lambda entry: _links((entry / "runtime.json")) <= 1)


def _links(path: Path) -> int:
    try:
        return path.stat().st_nlink
    except OSError:   # no runtime.json: not a whole runtime
        return 1


def _build(build_dir: Path, tool_coupled: bool) -> None:
    (build_dir / ".stamp").unlink(missing_ok=True)
    fmu_dir = build_dir / "fmus"
    shutil.rmtree(fmu_dir, ignore_errors=True)
    # a fresh process: pythonfmu imports the slave modules while building (see fmus/build.py);
    # it imports the same fmus and components as this one
    here = str(SOURCES["fmus"].parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (here, os.environ.get("PYTHONPATH")) if p))
    kind = (["--tool-coupled"] if tool_coupled else
            ["--runtime", str(build_dir / "runtime"), "--runtime-cache", str(runtime_cache())])
    proc = run_tool([sys.executable, "-m", "fmus.build", str(fmu_dir), *kind,
                     "--binary-cache", str(binary_cache())], env=env)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise BuildError(f"building the FMUs failed: {tail}")
    for variant in scenario.VARIANTS:
        _package(SSP_SOURCES / variant, fmu_dir, build_dir / variant, ssp_path(build_dir, variant))
    if tool_coupled:
        shutil.rmtree(build_dir / "runtime", ignore_errors=True)
    (build_dir / KIND_FILE).write_text("tool-coupled\n" if tool_coupled else "self-contained\n")
    (build_dir / ".stamp").write_text(source_digest(tool_coupled) + "\n")


def _package(source: Path, fmu_dir: Path, folder: Path, archive: Path) -> None:
    """The SSP folder (source's files + the FMUs its SSD names, in resources/) and its
    archive (the FMUs stored, the rest deflated)."""
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(source, folder, ignore=shutil.ignore_patterns("__pycache__", "*.py"))
    from fmus.runtime.layout import link_or_copy

    (folder / "resources").mkdir()
    for model in set(fmu_models(source.name).values()):   # linked: the same bytes
        link_or_copy(fmu_dir / f"{model}.fmu", folder / "resources" / f"{model}.fmu")
    partial = archive.with_suffix(".ssp.part")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(folder.rglob("*")):
                if path.is_file():   # an FMU is compressed already: stored as it is
                    zf.write(path, path.relative_to(folder).as_posix(),
                             zipfile.ZIP_STORED if path.suffix == ".fmu" else None)
        partial.replace(archive)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
