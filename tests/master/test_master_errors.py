"""User errors: each a one-line MasterError, with no results.csv, temp files or FMUs left behind."""
import re
import zipfile

import pytest
from fmpy.fmi2 import FMU2Slave

import mastertest_kit as kit
from master import MasterError, simulate


@pytest.fixture
def fmi_calls(monkeypatch):
    """Counts fmi2Terminate and fmi2FreeInstance calls (per instance name)."""
    calls = {"terminate": [], "free": []}
    terminate, free = FMU2Slave.terminate, FMU2Slave.freeInstance

    def counted_terminate(self):
        calls["terminate"].append(self.instanceName)
        return terminate(self)

    def counted_free(self):
        calls["free"].append(self.instanceName)
        return free(self)

    monkeypatch.setattr(FMU2Slave, "terminate", counted_terminate)
    monkeypatch.setattr(FMU2Slave, "freeInstance", counted_free)
    return calls


def expect_error(path, out, match, **kw) -> str:
    before = kit.master_temp_dirs()
    with pytest.raises(MasterError) as e:
        simulate(path, out, **kw)
    msg = str(e.value)
    assert "\n" not in msg
    assert re.search(match, msg), msg
    assert not (out / "results.csv").exists()
    assert not list(out.glob(".results-*")) if out.exists() else True
    if "kept in" not in msg:
        assert not (out / "results.incomplete.csv").exists()
    assert kit.master_temp_dirs() <= before
    return msg


def folder(fmus, tmp_path, components, connections=(), **kw):
    return kit.system_folder(tmp_path / "sys", fmus, kit.ssd(components, connections, **kw))


SRC_I = [kit.component("Src", "source"), kit.component("I", "integrator")]


# --- inputs ------------------------------------------------------------------------

def test_missing_file(tmp_path):
    expect_error(tmp_path / "x.ssp", tmp_path / "out", r"^no such file: .*x\.ssp$")


def test_folder_without_ssd(tmp_path):
    (tmp_path / "empty").mkdir()
    expect_error(tmp_path / "empty", tmp_path / "out", r"empty: folder holds no SystemStructure\.ssd$")


def test_archive_member_escaping_is_refused(fmus, tmp_path):
    archive = tmp_path / "evil.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("SystemStructure.ssd", kit.ssd([kit.component("Src", "source")]))
        z.writestr("../escaped.txt", "boom")
    expect_error(archive, tmp_path / "out", r"evil\.ssp: archive member '\.\./escaped\.txt' escapes")
    assert not (tmp_path / "escaped.txt").exists()


def test_archive_without_ssd(tmp_path):
    archive = tmp_path / "empty.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("other.ssd", "")
    expect_error(archive, tmp_path / "out", r"empty\.ssp: archive has no SystemStructure\.ssd at its root")


def test_source_outside_archive_is_refused(fmus, tmp_path):
    archive = tmp_path / "out.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("SystemStructure.ssd", kit.ssd([kit.component("Src", "source", "../source.fmu")]))
    expect_error(archive, tmp_path / "out", r"component 'Src': source '\.\./source\.fmu' points outside the archive")


def test_missing_fmu_names_component_and_path(fmus, tmp_path):
    ssd = folder(fmus, tmp_path, [kit.component("Vehicle", "source", "fmus/vehicle.fmu")])
    expect_error(ssd, tmp_path / "out", r"SystemStructure\.ssd:\d+: component 'Vehicle': no such FMU: .*sys/fmus/vehicle\.fmu$")


def test_not_an_fmu(fmus, tmp_path):
    ssd = folder(fmus, tmp_path, [kit.component("Src", "source", "bogus.fmu")])
    (tmp_path / "sys" / "bogus.fmu").write_text("not a zip")
    expect_error(ssd, tmp_path / "out", r"bogus\.fmu: not an FMU \(not a ZIP archive\)")


# --- SSD content -------------------------------------------------------------------

def test_schema_invalid_ssd_reports_line(fmus, tmp_path):
    ssd = folder(fmus, tmp_path, [kit.component("Src", "source", connectors=[("y", "out", "Real")])])
    expect_error(ssd, tmp_path / "out", r"SystemStructure\.ssd:5: XML schema error: .*'kind'.*'out'")


