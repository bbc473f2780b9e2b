"""Parameter bindings (inline and .ssv) and --param overrides."""
import pytest

import mastertest_kit as kit
from master import MasterError, simulate


def first_row(path):
    header, rows = kit.read_csv(path)
    return dict(zip(header, rows[0]))


def run(fmus, tmp_path, components, **kw):
    text = kit.ssd(components, stop="0.2")
    return simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out", **kw)


def test_inline_binding(fmus, tmp_path):
    r = run(fmus, tmp_path, [kit.component("Src", "source", inline=[
        ("c", "Real", "4.5"), ("n0", "Integer", "-7"), ("flag0", "Boolean", "false")])])
    assert first_row(r.results_path) == {"time": "0.0", "Src.y": "4.5", "Src.n": "-7", "Src.flag": "0"}


def test_ssv_binding_and_later_bindings_win(fmus, tmp_path):
    (tmp_path / "sys" / "params").mkdir(parents=True)
    kit.ssv_file(tmp_path / "sys" / "params" / "a.ssv", [("c", "Real", "1.25"), ("n0", "Integer", "10")])
    kit.ssv_file(tmp_path / "sys" / "params" / "b.ssv", [("n0", "Integer", "11")])
    r = run(fmus, tmp_path, [kit.component("Src", "source", inline=[("c", "Real", "9"), ("flag0", "Boolean", "0")],
                                           ssv=["params/a.ssv", "params/b.ssv"])])
    assert first_row(r.results_path) == {"time": "0.0", "Src.y": "1.25", "Src.n": "11", "Src.flag": "0"}


def test_param_overrides_bindings_with_typed_conversion(fmus, tmp_path):
    r = run(fmus, tmp_path, [kit.component("Src", "source", inline=[("c", "Real", "4.5")])],
            parameters={"Src.c": "-1e-3", "Src.n0": "42", "Src.flag0": "false", "Src.label": "x y"})
    assert first_row(r.results_path) == {"time": "0.0", "Src.y": "-0.001", "Src.n": "42", "Src.flag": "0"}


def test_parameter_connectors_are_recorded(fmus, tmp_path):
    conns = [("label", "parameter", "String"), ("c", "parameter", "Real"), ("y", "output", "Real")]
    r = run(fmus, tmp_path, [kit.component("Src", "source", connectors=conns)],
            parameters={"Src.label": "a, \"b\"", "Src.c": "0.1"})
    assert first_row(r.results_path) == {"time": "0.0", "Src.label": 'a, "b"', "Src.c": "0.1", "Src.y": "0.1"}


def test_integer_ssv_value_may_set_a_real(fmus, tmp_path):
    r = run(fmus, tmp_path, [kit.component("Src", "source", inline=[("c", "Integer", "3")])])
    assert first_row(r.results_path)["Src.y"] == "3.0"


@pytest.mark.parametrize("params, match", [
    ({"Src.c": "abc"}, r"^--param 'Src\.c=abc': 'abc' is not a Real number$"),
    ({"Src.n0": "1.5"}, r"^--param 'Src\.n0=1\.5': '1\.5' is not an Integer$"),
    ({"Src.flag0": "yes"}, r"^--param 'Src\.flag0=yes': 'yes' is not a Boolean"),
    ({"Src.sgma": "1"}, r"^--param 'Src\.sgma=1': component 'Src' has no variable 'sgma'$"),
    ({"Sonar.sigma": "1"}, r"^--param 'Sonar\.sigma=1': no component 'Sonar'$"),
    ({"sigma": "1"}, r"^--param 'sigma=1': expected Component\.variable$"),
    ({"Src.y": "1"}, r"^--param 'Src\.y=1': 'Src\.y' cannot be set \(causality 'output'"),
])
def test_bad_param(fmus, tmp_path, params, match):
    with pytest.raises(MasterError, match=match):
        run(fmus, tmp_path, [kit.component("Src", "source")], parameters=params)
    assert not (tmp_path / "out").exists()


def test_unknown_parameter_in_ssv_names_file_component_and_parameter(fmus, tmp_path):
    (tmp_path / "sys").mkdir()
    kit.ssv_file(tmp_path / "sys" / "src.ssv", [("c", "Real", "1"), ("sigma", "Real", "2")])
    with pytest.raises(MasterError) as e:
        run(fmus, tmp_path, [kit.component("Src", "source", ssv=["src.ssv"])])
    msg = str(e.value)
    assert "src.ssv:" in msg and "component 'Src'" in msg and "parameter 'sigma'" in msg, msg
    assert "\n" not in msg


def test_unknown_inline_parameter_names_the_ssd(fmus, tmp_path):
    with pytest.raises(MasterError, match=r"SystemStructure\.ssd:\d+: component 'Src': parameter 'nope': "):
        run(fmus, tmp_path, [kit.component("Src", "source", inline=[("nope", "Real", "1")])])


def test_ssv_type_mismatch(fmus, tmp_path):
    with pytest.raises(MasterError, match=r"parameter 'c': an ssv:Boolean value cannot set a Real variable"):
        run(fmus, tmp_path, [kit.component("Src", "source", inline=[("c", "Boolean", "true")])])


def test_schema_invalid_ssv_reports_file_and_line(fmus, tmp_path):
    (tmp_path / "sys").mkdir()
    (tmp_path / "sys" / "bad.ssv").write_text(
        f'<?xml version="1.0"?>\n<ssv:ParameterSet {kit.NS} version="1.0" name="p">\n<ssv:Parameters>\n'
        '<ssv:Parameter name="c"><ssv:Real/></ssv:Parameter>\n</ssv:Parameters></ssv:ParameterSet>\n')
    with pytest.raises(MasterError, match=r"sys/bad\.ssv:4: XML schema error: .*'value' is required"):
        run(fmus, tmp_path, [kit.component("Src", "source", ssv=["bad.ssv"])])


def test_schema_invalid_inline_parameter_set(fmus, tmp_path):
    with pytest.raises(MasterError, match=r"SystemStructure\.ssd:\d+: XML schema error: .*Real.*'abc'"):
        run(fmus, tmp_path, [kit.component("Src", "source", inline=[("c", "Real", "abc")])])


def test_missing_ssv_file(fmus, tmp_path):
    with pytest.raises(MasterError, match=r"SystemStructure\.ssd:\d+: component 'Src': "
                                          r"ParameterBinding: source 'missing\.ssv': no such "
                                          r"file: .*sys/missing\.ssv$"):
        run(fmus, tmp_path, [kit.component("Src", "source", ssv=["missing.ssv"])])


def test_relative_file_uris_resolve_against_the_ssd_not_the_working_folder(fmus, tmp_path,
                                                                           monkeypatch):
    # file:params/a.ssv and file:source.fmu (a relative path under the file: scheme, as RFC
    # 3986 section 5.2.2 lets a parser read it): before, both resolved against the working
    # folder, and the run failed with "no such FMU" wherever it was started from elsewhere
    (tmp_path / "sys" / "params").mkdir(parents=True)
    kit.ssv_file(tmp_path / "sys" / "params" / "a.ssv", [("c", "Real", "1.25")])
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    r = run(fmus, tmp_path, [kit.component("Src", "source", "file:source.fmu",
                                           ssv=["file:params/a.ssv"])])
    assert first_row(r.results_path)["Src.y"] == "1.25"
