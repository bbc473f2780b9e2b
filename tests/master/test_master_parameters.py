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


M_UNITS = ('</ssv:Parameters><ssv:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
           '</ssv:Units></ssv:ParameterSet>')


def _with_set_units(component: str) -> str:
    return component.replace("</ssv:Parameters></ssv:ParameterSet>", M_UNITS)


def test_a_parameter_value_in_another_unit_is_converted_to_the_variables(fmus, tmp_path):
    # C.u is in km (the FMU's UnitDefinitions); the set gives 250 m (ssv:Real unit="m",
    # defined in the set's own ssv:Units): C.u = 0.25 km. Before, the unit was ignored: 250
    comp = _with_set_units(kit.component("C", "c", inline=[("u", 'Real unit="m"', "250")]))
    r = run(fmus, tmp_path, [comp])
    assert float(first_row(r.results_path)["C.u"]) == 0.25


def test_a_parameter_value_in_an_undefined_or_incompatible_unit_is_an_error(fmus, tmp_path):
    with pytest.raises(MasterError, match=r"SystemStructure\.ssd:\d+: component 'C': parameter 'u': "
                                          r"cannot convert 'ft' to 'km': unit 'ft' is defined"):
        run(fmus, tmp_path, [kit.component("C", "c", inline=[("u", 'Real unit="ft"', "1")])])
    s_units = ('</ssv:Parameters><ssv:Units><ssc:Unit name="s"><ssc:BaseUnit s="1"/></ssc:Unit>'
               '</ssv:Units></ssv:ParameterSet>')
    comp = kit.component("C", "c", inline=[("u", 'Real unit="s"', "1")]).replace(
        "</ssv:Parameters></ssv:ParameterSet>", s_units)
    with pytest.raises(MasterError, match=r"parameter 'u': incompatible units 's' \(s\) and 'km' \(m\)"):
        run(fmus, tmp_path, [comp])


def test_a_bound_system_connector_passes_the_values_unit_on(fmus, tmp_path):
    # Sub.X (an input connector without a unit) bound to 500 m feeds C.u (km): 0.5
    sub = kit.system("Sub", [kit.component("C", "c", connectors=[("u", "input", "Real")])],
                     [kit.connection("Sub.X", "C.u").replace('startElement="Sub" ', "")],
                     connectors=[("X", "input", "Real")])
    binding = _with_set_units('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                              + kit.parameter_set([("Sub.X", 'Real unit="m"', "500")])
                              + "</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>")
    text = kit.ssd([sub], stop="0.2", system_bindings=binding)
    r = simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out")
    assert float(first_row(r.results_path)["Sub.C.u"]) == 0.5


@pytest.mark.parametrize("suppress, expected", [(False, None), (True, 2 * 250.0 + 1)])
def test_a_mapping_transformation_on_a_value_with_a_unit(fmus, tmp_path, suppress, expected):
    extra = ' suppressUnitConversion="true"' if suppress else ""
    mapping = ('<ssd:ParameterMapping><ssm:ParameterMapping '
               'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
               f'version="1.0"><ssm:MappingEntry source="len" target="u"{extra}>'
               '<ssc:LinearTransformation factor="2" offset="1"/></ssm:MappingEntry>'
               "</ssm:ParameterMapping></ssd:ParameterMapping>")
    comp = _with_set_units(kit.component("C", "c", inline=[("len", 'Real unit="m"', "250")]))
    comp = comp.replace("</ssd:ParameterValues>", "</ssd:ParameterValues>" + mapping)
    if expected is None:  # conversion and transformation of a parameter value: refused
        with pytest.raises(MasterError, match=r"parameter 'u': the value is in 'm' and the "
                                              r"variable in 'km', and a transformation"):
            run(fmus, tmp_path, [comp])
    else:  # suppressed: the number as it is, transformed
        assert float(first_row(run(fmus, tmp_path, [comp]).results_path)["C.u"]) == expected