def test_xml_syntax_error(fmus, tmp_path):
    ssd = tmp_path / "bad.ssd"
    ssd.write_text("<ssd:SystemStructureDescription>\n<unclosed>\n")
    expect_error(ssd, tmp_path / "out", r"^.*bad\.ssd:\d+: XML syntax error: ")


def test_doctype_and_entities_are_refused(fmus, tmp_path):
    ssd = tmp_path / "ent.ssd"
    text = kit.ssd([kit.component("Src", "source")]).replace(
        "<ssd:SystemStructureDescription", '<!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n'
        "<ssd:SystemStructureDescription", 1)
    ssd.write_text(text)
    expect_error(ssd, tmp_path / "out", r"ent\.ssd: DOCTYPE declarations are not allowed")


@pytest.mark.parametrize("start, end, match", [
    ("Src.y", "Foo.x", r"Connection Src\.y -> Foo\.x: no component 'Foo' in system 'sys'$"),
    ("Src.y", "I.v", r"Connection Src\.y -> I\.v: component 'I' declares no connector 'v'$"),
    ("Src.n", "I.u", r"Connection Src\.n -> I\.u: type mismatch: Integer -> Real$"),
    ("Src.y", "I.x", r"Connection Src\.y -> I\.x: connects two outputs"),
    ("I.u", "I.u", r"Connection I\.u -> I\.u: connects two inputs"),
])
def test_bad_connection(fmus, tmp_path, start, end, match):
    ssd = folder(fmus, tmp_path, SRC_I, [kit.connection(start, end)])
    expect_error(ssd, tmp_path / "out", r"^.*SystemStructure\.ssd:\d+: " + match)


def test_an_output_cannot_feed_a_parameter(fmus, tmp_path):
    comps = [kit.component("Src", "source"),
             kit.component("G", "gain", connectors=[("u", "input", "Real"), ("k", "parameter", "Real")])]
    ssd = folder(fmus, tmp_path, comps, [kit.connection("Src.y", "G.k")])
    expect_error(ssd, tmp_path / "out", r"Connection Src\.y -> G\.k: an output connector cannot "
                 r"feed a parameter connector \(parameters take parameters")


def test_connector_that_is_not_an_fmu_variable(fmus, tmp_path):
    comps = [kit.component("Src", "source"),
             kit.component("I", "integrator", connectors=[("u", "input", "Real"), ("z", "input", "Real")])]
    ssd = folder(fmus, tmp_path, comps, [kit.connection("Src.y", "I.z")])
    msg = expect_error(ssd, tmp_path / "out",
                       r"component 'I': connector 'z': the FMU \(.*integrator\.fmu\) has no variable 'z'$")
    assert "SystemStructure.ssd" in msg


def test_unconnected_connector_that_is_not_an_fmu_variable(fmus, tmp_path):
    comps = [kit.component("I", "integrator", connectors=[("zz", "output", "Real")])]
    expect_error(folder(fmus, tmp_path, comps), tmp_path / "out",
                 r"component 'I': connector 'zz': the FMU \(.*\) has no variable 'zz'$")


def test_declared_connector_type_must_match(fmus, tmp_path):
    comps = [kit.component("I", "integrator", connectors=[("u", "input", "Integer")])]
    expect_error(folder(fmus, tmp_path, comps), tmp_path / "out",
                 r"connector 'u': declared Integer but the FMU variable is Real$")


def test_input_connected_twice(fmus, tmp_path):
    comps = [kit.component("Src", "source"), kit.component("G", "gain"), kit.component("I", "integrator")]
    ssd = folder(fmus, tmp_path, comps, [kit.connection("Src.y", "I.u"), kit.connection("G.y", "I.u")])
    expect_error(ssd, tmp_path / "out", r"input 'I\.u' is already connected by Src\.y -> I\.u$")


# --- experiment --------------------------------------------------------------------

@pytest.mark.parametrize("kw, match", [
    ({"step_size": -0.1}, r"^step size must be > 0 \(got -0\.1\)$"),
    ({"step_size": 0.0}, r"^step size must be > 0 \(got 0\.0\)$"),
    ({"step_size": float("nan")}, r"^step size must be finite \(got nan\)$"),
    ({"start_time": 1.0, "stop_time": 0.5}, r"^stop time must be greater than start time \(start 1\.0, stop 0\.5\)$"),
    ({"stop_time": 1.0, "step_size": 0.3}, r"^the interval from 0\.0 to 1\.0 is not a whole number of steps of 0\.3"),
    ({"algorithm": "seidel"}, r"^unknown algorithm 'seidel'; supported: jacobi, gauss-seidel$"),
])
def test_bad_experiment(fmus, tmp_path, kw, match):
    expect_error(folder(fmus, tmp_path, SRC_I), tmp_path / "out", match, **kw)


