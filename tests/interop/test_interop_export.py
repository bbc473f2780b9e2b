"""``auvtrack export DIR``: the FMUs, the .ssp files and a README for another tool."""
from __future__ import annotations

import re
import subprocess
import sys
import zipfile

import pytest

from interop_kit import ROOT, auvtrack

RUN_EXPORTED = """
import sys
import fmpy
r = fmpy.simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=0.1)
print(repr(float(r["x"][-1])))
"""


def run(*args):
    return subprocess.run(auvtrack(*args), capture_output=True, text=True, cwd=ROOT)


def one_line_error(proc):
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auvtrack: error: ") and "Traceback" not in proc.stderr
    return lines[0]


def test_export_writes_fmus_ssps_and_a_readme(build_dir, tmp_path):
    dest = tmp_path / "export"
    proc = run("export", dest, "--build-dir", build_dir)
    assert proc.returncode == 0, proc.stderr
    assert "exported 7 FMUs, 2 .ssp files and README.md" in proc.stdout
    names = sorted(p.name for p in (dest / "fmus").iterdir())
    assert names == ["Controller.fmu", "EkfEstimator.fmu", "Estimator.fmu", "Sonar.fmu",
                     "Target.fmu", "Vehicle.fmu", "VehicleME.fmu"]
    for ssp in ("paper.ssp", "paper_ekf.ssp"):
        assert (dest / ssp).read_bytes() == (build_dir / ssp).read_bytes()
        with zipfile.ZipFile(dest / ssp) as zf:
            assert "SystemStructure.ssd" in zf.namelist()
    readme = (dest / "README.md").read_text()
    for topic in ("FMPy", "simulate_fmu", "python -m fmpy.gui", "simulate_ssp", "libcosim",
                  "ecos simulate", "OMSimulator", "C host", "exit normally",
                  "Vehicle as an FMI 2.0 Model", "self-contained", "resources/python/",
                  "glibc 2.", "no Windows binary", "numpy", "filterpy"):
        assert topic in readme, topic
    assert sys.base_prefix not in readme
    # what other hosts get (docs/design.md, "The worker process"): a worker, not a refusal
    assert "worker process" in readme and "Python version is refused" not in readme
    for fmu in (dest / "fmus").iterdir():   # the summary gives each FMU's size
        assert f"fmus/{fmu.name}" in proc.stdout and " MB" in proc.stdout
    assert "_exit" not in readme    # hosts need no os._exit / _exit any more
    # the exported FMU runs in a plain FMPy host, which ends normally (exit status 0)
    proc = subprocess.run([sys.executable, "-c", RUN_EXPORTED, str(dest / "fmus" / "Target.fmu")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert abs(float(proc.stdout.strip()) - 300.436) < 0.01
    # a second export into the same folder needs --force
    assert "folder is not empty (use --force" in one_line_error(run("export", dest, "--build-dir", build_dir))
    assert run("export", dest, "--build-dir", build_dir, "--force").returncode == 0



def test_the_readmes_libcosim_script_runs_and_ends_cleanly(build_dir, tmp_path):
    """The README's libcosim script, as written but 100 steps, in the export folder: it
    prints the Vehicle's x and ends with exit status 0 and no FMU error. Before, it left
    the execution to Python's shutdown, and each FMU logged a fatal
    "fmi2Terminate: the host's Python has shut down" at exit."""
    pytest.importorskip("libcosimpy")
    dest = tmp_path / "export"
    assert run("export", dest, "--build-dir", build_dir).returncode == 0
    readme = (dest / "README.md").read_text()
    script = readme.split("## OSP libcosim", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    assert "ex.step(14400)" in script
    proc = subprocess.run([sys.executable, "-c", script.replace("ex.step(14400)", "ex.step(100)")],
                          cwd=dest, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "has shut down" not in proc.stdout + proc.stderr
    out = proc.stdout + proc.stderr     # libcosim logs to stdout
    assert "status=fatal" not in out and "] [error]" not in out, out[-2000:]
    (printed,) = re.findall(r"^\[(\d+\.\d+)\]$", proc.stdout, re.M)   # [x] of the Vehicle
    assert 270.0 < float(printed) < 271.0


def test_tool_coupled_export_says_which_python_the_fmus_need(tool_coupled_dir, tmp_path):
    proc = run("export", tmp_path / "export", "--build-dir", tool_coupled_dir,
               "--tool-coupled")
    assert proc.returncode == 0, proc.stderr
    readme = (tmp_path / "export" / "README.md").read_text()
    for topic in ("tool-coupled", sys.base_prefix, "AUVTRACK_FMU_PYTHON", "win64"):
        assert topic in readme, topic


def test_a_run_in_a_tool_coupled_build_folder_keeps_it_tool_coupled(tool_coupled_dir, tmp_path):
    """``auvtrack run --build-dir X`` on a folder ``auvtrack build --tool-coupled`` made: the
    build is up to date as it is, nothing is rebuilt (before, the run rebuilt it
    self-contained)."""
    import shutil
    folder = shutil.copytree(tool_coupled_dir, tmp_path / "built")
    stamp = (folder / ".stamp").read_text()
    proc = run("run", "--build-dir", folder, "--stop-time", "0.1", "--no-report",
               "--no-progress", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert (folder / ".stamp").read_text() == stamp and (folder / ".kind").read_text() == \
        "tool-coupled\n"
    assert not (folder / "runtime").exists()
    assert (folder / "fmus" / "Estimator.fmu").stat().st_size < 2e6


def test_export_onto_a_file_is_one_line(build_dir, tmp_path):
    target = tmp_path / "a_file"
    target.write_text("x")
    assert "exists and is not a folder" in one_line_error(run("export", target, "--build-dir", build_dir))


def test_export_needs_a_folder_argument():
    proc = run("export")
    assert proc.returncode == 2 and "DIR" in proc.stderr and "Traceback" not in proc.stderr


def test_an_interrupted_export_is_never_taken_for_a_finished_one(build_dir, tmp_path,
                                                                 monkeypatch, capsys):
    # interrupted while the last file (the README) is written: a new folder never appears
    # (the export was written beside it, hidden, and is removed); a non-empty one written
    # with --force is left without README.md, the mark of a finished export
    from auvtrack import cli
    from auvtrack.commands import export

    def interrupted(fmus):
        raise KeyboardInterrupt

    monkeypatch.setattr(export, "readme", interrupted)
    dest = tmp_path / "export"
    assert cli.main(["export", str(dest), "--build-dir", str(build_dir)]) == 130
    assert capsys.readouterr().err == "auvtrack: interrupted by SIGINT (Ctrl-C)\n"
    assert list(tmp_path.iterdir()) == []
    dest.mkdir()
    (dest / "README.md").write_text("an earlier export's\n")
    (dest / "notes.txt").write_text("the user's\n")
    assert cli.main(["export", str(dest), "--build-dir", str(build_dir), "--force"]) == 130
    left = sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*"))
    assert "README.md" not in left and not [p for p in left if ".part" in p]
    assert "notes.txt" in left and "paper.ssp" in left
