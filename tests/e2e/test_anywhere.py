"""Every command run from a folder that is not the checkout, with paths relative to it: the
build in the per-user cache by default (``XDG_CACHE_HOME`` here), results in ``./results``
or the folder named, nothing else written into the working folder; one-line errors for a
cache or an output folder that cannot be written."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

ROOT = Path(__file__).resolve().parents[2]

CAMPAIGN = """\
[campaign]
name = "tiny"
ssp = "paper"
stop_time = 5.0
step = 0.1
metrics = ["distance_min"]

[grid]
"Sonar.sigma_bearing" = [0.01, 0.02]

[seeds]
variables = ["Sonar.seed"]
range = [1, 2]
"""


def files_under(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def place(tmp_path_factory, build_dir):
    """A working folder away from the checkout, and a private cache and home. The private
    cache starts with the runtime that the test run's own build used (from the per-user
    runtime cache, hard links where they can be) and the compiled C binaries: laying out
    and compiling them again is 20-25 s that nothing here tests."""
    import shutil

    from auvtrack.build import binary_cache, runtime_cache

    def link(source, dest):
        try:
            os.link(source, dest)
        except OSError:
            shutil.copy2(source, dest)
    base = tmp_path_factory.mktemp("elsewhere")
    for name in ("work", "cache", "home"):
        (base / name).mkdir()
    used = build_dir / "runtime" / "MANIFEST"
    for entry in runtime_cache().glob("*") if used.is_file() else ():
        manifest = entry / "MANIFEST"
        if manifest.is_file() and manifest.samefile(used):
            shutil.copytree(entry, base / "cache" / "auvtrack" / "runtimes" / entry.name,
                            copy_function=link, symlinks=True)
    if binary_cache().is_dir():
        shutil.copytree(binary_cache(), base / "cache" / "auvtrack" / "binaries",
                        copy_function=link, symlinks=True)
    return base


def auvtrack(place: Path, *args, env: dict | None = None) -> subprocess.CompletedProcess:
    environment = dict(os.environ, XDG_CACHE_HOME=str(place / "cache"),
                       HOME=str(place / "home"), MPLCONFIGDIR=str(place / "cache" / "mpl"))
    environment.update(env or {})
    return subprocess.run([sys.executable, "-m", "auvtrack", *args], cwd=place / "work",
                          env=environment, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def built(place):
    """`auvtrack build` with no --build-dir: the cache folder it printed (having written
    nothing into the working folder)."""
    before = files_under(place / "work")
    proc = auvtrack(place, "build")
    assert proc.returncode == 0, proc.stderr
    assert files_under(place / "work") == before
    line = proc.stdout.strip().splitlines()[-1]
    assert line.startswith("built ") and line.endswith("/fmus/*.fmu"), line
    ssp = Path(line.split()[1])
    assert ssp.is_file() and ssp.parent.parent == place / "cache" / "auvtrack", ssp
    return ssp.parent


def test_the_default_build_goes_to_the_cache_and_nowhere_else(place, built):
    assert {p.name for p in built.iterdir()} >= {"fmus", "paper", "paper.ssp", "paper_ekf.ssp"}
    before = files_under(place / "work")          # (other tests here write into it)
    again = auvtrack(place, "build")                # up to date: the same folder, no rebuild
    assert again.returncode == 0 and str(built) in again.stdout
    assert files_under(place / "work") == before


def test_run_writes_results_relative_to_the_working_folder(place, built):
    proc = auvtrack(place, "run", "--stop-time", "20", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "-> results/results.csv" in proc.stdout
    out = place / "work" / "results"
    assert {"results.csv", "run.json", "summary.json", "report.html",
            "fig4_trajectory.png"} <= {p.name for p in out.iterdir()}


def test_relative_build_dir_ssp_out_report_and_plot(place, built):
    for args in (("build", "--build-dir", "b"),
                 ("run", "b/paper.ssp", "--stop-time", "10", "--out", "runs/a", "--no-progress",
                  "--no-report"),
                 ("report", "runs/a"),
                 ("plot", "runs/a", "Vehicle.x", "-o", "runs/x.png")):
        proc = auvtrack(place, *args)
        assert proc.returncode == 0, (args, proc.stderr)
    work = place / "work"
    assert (work / "b" / "fmus" / "Target.fmu").is_file()
    assert {"results.csv", "report.html", "fig9_distance.png"} <= {
        p.name for p in (work / "runs" / "a").iterdir()}
    assert (work / "runs" / "x.png").is_file()


@pytest.mark.slow
def test_sweep_check_and_export_with_relative_paths(place, built):
    work = place / "work"
    (work / "tiny.toml").write_text(CAMPAIGN)
    sweep = auvtrack(place, "sweep", "tiny.toml", "--workers", "1", "--out", "sw",
                     "--no-progress", "--no-plots")
    assert sweep.returncode == 0, sweep.stderr
    assert len(pq.read_table(work / "sw" / "runs.parquet")) == 4
    check = auvtrack(place, "check", str(Path(os.path.relpath(built, work)) / "fmus" /
                                         "Target.fmu"), "--role", "target")
    assert check.returncode == 0, check.stdout + check.stderr
    export = auvtrack(place, "export", "ex")
    assert export.returncode == 0, export.stderr
    assert (work / "ex" / "fmus" / "Estimator.fmu").is_file()
    assert (work / "ex" / "paper.ssp").is_file()


def test_module_entry_point_and_version(place):
    proc = auvtrack(place, "--version")
    assert proc.returncode == 0
    for package in ("auvtrack", "fmpy", "pythonfmu", "numpy", "filterpy"):
        assert package in proc.stdout


def one_line_error(proc) -> str:
    assert proc.returncode == 1, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auvtrack: error: "), proc.stderr
    return lines[0]


def test_an_unwritable_cache_is_one_clear_error(place):
    blocker = place / "not-a-folder"
    blocker.write_text("a file where the cache should be")
    line = one_line_error(auvtrack(place, "build", env={"XDG_CACHE_HOME": str(blocker)}))
    assert "cannot write the build folder" in line and str(blocker) in line
    assert "--build-dir" in line


def test_an_unwritable_output_folder_is_one_clear_error(place, built):
    (place / "work" / "taken").write_text("a file")
    line = one_line_error(auvtrack(place, "run", "--stop-time", "1", "--out", "taken/out",
                                   "--no-progress"))
    assert "taken/out" in line
