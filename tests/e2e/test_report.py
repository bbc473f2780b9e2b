"""Figures and the HTML report of a tracking run, rendered in headless Chromium; `plot` on a
system that has nothing to do with AUVs."""
from __future__ import annotations

import json
import re
import shutil
import struct
import subprocess
import sys
import textwrap
from html.parser import HTMLParser
from pathlib import Path

import pytest
from pythonfmu.builder import FmuBuilder

from fmus.build import adopt

from auvtrack.plots import FIG_PIXELS, PAPER_FIGURES

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def auvtrack(*args):
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", *map(str, args)],
                          capture_output=True, text=True)


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.sources, self.claim_rows, self._in_claims = [], 0, False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.sources.append(attrs["src"])
        if tag == "table":
            self._in_claims = attrs.get("id") == "claims"
        if tag == "tr" and self._in_claims:
            self.claim_rows += 1


@pytest.fixture(scope="module")
def short_run(paper_ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("short")
    proc = auvtrack("run", paper_ssp, "--stop-time", 90, "--out", out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    return out


def test_run_writes_the_paper_figures_and_the_report(short_run):
    for name in PAPER_FIGURES:
        assert png_size(short_run / name) == FIG_PIXELS, name
    parser = _Images()
    parser.feed((short_run / "report.html").read_text())
    assert parser.claim_rows == 1 + 6                     # header + one row per claim
    assert sorted(parser.sources) == sorted(PAPER_FIGURES)
    for src in parser.sources:
        assert (short_run / src).is_file()
    html = (short_run / "report.html").read_text()
    for word in ("PASS", "Sonar.seed", "step_size", "fmpy", "paper.ssp", "jacobi"):
        assert word in html, word


def test_a_run_shorter_than_the_settling_time_says_what_it_cannot_measure(paper_ssp, tmp_path):
    # 10 s < 60 s: the claims on the settled part are n/a, their figures undefined, not NaN
    proc = auvtrack("run", paper_ssp, "--stop-time", 10, "--out", tmp_path, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if "t >= 60 s" in line]
    assert len(lines) == 3, proc.stdout
    for line in lines:
        assert line.lstrip().startswith("n/a") and line.endswith(": no rows at t >= 60 s"), line
    for text in (proc.stdout, (tmp_path / "report.html").read_text()):
        assert not re.search(r"\bnan\b", text, re.IGNORECASE), text
    # summary.json is standard JSON (no NaN, which other parsers refuse): undefined is null
    summary = json.loads((tmp_path / "summary.json").read_text(),
                         parse_constant=lambda name: pytest.fail(f"summary.json holds {name}"))
    assert summary["settled_distance_min"] is None and summary["ukf_rmse"] is None
    assert summary["distance_min"] > 20 and summary["all_passed"] is True


def test_run_record_holds_every_parameter_used(short_run):
    import json
    record = json.loads((short_run / "run.json").read_text())
    p = record["parameters"]
    assert p["Sonar.seed"] == 1                    # inline binding in the SSD
    assert p["Vehicle.x0"] == 270.0                # initial_conditions.ssv
    assert p["Vehicle.m11"] == 215.0               # the FMU's own start value
    assert record["algorithm"] == "jacobi" and record["step_size"] == 0.1
    assert record["stop_time"] == 90.0 and record["versions"]["fmpy"]


def test_report_command_rebuilds_the_report(short_run):
    (short_run / "report.html").unlink()
    (short_run / "fig9_distance.png").unlink()
    proc = auvtrack("report", short_run)
    assert proc.returncode == 0, proc.stderr
    assert (short_run / "report.html").is_file() and (short_run / "fig9_distance.png").is_file()


@pytest.mark.parametrize("command", [("report",), ("plot", "Vehicle.x")])
def test_report_and_plot_of_a_folder_without_results(tmp_path, command):
    proc = auvtrack(command[0], tmp_path, *command[1:])
    assert proc.returncode == 1                         # as any other error: 2 is for usage
    assert proc.stderr.strip() == (f"auvtrack: error: no results.csv or results.parquet "
                                   f"in {tmp_path}")


def test_report_and_plot_of_a_parquet_run(paper_ssp, tmp_path):
    out = tmp_path / "pq"
    proc = auvtrack("run", paper_ssp, "--stop-time", 5, "--out", out, "--no-progress",
                    "--no-report", "--format", "parquet")
    assert proc.returncode in (0, 3), proc.stderr            # 3: a claim not met in 5 s
    assert (out / "results.parquet").is_file() and not (out / "results.csv").exists()
    proc = auvtrack("report", out)
    assert proc.returncode == 0, proc.stderr
    assert (out / "report.html").is_file() and png_size(out / "fig9_distance.png") == FIG_PIXELS
    proc = auvtrack("plot", out, "Vehicle.x", "Vehicle.y", "--xy")
    assert proc.returncode == 0, proc.stderr
    assert png_size(out / "plot_Vehicle.x_Vehicle.y.png") == FIG_PIXELS


@pytest.mark.parametrize("command", [("report",), ("plot", "Vehicle.x")])
def test_a_results_file_that_is_not_results_is_an_error_not_a_traceback(tmp_path, command):
    (tmp_path / "results.csv").write_text("time,Vehicle.x\n0.0,1.5\n0.1,abc\n")
    proc = auvtrack(command[0], tmp_path, *command[1:])
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == (f"auvtrack: error: {tmp_path / 'results.csv'}: column "
                                   "'Vehicle.x': CSV conversion error to double: invalid value "
                                   "'abc'")


def test_report_renders_in_headless_chromium_from_a_copied_folder(short_run, tmp_path):
    from playwright.sync_api import sync_playwright
    assert Path(CHROMIUM).exists(), "chromium is missing: `make test` installs it"
    copy = tmp_path / "elsewhere"
    shutil.copytree(short_run, copy)
    problems = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        page = browser.new_page()
        page.on("console", lambda m: m.type == "error" and problems.append(m.text))
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.on("requestfailed", lambda r: problems.append(f"failed: {r.url}"))
        page.goto((copy / "report.html").as_uri(), wait_until="load")
        loaded = page.evaluate(
            "[...document.images].map(i => [i.getAttribute('src'), i.complete && i.naturalWidth])")
        verdict = page.inner_text("#verdict")
        browser.close()
    assert problems == []
    assert len(loaded) == len(PAPER_FIGURES)
    assert all(width == FIG_PIXELS[0] for _, width in loaded), loaded
    assert verdict in ("all claims PASS",) or "FAIL" in verdict


@pytest.fixture(scope="module")
def oscillator_run(tmp_path_factory):
    """A one-FMU system that is not an AUV, run with the same CLI."""
    folder = tmp_path_factory.mktemp("oscillator")
    script = Path(__file__).with_name("slaves") / "e2etest_oscillator.py"
    adopt(Path(FmuBuilder.build_FMU(script, dest=folder / "resources" / "Oscillator.fmu")))
    (folder / "SystemStructure.ssd").write_text(textwrap.dedent("""\
        <?xml version="1.0" encoding="UTF-8"?>
        <ssd:SystemStructureDescription version="1.0" name="Oscillator"
            xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
            xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">
          <ssd:System name="Oscillator">
            <ssd:Elements>
              <ssd:Component name="Osc" source="resources/Oscillator.fmu">
                <ssd:Connectors>
                  <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector>
                  <ssd:Connector name="v" kind="output"><ssc:Real/></ssd:Connector>
                </ssd:Connectors>
              </ssd:Component>
            </ssd:Elements>
          </ssd:System>
          <ssd:DefaultExperiment startTime="0" stopTime="20"/>
        </ssd:SystemStructureDescription>
        """))
    out = folder / "out"
    proc = auvtrack("run", folder, "--step", 0.05, "--out", out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "PASS" not in proc.stdout and not (out / "report.html").exists()
    return out


def test_plot_any_variable_of_a_non_auv_system(oscillator_run):
    proc = auvtrack("plot", oscillator_run, "Osc.x", "Osc.v")
    assert proc.returncode == 0, proc.stderr
    assert png_size(oscillator_run / "plot_Osc.x_Osc.v.png") == FIG_PIXELS
    phase = oscillator_run / "phase.png"
    proc = auvtrack("plot", oscillator_run, "--xy", "Osc.x", "Osc.v", "-o", phase)
    assert proc.returncode == 0, proc.stderr
    assert png_size(phase) == FIG_PIXELS


def test_plot_names_an_unknown_variable(oscillator_run):
    proc = auvtrack("plot", oscillator_run, "Osc.q")
    assert proc.returncode == 2
    assert "'Osc.q'" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("text, said", [
    ("time,Vehicle.x\n", "no rows, only the header line"),             # was an empty figure
    ("a,Vehicle.x\n1,2\n", "no column 'time': not the results of a run"),  # was a KeyError
])
def test_plot_of_results_without_rows_or_time_is_an_error(tmp_path, text, said):
    (tmp_path / "results.csv").write_text(text)
    proc = auvtrack("plot", tmp_path, "Vehicle.x")
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"auvtrack: error: {tmp_path / 'results.csv'}: {said}"
    assert not list(tmp_path.glob("*.png"))
