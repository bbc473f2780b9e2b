"""The SSP corpus (tests/master/sspcorpus, SSP 1.0 and 2.0 files written from the standard's
text) run by the master on C FMUs (tests/master/sspfmu/params.c, tests/master/cfmu), each
case checked against an independent result: the analytic solution of the FMUs' equations,
fmpy.simulate_fmu of the same FMU, or libcosim on the same file.

Every case folder names its FMUs ``../fmus/X.fmu``: an SSD read from a folder on disk may
reach outside its folder (an archive may not)."""
from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import fmu_kit
import numpy as np
import pytest
from mastertest_kit import read_csv

from master import MasterError, simulate

HERE = Path(__file__).resolve().parent
CORPUS = HERE / "sspcorpus"
PARAMS = HERE / "sspfmu"
C_MODEL = HERE / "cfmu"
VARIANTS = {"": [], "_jump": ["-DJUMP_TO_STOP"], "_stops": ["-DSTOP_AT=0.5"]}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    """A copy of the corpus beside ``fmus/`` (ParamsC[_jump|_stops].fmu, mastertest_c.fmu)."""
    root = tmp_path_factory.mktemp("sspcorpus")
    shutil.copytree(CORPUS, root, dirs_exist_ok=True)
    fmus = root / "fmus"
    fmus.mkdir()
    for suffix, flags in VARIANTS.items():
        fmu_kit.compile_c_fmu(PARAMS / "params.c", PARAMS / "params.xml", "ParamsC", fmus,
                              flags=flags, suffix=suffix)
    fmu_kit.compile_c_fmu(C_MODEL / "mastertest_c.c", C_MODEL / "modelDescription.xml",
                          "mastertest_c", fmus)
    return root


def columns(result) -> dict[str, np.ndarray]:
    header, rows = read_csv(result.results_path)
    return {name: np.array([float(r[i]) for r in rows]) for i, name in enumerate(header)}


def run(corpus: Path, case: str, out: Path, **options):
    return simulate(corpus / case, out, warn=lambda m: None, **options)


# --- parameters: SSP 2.0, parameter connections, system connectors, mappings ------------

def test_ssp2_parameter_connections_and_system_connectors(corpus, tmp_path):
    r = run(corpus, "ssp2-parameters", tmp_path / "out")
    c = columns(r)
    t = c["time"]
    assert np.allclose(t, np.arange(11) / 10)
    assert (c["A.g"] == 4.0).all() and (c["A.u"] == 2.5).all()  # system parameter, system input
    assert (c["A.q"] == 6.0).all() and (c["B.g"] == 6.0).all()  # calculatedParameter -> parameter
    assert np.allclose(c["A.y"], 4 * t + 2.5, rtol=0, atol=1e-12)
    assert np.allclose(c["B.y"], 6 * t, rtol=0, atol=1e-12)
    assert not [w for w in r.warnings if "'A'" in w]  # A.u is set by a binding: no warning


def test_ssp1_file_of_the_same_system_gives_the_same_rows(corpus, tmp_path):
    one = run(corpus, "ssp1-parameters", tmp_path / "one")
    two = run(corpus, "ssp2-parameters", tmp_path / "two")
    assert Path(one.results_path).read_bytes() == Path(two.results_path).read_bytes()


def test_parameter_mappings_inline_and_by_source(corpus, tmp_path):
    c = columns(run(corpus, "mapping", tmp_path / "out"))
    t = c["time"]
    assert (c["A.g"] == 9.0).all() and (c["A.u"] == 0.5).all()   # names.ssm: 2 * 4 + 1
    assert (c["B.g"] == 3.0).all() and (c["B.u"] == 3.0).all()   # one source, two targets
    assert (c["C.g"] == 7.0).all()                               # prefix, then the mapping
    assert np.allclose(c["A.y"], 9 * t + 0.5, atol=1e-12)
    assert np.allclose(c["B.y"], 3 * t + 3, atol=1e-12)
    assert np.allclose(c["C.y"], 7 * t, atol=1e-12)


def test_mapping_entries_with_an_empty_source_are_skipped(corpus, tmp_path):
    """As OMSimulator writes them (a template: ``source=""`` for each parameter, the .ssm of
    its embrace example) and skips them when it reads one back: no parameter is mapped to
    their targets, also where a target is mapped by another entry too."""
    folder = _edited(corpus, tmp_path, "mapping",
                     '<ssm:MappingEntry source="C.k" target="C.g"/>',
                     '<ssm:MappingEntry source="" target="C.g"/><ssm:MappingEntry source="" '
                     'target="C.u"/><ssm:MappingEntry source="C.k" target="C.g"/>')
    names = folder / "names.ssm"
    names.write_text(names.read_text().replace(
        '<ssm:MappingEntry source="start" target="u"/>',
        '<ssm:MappingEntry source="" target="u"/>\n  <ssm:MappingEntry source="" target="y0"/>'))
    c = columns(simulate(folder, tmp_path / "out", warn=lambda m: None))
    assert (c["A.g"] == 9.0).all() and (c["A.u"] == 0.0).all()   # u: its start value, unmapped
    assert (c["C.g"] == 7.0).all() and np.allclose(c["C.y"], 7 * c["time"], atol=1e-12)


@pytest.mark.parametrize("where", ["component", "system"])
def test_a_parameter_connection_wins_over_a_binding_of_its_target(corpus, tmp_path, where):
    """As OMSimulator gives (its import_export_parameters tests: addP.k1 bound to 10, fed
    by the bound system parameter k_cref = 30: k1 = 30): A.g bound to 10 by A's own set, or
    by the root's set after G itself, and fed by the root's parameter G = 4: A.g = 4."""
    if where == "component":
        old, new = ('<ssv:Parameter name="p"><ssv:Real value="2"/></ssv:Parameter>',
                    '<ssv:Parameter name="p"><ssv:Real value="2"/></ssv:Parameter>'
                    '<ssv:Parameter name="g"><ssv:Real value="10"/></ssv:Parameter>')
    else:
        old, new = ('<ssv:Parameter name="Input_cref"><ssv:Real value="2.5"/></ssv:Parameter>',
                    '<ssv:Parameter name="Input_cref"><ssv:Real value="2.5"/></ssv:Parameter>'
                    '<ssv:Parameter name="A.g"><ssv:Real value="10"/></ssv:Parameter>')
    c = columns(simulate(_edited(corpus, tmp_path, "ssp1-parameters", old, new),
                         tmp_path / "out", warn=lambda m: None))
    assert (c["A.g"] == 4.0).all()
    assert np.allclose(c["A.y"], 4 * c["time"] + 2.5, atol=1e-12)


def test_nested_system_connectors_are_parameterized(corpus, tmp_path):
    c = columns(run(corpus, "nested-connectors", tmp_path / "out"))
    t = c["time"]
    assert (c["Sub.P.g"] == 2.0).all()    # the root's Sub.G = 2 wins over Sub's G = 1
    assert (c["Sub.P.u"] == 10.0).all()   # Sub's U = 1 through factor 10
    assert (c["Sub.Q.g"] == 5.0).all()    # root Gain -> Sub.G2 -> Q.g
    assert np.allclose(c["Sub.P.y"], 2 * t + 10, atol=1e-12)
    assert np.allclose(c["Sub.Q.y"], 5 * t, atol=1e-12)


# --- enumerations and signal dictionaries ---------------------------------------------

def test_enumeration_values_and_connections(corpus, tmp_path):
    c = columns(run(corpus, "enumerations", tmp_path / "out"))
    k = np.arange(11)
    assert (c["E1.mode_out"] == 2).all()      # "on" of Mode
    assert (c["E1.level_echo"] == 20).all()   # "on" of Level, on an input
    assert (c["E1.n"] == k).all()             # the FMU counts its steps
    assert (c["E2.level_in"] == c["E1.n"]).all()  # Integer -> Enumeration, by value
    assert (c["E2.mode_out"] == 1).all()      # "1", by number
    assert (c["E3.level_in"] == 10).all()     # Mode "off" -> Level "off", by item name