def test_no_step_size_known(fmus, tmp_path):
    expect_error(folder(fmus, tmp_path, SRC_I, step=None), tmp_path / "out", r"^no step size known")


def test_no_stop_time_known(fmus, tmp_path):
    expect_error(folder(fmus, tmp_path, SRC_I, stop=None), tmp_path / "out", r"^no stop time known")


# --- FMU failures: the FMU's message is quoted, every FMU is cleaned up ----------------

def chain(fmus, tmp_path, **params):
    comps = [kit.component("Src", "source"), kit.component("G", "gain"),
             kit.component("I", "integrator", inline=[(k, "Real", v) for k, v in params.items()])]
    return folder(fmus, tmp_path, comps, [kit.connection("Src.y", "G.u"), kit.connection("G.y", "I.u")])


def test_discarded_step_without_fmu_state_stops_and_keeps_incomplete_results(fmus, tmp_path, fmi_calls):
    out = tmp_path / "out"
    expect_error(chain(fmus, tmp_path, discard_at="0.25"), out,
                 r"^component 'I': fmi2DoStep failed \(discard\) at t=0\.3 \(step size 0\.1\): "
                 r"integrator refuses the step at t=0\.3 "
                 r"\(no rollback: Src, G, I cannot get and set FMU state\) "
                 r"\(results up to t=0\.3 kept in .*out/results\.incomplete\.csv\)$",
                 rollback=True)
    assert sorted(fmi_calls["free"]) == ["G", "I", "Src"]
    assert sorted(fmi_calls["terminate"]) == ["G", "I", "Src"]
    times = kit.column(out / "results.incomplete.csv", "time")
    assert times == [0.0, 0.1, 0.2, 0.3]  # up to the last good step


def test_raising_step(fmus, tmp_path, fmi_calls):
    expect_error(chain(fmus, tmp_path, fail_at="0.15"), tmp_path / "out",
                 r"^component 'I': fmi2DoStep failed \(error\) at t=0\.2 \(step size 0\.1\): "
                 r"fmi2DoStep: RuntimeError: integrator blew up at t=0\.2 "
                 r"\(.*mastertest_integrator\.py, line \d+\)")
    assert sorted(fmi_calls["free"]) == ["G", "I", "Src"]


def test_fatal_step(fmus, tmp_path, fmi_calls):
    comps = [kit.component("Src", "source"), kit.component("T", "fatal", connectors=[("x", "output", "Real")])]
    expect_error(folder(fmus, tmp_path, comps), tmp_path / "out",
                 r"^component 'T': fmi2DoStep failed \(fatal\) at t=0\.1 \(step size 0\.1\): "
                 r"the ticker fails fatally at t = 0\.2")
    # after fmi2Fatal no function of that FMU may be called (FMI 2.0); the others are freed
    assert sorted(fmi_calls["free"]) == ["Src"]


def test_keyboard_interrupt_cleans_up(fmus, tmp_path, fmi_calls):
    class Bar:
        def update(self, n):
            raise KeyboardInterrupt

        def close(self):
            pass

    before = kit.master_temp_dirs()
    with pytest.raises(KeyboardInterrupt):
        simulate(chain(fmus, tmp_path), tmp_path / "out", progress=lambda total: Bar())
    assert sorted(fmi_calls["free"]) == ["G", "I", "Src"]
    # the rows so far (initialization and the first step), never under the complete name
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["results.incomplete.csv"]
    assert kit.column(tmp_path / "out" / "results.incomplete.csv", "time") == [0.0, 0.1]
    assert kit.master_temp_dirs() <= before


def test_error_before_stepping_frees_fmus(fmus, tmp_path, fmi_calls):
    comps = [kit.component("G", "gain", inline=[("k", "Real", "1"), ("b", "Real", "1")])]
    expect_error(folder(fmus, tmp_path, comps, [kit.connection("G.y", "G.u")]), tmp_path / "out",
                 "did not converge")
    assert fmi_calls["free"] == ["G"] and fmi_calls["terminate"] == []  # never initialized
