"""Bad input to `auvtrack run`: one clear line naming what is wrong, a non-zero exit, no
traceback, and no results.csv."""
from __future__ import annotations

import subprocess
import sys

import pytest
from shared import linked_copy


def run(*args):
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", *map(str, args),
                           "--no-progress", "--no-report"], capture_output=True, text=True)


@pytest.fixture
def paper_copy(build_dir, tmp_path):
    """An editable copy of the built paper SSP folder (its 70 MB of FMUs linked)."""
    folder = tmp_path / "paper"
    return linked_copy(build_dir / "paper", folder, (".fmu",))


def edit_ssd(folder, old, new):
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    assert old in text
    ssd.write_text(text.replace(old, new, 1))
    return ssd


def assert_clean_failure(proc, out, *words, code=1):
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("auvtrack: error: ")
    for word in words:
        assert word in lines[0], lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    assert not (out / "results.csv").exists()


def test_missing_file(tmp_path):
    out = tmp_path / "out"
    assert_clean_failure(run(tmp_path / "nope.ssp", "--out", out), out, "nope.ssp")


def test_unknown_component_in_a_connection(paper_copy, tmp_path):
    edit_ssd(paper_copy, 'endElement="Sonar" endConnector="target_x"',
             'endElement="Sonnar" endConnector="target_x"')
    out = tmp_path / "out"
    assert_clean_failure(run(paper_copy, "--out", out), out, "SystemStructure.ssd", "Sonnar")


def test_unknown_connector_in_a_connection(paper_copy, tmp_path):
    edit_ssd(paper_copy, 'startConnector="psi" endElement="Sonar"',
             'startConnector="heading" endElement="Sonar"')
    out = tmp_path / "out"
    assert_clean_failure(run(paper_copy, "--out", out), out, "SystemStructure.ssd", "heading")


def test_connector_the_fmu_does_not_have(paper_copy, tmp_path):
    ssd = edit_ssd(paper_copy, '<ssd:Connector name="speed" kind="output">',
                   '<ssd:Connector name="speeed" kind="output">')
    out = tmp_path / "out"
    assert_clean_failure(run(ssd, "--out", out), out, "Target", "speeed")


def test_malformed_param(paper_ssp, tmp_path):
    out = tmp_path / "out"
    assert_clean_failure(run(paper_ssp, "--param", "Sonar.seed", "--out", out), out,
                         "--param", "Sonar.seed", code=2)


def test_param_with_an_unknown_variable(paper_ssp, tmp_path):
    out = tmp_path / "out"
    assert_clean_failure(run(paper_ssp, "--param", "Sonar.sgma=1", "--out", out), out,
                         "Sonar", "sgma")


def test_param_with_a_bad_value(paper_ssp, tmp_path):
    out = tmp_path / "out"
    assert_clean_failure(run(paper_ssp, "--param", "Sonar.seed=abc", "--out", out), out,
                         "Sonar.seed", "abc")


def test_negative_step(paper_ssp, tmp_path):
    out = tmp_path / "out"
    assert_clean_failure(run(paper_ssp, "--step", -0.1, "--out", out), out, "step", "-0.1")


def test_stop_before_start(paper_ssp, tmp_path):
    out = tmp_path / "out"
    assert_clean_failure(run(paper_ssp, "--stop-time", -5, "--out", out), out, "stop")


def test_invalid_parameter_value_is_reported_by_the_fmu(paper_ssp, tmp_path):
    out = tmp_path / "out"
    proc = run(paper_ssp, "--param", "Vehicle.m11=-1", "--stop-time", 1, "--out", out)
    assert_clean_failure(proc, out, "Vehicle", "m11")


@pytest.mark.parametrize("value", ["2147483648", "-2147483649", "99999999999999999999"])
def test_param_out_of_the_range_of_an_fmi2_integer(paper_ssp, tmp_path, value):
    """fmi2Integer is 32 bits: a larger value was cut to its low bits on the way into the FMU
    (Sonar.seed=99999999999999999999 ran with seed 1661992959, run.json saying otherwise)."""
    out = tmp_path / "out"
    proc = run(paper_ssp, "--param", f"Sonar.seed={value}", "--stop-time", 1, "--out", out)
    assert_clean_failure(proc, out, f"Sonar.seed={value}", "out of the range",
                         "-2147483648 .. 2147483647")



@pytest.mark.parametrize("option", ["--step", "--stop-time"])
def test_a_time_too_large_for_the_nanosecond_clock(paper_ssp, tmp_path, option):
    """1e300 s is finite but not a whole number of nanoseconds (was an OverflowError
    traceback)."""
    out = tmp_path / "out"
    assert_clean_failure(run(paper_ssp, option, "1e300", "--out", out), out,
                         "1e+300", "too large", "nanoseconds")


@pytest.mark.parametrize("name, text", [
    ("nan.toml", '[[event]]\ntime = nan\nset = { "Target.angular_rate" = 0.0 }\n'),
    ("inf.toml", '[[event]]\ntime = inf\nset = { "Target.angular_rate" = 0.0 }\n'),
    ("nan.csv", "time,variable,value\nnan,Target.angular_rate,0.0\n"),
    ("inf.csv", "time,variable,value\n-inf,Target.angular_rate,0.0\n"),
])
def test_an_event_time_that_is_not_finite(paper_ssp, tmp_path, name, text):
    """(was a ValueError or OverflowError traceback)"""
    events = tmp_path / name
    events.write_text(text)
    out = tmp_path / "out"
    proc = run(paper_ssp, "--events", events, "--stop-time", 2, "--out", out)
    assert_clean_failure(proc, out, name, "not a finite number")


def test_a_rerun_leaves_nothing_of_the_earlier_run_beside_its_results(paper_ssp, tmp_path):
    """A second run into a folder replaced results.csv but left the first run's summary.json,
    report.html and figures (and, when it failed, its run.json) as if they were its own."""
    out = tmp_path / "out"
    first = subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", paper_ssp,
                            "--stop-time", "2", "--out", out, "--no-progress"],
                           capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    everything = sorted(p.name for p in out.iterdir())
    assert "report.html" in everything and "summary.json" in everything
    # a bad option: the run never starts, the first run's folder stays whole
    proc = run(paper_ssp, "--param", "Sonar.seed=abc", "--out", out)
    assert proc.returncode == 1
    assert sorted(p.name for p in out.iterdir()) == everything
    # not a tracking run (no summary, no report): only its own files
    proc = run(paper_ssp, "--stop-time", 1, "--record", "Vehicle.*", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "run.json"]
    # a run that fails mid-way: only its rows
    proc = run(paper_ssp, "--stop-time", 2, "--param", "Sonar.sigma_bearing=1e308",
               "--out", out)
    assert proc.returncode == 1
    assert sorted(p.name for p in out.iterdir()) == ["results.incomplete.csv"]


@pytest.mark.parametrize("args", [
    ("run", "--out", ""), ("run", "--build-dir", " "), ("run", "--events", ""), ("run", ""),
    ("build", "--build-dir", ""), ("export", ""), ("report", ""), ("plot", "", "Vehicle.x"),
    ("check", ""), ("sweep", ""), ("sweep", "c.toml", "--out", ""),
])
def test_an_empty_path_is_a_usage_error_not_the_working_folder(tmp_path, args):
    """``--out "$UNSET"`` is ``Path("")``, the working folder: refused, nothing written."""
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", *args], cwd=tmp_path,
                          capture_output=True, text=True)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "expected a path, got " in proc.stderr.strip().splitlines()[-1], proc.stderr
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []
