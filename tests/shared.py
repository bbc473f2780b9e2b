"""What the workers of one test run share (pytest-xdist runs each worker as a session of
its own): a folder (``shared_folder``), a build made in it by one of them (``once``), and
fresh venvs of this machine's other Pythons (``other_pythons``, ``venv_with``); and
``unzip``, an FMU extracted where pytest cleans up (fmpy's own default, a new folder in
the system's temporary folder, is never removed)."""
from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

MINE = f"{sys.version_info.major}.{sys.version_info.minor}"


def shared_folder(tmp_path_factory, name: str) -> Path:
    """``name`` in the folder every worker of this test run shares (the base temporary
    folder, or its parent under pytest-xdist, which gives each worker one below it)."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    return base / name


UNZIP_ROOT: Path | None = None      # set by conftest: a folder in this worker's basetemp


def unzip_folder(prefix: str = "fmu.") -> str:
    """A new empty folder under ``UNZIP_ROOT`` (pytest removes old base temporary folders)."""
    return tempfile.mkdtemp(prefix=prefix, dir=UNZIP_ROOT)


def unzip(fmu) -> str:
    """The FMU extracted into a new folder of its own (``unzip_folder``); returns the
    folder, as ``fmpy.extract`` does."""
    import fmpy
    return fmpy.extract(str(fmu), unzipdir=unzip_folder(Path(fmu).stem + "."))


def once(folder: Path, make) -> dict:
    """``make(folder)`` (a JSON-able result) run by one process of the test run, the others
    waiting for it and reading its result (``folder/.made``, written last)."""
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / ".made"
    with open(folder.with_name(folder.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.is_file():
            done.write_text(json.dumps(make(folder)))
        return json.loads(done.read_text())


def other_pythons() -> dict[str, str]:
    """major.minor -> a Python of that version on this machine, other than the build's."""
    found = {}
    candidates = [shutil.which(f"python3.{m}") for m in range(8, 16)]
    candidates += sorted(str(p) for p in Path.home().glob(".pyenv/versions/3.*/bin/python3"))
    for exe in filter(None, candidates):
        out = subprocess.run([exe, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                             capture_output=True, text=True)
        version = out.stdout.strip()
        if out.returncode == 0 and version and version != MINE and version not in found \
                and tuple(map(int, version.split("."))) >= (3, 9):
            found[version] = exe
    return found


def venv_with(tmp_path_factory, python: str, version: str, packages: tuple[str, ...],
              imports: tuple[str, ...] = ()) -> dict:
    """A fresh venv of ``python`` (Python ``version``) with only ``packages`` installed,
    made once per test run for all workers: ``{"python": path}`` or ``{"error": line}``.
    The venv has no pip of its own (this Python's pip installs into it, ``pip --python``);
    its modules are not all compiled at install: ``imports`` are imported once with
    bytecode writing on, so that the tests' processes (``PYTHONDONTWRITEBYTECODE`` may be
    set) find the .pyc of what they import."""
    folder = shared_folder(tmp_path_factory, f"venv{version}-{'-'.join(packages)}")

    def make(dest: Path) -> dict:
        proc = subprocess.run([python, "-m", "venv", "--without-pip", str(dest / "venv")],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            return {"error": f"python{version} -m venv failed: {proc.stderr.strip()[-300:]}"}
        exe = str(dest / "venv" / "bin" / "python")
        proc = subprocess.run([sys.executable, "-m", "pip", "--python", exe, "install",
                               "--quiet", "--no-compile", *packages],
                              capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            return {"error": f"pip install {' '.join(packages)} failed under Python {version}: "
                             f"{proc.stderr.strip().splitlines()[-1:]}"}
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        subprocess.run([exe, "-c", "".join(f"import {m}\n" for m in imports)], env=env,
                       capture_output=True, check=True, timeout=300)
        return {"python": exe}
    return once(folder, make)


def linked_copy(source: Path, dest: Path, suffixes: tuple[str, ...] | None = None) -> Path:
    """A copy of the folder ``source`` whose files (those ending in ``suffixes``; all when
    None) are hard links where the file system allows, so that copying a built SSP folder
    does not write its 70 MB of FMUs again (hard links, not symbolic: an SSP's files must
    lie inside its folder). A linked file must not be written in place (it
    is the original): unlink it first, then write the new one."""
    def copy(src, dst):
        if suffixes is None or src.endswith(suffixes):
            try:
                return os.link(src, dst)
            except OSError:
                pass
        return shutil.copy2(src, dst)
    shutil.copytree(source, dest, copy_function=copy)
    return dest
