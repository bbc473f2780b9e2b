"""The README's Install section: `pipx install` of the checkout (a platform wheel carrying
the FMU binary, built and installed into a fresh virtual environment) gives a command that
runs from an empty folder on a PATH with no C compiler; run, sweep, check and export each
exit 0 and write nothing outside the cache, ./results and the folders named. One install
for the module's tests (it takes most of their time)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from test_anywhere import CAMPAIGN, files_under

ROOT = Path(__file__).resolve().parents[2]
# pip's compiling of every installed module to bytecode (half of an install's time here)
# is left to Python, which compiles a module when it first imports it
NO_BYTECODE = ("--no-compile",)


def run(command, **kw) -> subprocess.CompletedProcess:
    proc = subprocess.run(command, capture_output=True, text=True, timeout=1200, **kw)
    assert proc.returncode == 0, (command, proc.stdout[-2000:], proc.stderr[-3000:])
    return proc


@pytest.fixture(scope="module")
def pipx_installed(tmp_path_factory) -> dict:
    """The README's `pipx install /path/to/auvtrack` (pipx builds the checkout's wheel and
    installs it into a fresh virtual environment of its own): {"venv", "bin", "cache",
    "wheel"}, the cache a per-user cache folder the module's tests share (the installed
    package builds its FMUs there once), the wheel the checkout's, built as pipx's pip
    builds it, beside the install (for a look at the file itself)."""
    base = tmp_path_factory.mktemp("pipx")
    wheel_build = subprocess.Popen([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                                    "-w", str(base / "dist"), str(ROOT)],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        env = dict(os.environ, PIPX_HOME=str(base / "home"), PIPX_BIN_DIR=str(base / "bin"))
        run([sys.executable, "-m", "pipx", "install", "--python", sys.executable,
             "--pip-args=" + " ".join(NO_BYTECODE), str(ROOT)], env=env)
    finally:
        out, err = wheel_build.communicate(timeout=1200)
    assert wheel_build.returncode == 0, err[-3000:]
    [wheel] = (base / "dist").glob("auvtrack-*.whl")
    (base / "cache").mkdir()
    return {"venv": base / "home" / "venvs" / "auvtrack", "bin": base / "bin",
            "cache": base / "cache", "wheel": wheel}


PREBUILT = {"fmi2_entry.so", "auvtrack_python.so", "auvtrack_fmu_worker", "digest",
            "VehicleME.so", "VehicleME.digest", "trace_host", "trace_host.digest"}


@pytest.mark.slow
def test_the_wheel_is_a_platform_wheel_with_the_binary(pipx_installed):
    wheel = pipx_installed["wheel"]
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    assert f"-{tag}-{tag}-linux_" in wheel.name
    with zipfile.ZipFile(wheel) as archive:
        carried = {Path(n).name for n in archive.namelist()
                   if n.startswith("fmus/native/prebuilt/")}
        names = set(archive.namelist())
    assert carried == PREBUILT
    # the master's C loops, compiled on first use (master.native)
    assert {"master/run/exchange.c", "master/workers/stepper.c", "master/fmi/exit_guard.c"} <= names
    site = run([str(pipx_installed["venv"] / "bin" / "python"), "-c",
                "import fmus, pathlib; print(pathlib.Path(fmus.__file__).parent)"],
               cwd=pipx_installed["venv"]).stdout
    prebuilt = Path(site.strip()) / "native" / "prebuilt"
    assert {p.name for p in prebuilt.iterdir()} == PREBUILT


@pytest.mark.slow
def test_installed_commands_run_from_an_empty_folder_without_a_compiler(pipx_installed, tmp_path):
    venv, cache = pipx_installed["venv"], pipx_installed["cache"]
    work, home, tmp = (tmp_path / n for n in ("work", "home", "tmp"))
    for folder in (work, home, tmp):
        folder.mkdir()
    assert not any(shutil.which(cc, path=str(venv / "bin")) for cc in ("cc", "gcc"))
    env = {"PATH": str(venv / "bin"), "HOME": str(home), "XDG_CACHE_HOME": str(cache),
           "TMPDIR": str(tmp), "LANG": "C.UTF-8"}

    def auvtrack(*args):
        return run([str(venv / "bin" / "auvtrack"), *args], cwd=work, env=env)

    auvtrack("run", "--stop-time", "60", "--no-progress")
    summary = json.loads((work / "results" / "summary.json").read_text())
    assert summary["all_passed"] is True
    (work / "tiny.toml").write_text(CAMPAIGN)
    auvtrack("sweep", "tiny.toml", "--workers", "1", "--no-progress", "--no-plots")
    assert len(pq.read_table(work / "results" / "sweep_tiny" / "runs.parquet")) == 4
    [built] = (p for p in (cache / "auvtrack").iterdir() if (p / ".stamp").is_file())
    auvtrack("check", str(built / "fmus" / "Vehicle.fmu"), "--role", "vehicle")
    auvtrack("export", "exported")
    assert (work / "exported" / "fmus" / "Target.fmu").is_file()

    written = files_under(work)
    assert all(p.split("/")[0] in ("results", "exported") for p in written - {"tiny.toml"}), \
        sorted(written)
    assert files_under(home) == set()
    assert files_under(tmp) == set(), sorted(files_under(tmp))
    built_by = run([str(venv / "bin" / "python"), "-c", "import fmus.build as b; "
                    "print(b._compiled()[0], b._compiled_me())"], env=env, cwd=work).stdout
    assert built_by.count("/native/prebuilt/") == 2   # the wheel's binaries, not compiled
    assert (built / "fmus" / "VehicleME.fmu").is_file()
    # beside our cache folder only matplotlib's own (its font list, in the user cache)
    assert set(os.listdir(cache)) <= {"auvtrack", "matplotlib"}


@pytest.mark.slow
def test_pipx_install_of_the_checkout_gives_a_working_command(pipx_installed, tmp_path):
    """The command on PIPX_BIN_DIR, run from an empty folder."""
    work = tmp_path / "work"
    work.mkdir()
    command = str(pipx_installed["bin"] / "auvtrack")
    env = {"PATH": str(pipx_installed["bin"]), "HOME": str(tmp_path / "home"),
           "XDG_CACHE_HOME": str(pipx_installed["cache"]), "LANG": "C.UTF-8"}
    version = run([command, "--version"], env=env, cwd=work)
    assert version.stdout.startswith("auvtrack ")
    run([command, "run", "--stop-time", "5", "--no-progress", "--no-report"], env=env, cwd=work)
    assert (work / "results" / "results.csv").is_file()