def test_signal_dictionary_acts_as_a_direct_connection(corpus, tmp_path):
    c = columns(run(corpus, "dictionary", tmp_path / "out"))
    assert (c["Sub.P.u"] == c["A.y"]).all()
    assert np.allclose(c["A.y"], 9.81 * c["time"], atol=1e-12)
    # Jacobi: P stepped to t_k on the input of t_(k-1)
    assert np.allclose(c["Sub.P.y"][1:], 9.81 * c["time"][1:] + c["Sub.P.u"][:-1], atol=1e-12)


# --- an FMU that ends the simulation; the stop time given to the FMUs -----------------

def test_an_fmu_that_asks_to_terminate_ends_the_run_cleanly(corpus, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", corpus / "terminate",
                           "--out", out, "--no-progress"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "component 'S' ended the simulation at t=0.5" in proc.stdout
    assert (out / "results.csv").is_file() and not (out / "results.incomplete.csv").exists()
    header, rows = read_csv(out / "results.csv")
    ours = {float(r[0]): float(r[header.index("S.y")]) for r in rows}
    # fmpy.simulate_fmu of the same FMU ends there too (its last row repeats t = 0.5)
    fmu = corpus / "fmus" / "ParamsC_stops.fmu"
    theirs = fmpy.simulate_fmu(fmu, stop_time=1.0, output_interval=0.1, start_values={"g": 2.0})
    expected = {round(float(t), 12): float(y) for t, y in zip(theirs["time"], theirs["y"])}
    assert list(ours) == list(expected)  # fmpy's time grid accumulates: y within 1e-12
    assert np.allclose(list(ours.values()), list(expected.values()), rtol=0, atol=1e-12)
    assert max(ours) == 0.5


def test_fmu_stop_time_none_as_libcosim(corpus, tmp_path):
    given = columns(run(corpus, "stop-time", tmp_path / "given"))
    none = columns(run(corpus, "stop-time", tmp_path / "none", fmu_stop_time="none"))
    t = none["time"]
    assert np.allclose(none["J.t"], t, atol=1e-12) and np.allclose(none["J.y"], 2 * t, atol=1e-12)
    assert np.allclose(given["J.t"], t + 1, atol=1e-12)  # the FMU jumped to its stop time
    with pytest.raises(MasterError, match="--fmu-stop-time must be 'given' or 'none'"):
        run(corpus, "stop-time", tmp_path / "bad", fmu_stop_time="never")


@pytest.mark.skipif(importlib.util.find_spec("libcosimpy") is None,
                    reason="libcosimpy is not installed")
def test_libcosim_runs_the_parent_source_folder_as_we_do_without_a_stop_time(corpus, tmp_path):
    from auvtrack.engines.libcosim import simulate_libcosim

    ours = columns(run(corpus, "stop-time", tmp_path / "ours", fmu_stop_time="none"))
    lib = simulate_libcosim(corpus / "stop-time", tmp_path / "lib")
    header, rows = read_csv(lib.results_path)
    theirs = {name: np.array([float(r[i]) for r in rows]) for i, name in enumerate(header)}
    for name in ("J.y", "J.t"):  # libcosim has no row before its first step
        assert (theirs[name] == ours[name][1:]).all()


def test_an_archive_stays_sealed(corpus, tmp_path):
    archive = tmp_path / "sealed.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.write(corpus / "stop-time" / "SystemStructure.ssd", "SystemStructure.ssd")
    with pytest.raises(MasterError, match=r"SystemStructure\.ssd:\d+: component 'J': source "
                                          r"'\.\./fmus/ParamsC_jump\.fmu' points outside the archive"):
        run(tmp_path, "sealed.ssp", tmp_path / "out")


def test_a_slow_run_reports_its_fraction_of_real_time(corpus, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", corpus / "stop-time",
                           "--out", tmp_path / "out", "--no-progress", "--stop-time", "0.2",
                           "--real-time", "0.5"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rate = re.search(r"\((\S+)x real time\)", proc.stdout).group(1)  # with start-up: < 0.5
    assert 0 < float(rate) < 0.5 and rate != "0", proc.stdout


# --- SSP 2.0 elements: same-document systems, placeholders; what stays out of scope -----

def _edited(corpus: Path, tmp_path: Path, case: str, old: str, new: str, *more: str) -> Path:
    """A copy of ``case`` with the first ``old`` of its SSD replaced by ``new`` (and each
    further pair of ``more`` likewise)."""
    folder = tmp_path / case
    shutil.copytree(corpus / case, folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    pairs = (old, new, *more)
    for old, new in zip(pairs[::2], pairs[1::2]):
        assert old in text
        text = text.replace(old, new, 1)
    ssd.write_text(text)
    (tmp_path / "fmus").symlink_to(corpus / "fmus")
    return folder


def test_same_document_system_reference_and_placeholder(corpus, tmp_path):
    # B becomes a second instance of a system of id "pair" holding a ParamsC; a component
    # without source is an empty system (its connectors lead nowhere)
    folder = _edited(corpus, tmp_path, "ssp2-parameters", '<ssd:Component name="B" source="../fmus/ParamsC.fmu">',
                     '<ssd:Component name="Twin" source="#pair"/><ssd:Component name="Plan"/>'
                     '<ssd:System name="Pair" id="pair"><ssd:Elements>'
                     '<ssd:Component name="B" source="../fmus/ParamsC.fmu"/></ssd:Elements></ssd:System>'
                     '<ssd:Component name="B" source="../fmus/ParamsC.fmu">')
    r = simulate(folder, tmp_path / "out", record=["*.B.y", "B.y"], warn=lambda m: None)
    c = columns(r)
    assert r.components == ["A", "Twin.B", "Pair.B", "B"]
    assert np.allclose(c["Twin.B.y"], 9.81 * c["time"]) and (c["Twin.B.y"] == c["Pair.B.y"]).all()


OUT_OF_SCOPE = {
    # id: (text in ssp2-parameters' SSD, its replacement, words of the one-line error)
    "array-connector": ('<ssc:Float64 unit="m/s2"/>', '<ssc:Float64 unit="m/s2"/><ssc:Dimension size="2"/>',
                        "connector 'G': array connectors (ssc:Dimension) are not supported"),
    "clock-connector": ('<ssc:Float64 unit="m/s2"/>', "<ssc:Clock/>",
                        "connector 'G': ssc:Clock connectors are not supported"),
    "indices": ('endElement="B" endConnector="g"', 'endElement="B" endConnector="g" endIndices="1"',
                "startIndices/endIndices (array connections) are not supported"),
    "referenced-ssp": ('source="../fmus/ParamsC.fmu">', 'source="other.ssp" type="application/x-ssp-package">',
                       "referenced SSPs are not supported"),
    "scheduled": ('implementation="CoSimulation"', 'implementation="ScheduledExecution"',
                  "implementation 'ScheduledExecution' is not supported"),
    "modelica": ('source="../fmus/ParamsC.fmu">', 'source="m.mo" type="text/x-modelica">',
                 "type 'text/x-modelica' is not supported"),
    "component-base": ("<ssd:ParameterBinding>\n            <ssd:ParameterValues>\n              <ssv:ParameterSet version=\"2.0\" name=\"A\">",
                       '<ssd:ParameterBinding sourceBase="component" source="resources/a.ssv">'
                       '<ssd:ParameterValues>\n              <ssv:ParameterSet version="2.0" name="A">',
                       "sourceBase='component' is not supported"),
    "array-value": ('<ssv:Float64 value="2"/>', '<ssv:Float64 value="2 3"/>',
                    "parameter 'p': array values"),
    "unknown-dictionary": ('<ssd:Elements>', '<ssd:Elements><ssd:SignalDictionaryReference name="R" '
                           'dictionary="nope"/>', "signal dictionary reference 'R': no signal dictionary 'nope'"),
    "ssp2-type-in-1.0": ('version="2.0" name="ssp2-parameters"', 'version="1.0" name="ssp2-parameters"',
                         "XML schema error"),
}


@pytest.mark.parametrize("name", OUT_OF_SCOPE)
def test_out_of_scope_is_one_line_naming_file_line_and_element(corpus, tmp_path, name):
    old, new, words = OUT_OF_SCOPE[name]
    folder = _edited(corpus, tmp_path, "ssp2-parameters", old, new)
    with pytest.raises(MasterError) as e:
        simulate(folder, tmp_path / "out", warn=lambda m: None)
    message = str(e.value)
    assert "\n" not in message and words in message, message
    assert message.startswith(f"{folder}/SystemStructure.ssd:") or "p.ssv" in message, message


def test_a_binary_connector_on_an_fmi2_real_is_a_type_mismatch(corpus, tmp_path):
    # ssc:Binary connectors are in scope (FMI 3.0 Binaries); on a Real they are an error
    folder = _edited(corpus, tmp_path, "ssp2-parameters",
                     '<ssd:Connector name="q" kind="calculatedParameter"><ssc:Float64/>',
                     '<ssd:Connector name="q" kind="calculatedParameter"><ssc:Binary/>')
    with pytest.raises(MasterError) as e:
        simulate(folder, tmp_path / "out", warn=lambda m: None)
    assert str(e.value).startswith(f"{folder}/SystemStructure.ssd:31: component 'A': connector "
                                   "'q': declared Binary but the FMU variable is Real"), e.value


def test_a_signal_dictionary_entry_of_another_type_than_it_carries(corpus, tmp_path):
    # bus.height becomes Boolean (its references untyped, as SSP allows); A.y is a Real
    folder = _edited(corpus, tmp_path, "dictionary",
                     '<ssb:DictionaryEntry name="height"><ssc:Real unit="m"/>',
                     '<ssb:DictionaryEntry name="height"><ssc:Boolean/>',
                     '<ssd:Connector name="height" kind="input"><ssc:Real/></ssd:Connector>',
                     '<ssd:Connector name="height" kind="input"/>',
                     '<ssd:Connector name="height" kind="output"><ssc:Real/></ssd:Connector>',
                     '<ssd:Connector name="height" kind="output"/>')
    with pytest.raises(MasterError) as e:
        simulate(folder, tmp_path / "out", warn=lambda m: None)
    assert re.fullmatch(rf"{re.escape(str(folder))}/SystemStructure\.ssd:\d+: entry 'height' of "
                        "signal dictionary 'bus': declared Boolean but it carries the Real 'A.y'",
                        str(e.value)), e.value


def test_out_of_scope_on_the_command_line_exits_1_without_traceback(corpus, tmp_path):
    folder = _edited(corpus, tmp_path, "ssp2-parameters", '<ssc:Float64 unit="m/s2"/>', "<ssc:Clock/>")
    proc = subprocess.run([sys.executable, "-m", "auvtrack.cli", "run", folder, "--out",
                           tmp_path / "out", "--no-progress"], capture_output=True, text=True)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "SystemStructure.ssd:" in proc.stderr and "ssc:Clock" in proc.stderr


@pytest.mark.parametrize("options", [{"algorithm": "gauss-seidel"}, {"parallel": ["B"]}],
                         ids=["gauss-seidel", "worker"])
def test_parameter_connections_under_gauss_seidel_and_in_a_worker(corpus, tmp_path, options):
    if "parallel" in options:
        from master.workers.remote import available
        if available() is not None:
            pytest.skip(available())
    jacobi = run(corpus, "ssp2-parameters", tmp_path / "jacobi")
    other = run(corpus, "ssp2-parameters", tmp_path / "other", **options)
    assert Path(other.results_path).read_bytes() == Path(jacobi.results_path).read_bytes()


def test_a_session_run_that_an_fmu_ends(corpus):
    from master.session import Session

    with Session(corpus / "terminate") as session:
        first, second = session.run(), session.run({"S.g": 3.0})
    assert first.ended.startswith("component 'S' ended the simulation at t=0.5")
    assert list(first.columns["time"]) == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert np.allclose(second.columns["S.y"], 3 * second.columns["time"], atol=1e-12)


def test_a_transformation_that_cannot_apply_to_a_bound_value(corpus, tmp_path):
    folder = _edited(corpus, tmp_path, "nested-connectors", '<ssv:Parameter name="U"><ssv:Real value="1"/>',
                     '<ssv:Parameter name="U"><ssv:String value="x"/>')
    with pytest.raises(MasterError, match=r"parameter 'U': the transformation of connection U -> "
                                          r"P\.u cannot apply to the ssv:String value 'x'"):
        simulate(folder, tmp_path / "out", warn=lambda m: None)
