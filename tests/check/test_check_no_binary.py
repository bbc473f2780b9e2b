"""An FMU without a binary for this platform (FMI 2.0 §2.3: it may ship binaries for any
platforms) is still checked where no binary is needed: the model description against fmpy's
rules, the schema and the units; only the checks that run it are skipped. Before, a missing
binary skipped them all, so a broken modelDescription.xml of a win64-only FMU passed."""
from __future__ import annotations

import zipfile

import fmu_kit
from auvtrack.check.compliance import check_fmu
from auvtrack.check.report import FAIL, PASS, SKIP, WARN


def win64_only(tmp_path, xml: str):
    """An FMU whose only binary is for win64."""
    fmu = tmp_path / "Ticker.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
        zf.writestr("binaries/win64/ticker.dll", b"MZ")
    return fmu


def statuses(report) -> dict[str, str]:
    return {r.name: r.shown() for r in report.results}


def test_a_valid_fmu_without_our_binary_passes_its_static_checks(tmp_path):
    report = check_fmu(win64_only(tmp_path, (fmu_kit.C_FMU / "ticker.xml").read_text()))
    got = statuses(report)
    assert got["model description"] == WARN
    assert got["fmpy validation"] == PASS and got["units"] in (PASS, WARN)
    assert [n for n, s in got.items() if s == SKIP] and all(
        r.detail == "needs a binary for this platform" for r in report.results
        if r.status == SKIP)
    assert report.passed


def test_a_broken_model_description_without_our_binary_fails(tmp_path):
    xml = (fmu_kit.C_FMU / "ticker.xml").read_text()
    old = 'causality="output" variability="continuous" initial="exact"'
    assert old in xml   # FMI 2.0 §2.2.7, the causality x variability table: an output is
    # constant, discrete or continuous, never fixed
    broken = xml.replace(old, 'causality="output" variability="fixed" initial="exact"', 1)
    report = check_fmu(win64_only(tmp_path, broken))
    got = statuses(report)
    assert got["fmpy validation"] == FAIL, report.format()
    assert not report.passed
