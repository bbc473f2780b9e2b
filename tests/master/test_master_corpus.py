"""A corpus of bad inputs, run through the real CLI (``python -m auvtrack.cli run``): each
gives one line on stderr naming the file and element, a non-zero exit, no traceback, no
results.csv (an FMU failing mid-run leaves only results.incomplete.csv) and no temporary
folder. The subprocesses run concurrently."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import mastertest_kit as kit

BASE = [kit.component("Src", "source"), kit.component("I", "integrator")]
LINK = [kit.connection("Src.y", "I.u")]


def ssd(components=BASE, connections=LINK, **kw):
    return kit.ssd(components, connections, **kw)


def folder(case: Path, fmus, text: str) -> Path:
    return kit.system_folder(case / "sys", fmus, text, kinds=["source", "integrator", "gain", "probe", "c"])


def edited(old: str, new: str, **kw):
    def make(case, fmus):
        text = ssd(**kw)
        assert old in text, old
        return [folder(case, fmus, text.replace(old, new, 1))]
    return make


def plain(text_or_fn, *extra):
    def make(case, fmus):
        text = text_or_fn() if callable(text_or_fn) else text_or_fn
        return [folder(case, fmus, text), *extra]
    return make


def with_ssv(content: str):
    def make(case, fmus):
        path = folder(case, fmus, ssd([kit.component("Src", "source", ssv=["p.ssv"]), BASE[1]]))
        (path.parent / "p.ssv").write_text(content)
        return [path]
    return make


def ssv_text(value: str, name="c", kind="Real"):
    return (f'<?xml version="1.0"?>\n<ssv:ParameterSet {kit.NS} version="1.0" name="p">\n<ssv:Parameters>\n'
            f'<ssv:Parameter name="{name}"><ssv:{kind} value="{value}"/></ssv:Parameter>\n'
            "</ssv:Parameters></ssv:ParameterSet>\n")


def archive(members: dict[str, str | bytes]):
    def make(case, fmus):
        path = case / "bad.ssp"
        with zipfile.ZipFile(path, "w") as z:
            for name, data in members.items():
                z.writestr(name, data)
        return [path]
    return make


def events(text: str, suffix=".toml"):
    def make(case, fmus):
        path = folder(case, fmus, ssd())
        (case / f"events{suffix}").write_text(text)
        return [path, "--events", case / f"events{suffix}"]
    return make


def not_a_fmu(case, fmus):
    path = folder(case, fmus, ssd([kit.component("Src", "source", "broken.fmu"), BASE[1]]))
    (path.parent / "broken.fmu").write_text("not a zip")
    return [path]


UNITS = kit.units(deg='rad="1" factor="0.0174533"')
CASES = {
    # id: (make(case folder, fmus) -> CLI arguments, words the one line must contain, exit status)
    "malformed-xml": (edited("</ssd:Elements>", "</ssd:Elemnts>"), ["SystemStructure.ssd:", "XML syntax error"], 1),
    "wrong-namespace": (edited("SSP1/SystemStructureDescription\"", "SSP2/SystemStructureDescription\""),
                        ["SystemStructure.ssd:", "root element"], 1),
    "unknown-element": (edited("<ssd:Elements>", "<ssd:Elements><ssd:Gadget name=\"g\"/>"),
                        ["SystemStructure.ssd:", "XML schema error", "Gadget"], 1),
    "unknown-attribute-value": (edited('kind="output"', 'kind="out"'), ["SystemStructure.ssd:", "'out'"], 1),
    "unknown-connector": (plain(lambda: ssd(connections=[kit.connection("Src.z", "I.u")])),
                          ["SystemStructure.ssd:", "Connection Src.z -> I.u", "no connector 'z'"], 1),
    "unknown-component": (plain(lambda: ssd(connections=[kit.connection("Nope.y", "I.u")])),
                          ["SystemStructure.ssd:", "no component 'Nope'"], 1),
    "type-mismatch": (plain(lambda: ssd(connections=[kit.connection("Src.n", "I.u")])),
                      ["SystemStructure.ssd:", "Src.n -> I.u", "type mismatch: Integer -> Real"], 1),
    "duplicate-component": (plain(lambda: ssd(BASE + [kit.component("I", "integrator")])),
                            ["SystemStructure.ssd:", "duplicate element name 'I'"], 1),
    "duplicate-connector": (plain(lambda: ssd([BASE[0], kit.component("I", "integrator", connectors=[
        ("u", "input", "Real"), ("u", "input", "Real")])])), ["SystemStructure.ssd:", "duplicate connector 'u'"], 1),
    "missing-fmu": (plain(lambda: ssd([kit.component("Src", "source", "gone.fmu"), BASE[1]])),
                    ["SystemStructure.ssd:", "component 'Src'", "no such FMU", "gone.fmu"], 1),
    "not-an-fmu": (not_a_fmu, ["broken.fmu", "not an FMU"], 1),
    "ssv-bad-real": (with_ssv(ssv_text("abc")), ["p.ssv:4", "XML schema error", "abc"], 1),
    "ssv-unknown-parameter": (with_ssv(ssv_text("1", name="nope")), ["p.ssv:4", "component 'Src'", "parameter 'nope'"], 1),
    "ssv-type-mismatch": (with_ssv(ssv_text("true", kind="Boolean")), ["p.ssv:4", "ssv:Boolean value cannot set a Real"], 1),
    "ssv-missing": (plain(lambda: ssd([kit.component("Src", "source", ssv=["none.ssv"]), BASE[1]])),
                    ["no such file", "none.ssv"], 1),
    "non-converging-loop": (plain(lambda: ssd([kit.component("G", "gain", inline=[("b", "Real", "1")])],
                                              [kit.connection("G.y", "G.u")])),
                            ["algebraic loop G.y -> G.u -> G.y", "did not converge"], 1),
    "negative-step": (plain(lambda: ssd(), "--step", "-0.1"), ["step size must be > 0", "-0.1"], 1),
    "stop-before-start": (plain(lambda: ssd(start="1.0"), "--stop-time", "0.5"), ["stop time must be greater"], 1),
    "not-whole-steps": (plain(lambda: ssd(), "--step", "0.3"), ["not a whole number of steps"], 1),
    "no-step-size": (plain(lambda: ssd(step=None)), ["no step size known"], 1),
    "zip-slip": (archive({"SystemStructure.ssd": ssd(), "../evil.txt": "x"}), ["bad.ssp", "'../evil.txt' escapes"], 1),
    "archive-without-ssd": (archive({"readme.txt": "x"}), ["bad.ssp", "no SystemStructure.ssd"], 1),
    "source-outside-ssp": (archive({"SystemStructure.ssd": ssd([kit.component("Src", "source", "../source.fmu"),
                                                                BASE[1]])}),
                           ["SystemStructure.ssd:", "component 'Src'", "points outside the archive"], 1),
    "entity-expansion": (edited("<ssd:SystemStructureDescription",
                                '<!DOCTYPE x [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;&a;&a;">]>\n<ssd:SystemStructureDescription'),
                         ["SystemStructure.ssd", "DOCTYPE"], 1),
    "incompatible-units": (plain(lambda: ssd([kit.component("Src", "source", connectors=[("y", "output", 'Real unit="deg"')]),
                                              kit.component("C", "c", connectors=[("u", "input", "Real")])],
                                             [kit.connection("Src.y", "C.u")], unit_defs=UNITS)),
                           ["SystemStructure.ssd:", "Src.y -> C.u", "incompatible units 'deg'", "'km'"], 1),
    "two-outputs": (plain(lambda: ssd(connections=[kit.connection("Src.y", "I.x")])),
                    ["SystemStructure.ssd:", "Src.y -> I.x", "connects two outputs"], 1),
    "input-connected-twice": (plain(lambda: ssd(connections=LINK + [kit.connection("I.x", "I.u")])),
                              ["SystemStructure.ssd:", "'I.u' is already connected"], 1),
    "kind-vs-causality": (plain(lambda: ssd([BASE[0], kit.component("I", "integrator", connectors=[
        ("u", "output", "Real")])], [])), ["SystemStructure.ssd:", "connector 'u'", "kind 'output'"], 1),
    "declared-type-vs-fmu": (plain(lambda: ssd([BASE[0], kit.component("I", "integrator", connectors=[
        ("u", "input", "Integer")])], [])), ["SystemStructure.ssd:", "connector 'u'", "declared Integer"], 1),
    "linear-on-integer": (plain(lambda: ssd([BASE[0], kit.component("P", "probe")], [kit.connection(
        "Src.n", "P.ii", '<ssc:LinearTransformation factor="2"/>'), kit.connection("Src.y", "P.ri"),
        kit.connection("Src.flag", "P.bi")])), ["SystemStructure.ssd:", "Src.n -> P.ii",
                                                "LinearTransformation needs Real connectors"], 1),
    "param-unknown": (plain(lambda: ssd(), "--param", "I.nope=1"), ["--param 'I.nope=1'", "no variable 'nope'"], 1),
    "param-bad-value": (plain(lambda: ssd(), "--param", "I.x0=abc"), ["--param 'I.x0=abc'", "not a Real"], 1),
    "parameter-set-unknown": (plain(lambda: ssd(), "--parameter-set", "fast"), ["--parameter-set 'fast'"], 1),
    "event-not-tunable": (events('[[event]]\ntime = 0.5\nset = { "I.x0" = 1.0 }\n'),
                          ["events.toml: event 1", "'I.x0'", "not tunable"], 1),
    "event-off-grid": (events("time,variable,value\n0.55,Src.c,1\n", ".csv"), ["events.csv:2", "not a communication point"], 1),
    "event-file-missing": (lambda case, fmus: [folder(case, fmus, ssd()), "--events", case / "nope.toml"],
                           ["no such file", "nope.toml"], 1),
    "record-matches-nothing": (plain(lambda: ssd(), "--record", "Vehicle.*"), ["--record 'Vehicle.*'"], 1),
    "fmu-fails-mid-run": (plain(lambda: ssd([BASE[0], kit.component("I", "integrator", inline=[("fail_at", "Real", "0.45")])])),
                          ["component 'I'", "fmi2DoStep failed (error) at t=0.5", "RuntimeError", "results.incomplete.csv"], 1),
    "bad-step-multiple": (plain(lambda: ssd(), "--step-multiple", "I=0"), ["--step-multiple 'I=0'"], 2),
}


@pytest.fixture(scope="module")
def outcomes(fmus, tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus")
    jobs = {}
    for name, (make, _, _) in CASES.items():
        case = root / name
        case.mkdir()
        (case / "tmp").mkdir()
        args = make(case, fmus)
        jobs[name] = (case, [sys.executable, "-m", "auvtrack.cli", "run", *map(str, args),
                             "--out", str(case / "out"), "--no-progress", "--no-report"])

    def run(item):
        name, (case, argv) = item
        env = dict(os.environ, TMPDIR=str(case / "tmp"))
        return name, (case, subprocess.run(argv, capture_output=True, text=True, env=env, cwd=case))

    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(pool.map(run, jobs.items()))


def test_the_corpus_is_large_enough():
    assert len(CASES) >= 30


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_fails_cleanly(outcomes, name):
    case, proc = outcomes[name]
    _, words, status = CASES[name]
    assert proc.returncode == status, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("auvtrack: error: ")
    for word in words:
        assert word in lines[0], lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    out = case / "out"
    assert not (out / "results.csv").exists()
    left = sorted(p.name for p in out.iterdir()) if out.exists() else []
    assert left == (["results.incomplete.csv"] if "results.incomplete.csv" in lines[0] else []), left
    assert list((case / "tmp").iterdir()) == []  # no temporary folder left behind
