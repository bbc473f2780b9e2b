"""SSP 1.0 coupling: nested systems, system connectors and bindings, connection direction,
units, transformations of every type, parameter sets by name, unconnected inputs."""
import pytest

import mastertest_kit as kit
from master import MasterError, simulate


def run(fmus, tmp_path, components, connections=(), **kw):
    ssd_kw = {k: kw.pop(k) for k in ("unit_defs", "system_bindings", "stop") if k in kw}
    text = kit.ssd(components, connections, **{"stop": "0.2", **ssd_kw})
    return simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out", **kw)


def first(result, name):
    return kit.column(result.results_path, name)[0]


def test_nested_systems_with_system_connectors_and_prefixed_system_bindings(fmus, tmp_path):
    # Src -> [Outer.in -> [Inner.in -> G (k) -> Inner.out] -> Outer.out] -> I
    pset = kit.parameter_set([("k", "Real", "5.0")])
    inner = kit.system("Inner", [kit.component("G", "gain")],
                       [kit.connection("Inner.u", "G.u").replace('startElement="Inner" ', ""),
                        kit.connection("G.y", "Inner.y").replace('endElement="Inner" ', "")],
                       connectors=[("u", "input", "Real"), ("y", "output", "Real")],
                       bindings=f'<ssd:ParameterBindings><ssd:ParameterBinding prefix="G.">'
                                f'<ssd:ParameterValues>{pset}</ssd:ParameterValues>'
                                '</ssd:ParameterBinding></ssd:ParameterBindings>')
    comps = [kit.component("Src", "source", inline=[("c", "Real", "3.0")]), inner,
             kit.component("I", "integrator")]
    outer_binding = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                     + kit.parameter_set([("Inner.G.b", "Real", "1.0")])
                     + "</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>")
    r = run(fmus, tmp_path, comps, [kit.connection("Src.y", "Inner.u"), kit.connection("Inner.y", "I.u")],
            system_bindings=outer_binding)
    assert r.components == ["Src", "Inner.G", "I"]
    assert first(r, "Inner.G.u") == 3.0
    assert first(r, "Inner.G.y") == 16.0  # k = 5 from the inner binding, b = 1 from the outer
    assert kit.column(r.results_path, "I.x") == [0.0, 1.6, 3.2]


def _inner(u_type: str, y_type: str) -> str:
    """System Inner: its connectors u -> G -> y, typed ``u_type`` and ``y_type``."""
    return kit.system("Inner", [kit.component("G", "gain")],
                      [kit.connection("Inner.u", "G.u").replace('startElement="Inner" ', ""),
                       kit.connection("G.y", "Inner.y").replace('endElement="Inner" ', "")],
                      connectors=[("u", "input", u_type), ("y", "output", y_type)])


@pytest.mark.parametrize("u_type, y_type, words", [
    ("Boolean", "Real", "system 'Inner': connector 'u': declared Boolean but it carries the "
                        "Real 'Src.y'$"),
    ("Real", "Integer", "system 'Inner': connector 'y': declared Integer but it carries the "
                        "Real 'Inner.G.y'$"),
])
def test_a_system_connector_declared_another_type_than_it_carries(fmus, tmp_path, u_type, y_type,
                                                                  words):
    comps = [kit.component("Src", "source"), _inner(u_type, y_type), kit.component("I", "integrator")]
    with pytest.raises(MasterError, match=r"SystemStructure\.ssd:\d+: " + words):
        run(fmus, tmp_path, comps, [kit.connection("Src.y", "Inner.u"),
                                    kit.connection("Inner.y", "I.u")])


def test_a_system_output_that_feeds_nothing_is_checked_too(fmus, tmp_path):
    comps = [kit.component("Src", "source"), _inner("Real", "String")]
    with pytest.raises(MasterError, match=r"connector 'y': declared String but it carries the "
                                          r"Real 'Inner\.G\.y'$"):
        run(fmus, tmp_path, comps, [kit.connection("Src.y", "Inner.u")])


def test_outer_system_binding_wins_over_the_components_own(fmus, tmp_path):
    binding = ('<ssd:ParameterBindings><ssd:ParameterBinding prefix="Src."><ssd:ParameterValues>'
               + kit.parameter_set([("c", "Real", "7.0")])
               + "</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>")
    r = run(fmus, tmp_path, [kit.component("Src", "source", inline=[("c", "Real", "3.0")])],
            system_bindings=binding)
    assert first(r, "Src.y") == 7.0


def test_system_binding_naming_no_component_is_an_error(fmus, tmp_path):
    binding = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
               + kit.parameter_set([("Nope.c", "Real", "7.0")])
               + "</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>")
    with pytest.raises(MasterError, match=r"SystemStructure\.ssd:\d+: system 'sys': parameter 'Nope\.c' "
                                          r"names no component"):
        run(fmus, tmp_path, [kit.component("Src", "source")], system_bindings=binding)


def test_direction_follows_connector_kinds_not_start_and_end(fmus, tmp_path):
    r = run(fmus, tmp_path, [kit.component("Src", "source", inline=[("c", "Real", "2.5")]),
                             kit.component("G", "gain")], [kit.connection("G.u", "Src.y")])
    assert first(r, "G.u") == 2.5


def test_unit_conversion_km_to_m_and_deg_to_rad(fmus, tmp_path):
    # C.y is in km (the FMU's UnitDefinitions); G.u and P.ri take the SSD's units
    units = kit.units(m='m="1"', deg='rad="1" factor="0.017453292519943295"', rad='rad="1"')
    comps = [kit.component("C", "c", inline=[("k", "Real", "1.0")]),
             kit.component("Src", "source", inline=[("c", "Real", "180")],
                           connectors=[("y", "output", 'Real unit="deg"')]),
             kit.component("G", "gain", connectors=[("u", "input", 'Real unit="m"'), ("y", "output", "Real")]),
             kit.component("P", "probe", connectors=[("ri", "input", 'Real unit="rad"')])]
    conns = [kit.connection("Src.y", "C.u", ""), kit.connection("C.y", "G.u"),
             kit.connection("Src.y", "P.ri")]
    with pytest.raises(MasterError, match=r"Connection Src\.y -> C\.u: incompatible units 'deg' \(rad\) and 'km' \(m\)$"):
        run(fmus, tmp_path, comps, conns, unit_defs=units)
    conns[0] = kit.connection("Src.y", "C.u", "").replace("<ssd:Connection ", '<ssd:Connection suppressUnitConversion="true" ')
    r = run(fmus, tmp_path, comps, conns, unit_defs=units)
    assert first(r, "C.u") == 180.0           # suppressed: the number as it is
    assert first(r, "G.u") == 180000.0         # 180 km -> m
    assert first(r, "P.ri") == pytest.approx(3.141592653589793, abs=1e-15)


def test_linear_transformation_applies_after_unit_conversion(fmus, tmp_path):
    units = kit.units(m='m="1"')
    lt = '<ssc:LinearTransformation factor="2" offset="1"/>'
    comps = [kit.component("C", "c", inline=[("k", "Real", "1.0")]),
             kit.component("Src", "source", inline=[("c", "Real", "0.5")]),
             kit.component("G", "gain", connectors=[("u", "input", 'Real unit="m"'), ("y", "output", "Real")])]
    r = run(fmus, tmp_path, comps, [kit.connection("Src.y", "C.u"), kit.connection("C.y", "G.u", lt)],
            unit_defs=units)
    assert first(r, "G.u") == 2 * 500.0 + 1


def test_undefined_unit_is_an_error(fmus, tmp_path):
    comps = [kit.component("C", "c"), kit.component("G", "gain", connectors=[("u", "input", 'Real unit="ft"')])]
    with pytest.raises(MasterError, match=r"Connection C\.y -> G\.u: cannot convert 'km' to 'ft': unit 'ft' "
                                          r"is defined neither"):
        run(fmus, tmp_path, comps, [kit.connection("C.y", "G.u")])


def test_connector_unit_must_agree_with_the_fmu(fmus, tmp_path):
    comps = [kit.component("C", "c", connectors=[("u", "input", 'Real unit="m"')])]
    with pytest.raises(MasterError, match=r"component 'C': connector 'u': declared unit 'm' but the FMU "
                                          r"variable's unit is 'km'$"):
        run(fmus, tmp_path, comps, unit_defs=kit.units(m='m="1"'))


def test_boolean_integer_and_enumeration_mappings(fmus, tmp_path):
    bmap = ('<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
            '<ssc:MapEntry source="false" target="true"/></ssc:BooleanMappingTransformation>')
    imap = ('<ssc:IntegerMappingTransformation><ssc:MapEntry source="3" target="30"/>'
            '</ssc:IntegerMappingTransformation>')
    comps = [kit.component("Src", "source"), kit.component("P", "probe"),
             kit.component("A", "c", inline=[("mode", "Integer", "2")]), kit.component("B", "c")]
    conns = [kit.connection("Src.flag", "P.bi", bmap), kit.connection("Src.n", "P.ii", imap),
             kit.connection("A.mode_out", "B.level_in")]
    r = run(fmus, tmp_path, comps, conns)
    assert kit.column(r.results_path, "P.bi") == [0, 0, 0]      # true -> false
    assert kit.column(r.results_path, "P.ii") == [30, 4, 5]     # 3 -> 30, others unchanged
    assert first(r, "A.mode_out") == 2                          # Mode.on
    assert first(r, "B.level_in") == 20 and first(r, "B.level_echo") == 20  # Level.on, by name
    emap = ('<ssc:EnumerationMappingTransformation><ssc:MapEntry source="on" target="off"/>'
            '</ssc:EnumerationMappingTransformation>')
    conns[2] = kit.connection("A.mode_out", "B.level_in", emap)
    r = run(fmus, tmp_path, comps, conns)
    assert first(r, "B.level_in") == 10


@pytest.mark.parametrize("transform, start, end, match", [
    ('<ssc:LinearTransformation factor="2"/>', "Src.n", "P.ii", r"LinearTransformation needs Real connectors, not Integer"),
    ('<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/></ssc:BooleanMappingTransformation>',
     "Src.y", "P.ri", r"BooleanMappingTransformation needs Boolean connectors, not Real"),
    ('<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/><ssc:MapEntry source="1" target="3"/>'
     '</ssc:IntegerMappingTransformation>', "Src.n", "P.ii", r"maps a source value twice"),
])
def test_bad_transformations(fmus, tmp_path, transform, start, end, match):
    with pytest.raises(MasterError, match=match):
        run(fmus, tmp_path, [kit.component("Src", "source"), kit.component("P", "probe")],
            [kit.connection(start, end, transform)])


def test_unconnected_inputs_are_warned_about(fmus, tmp_path):
    seen = []
    r = run(fmus, tmp_path, [kit.component("Src", "source"), kit.component("G", "gain"),
                             kit.component("I", "integrator")], [kit.connection("Src.y", "G.u")],
            warn=seen.append)
    assert seen == ["component 'I': input 'u' is not connected (it keeps its start value)"]
    assert r.warnings == seen


def test_parameter_sets_selected_by_name(fmus, tmp_path):
    folder = tmp_path / "sys"
    (folder / "sets").mkdir(parents=True)
    kit.ssv_file(folder / "sets" / "a.ssv", [("Src.c", "Real", "4.0")])
    (folder / "sets" / "a.ssv").write_text((folder / "sets" / "a.ssv").read_text().replace('name="params"', 'name="strong"'))
    kit.ssv_file(folder / "sets" / "b.ssv", [("Src.n0", "Integer", "9")])
    (folder / "sets" / "b.ssv").write_text((folder / "sets" / "b.ssv").read_text().replace('name="params"', 'name="late"'))
    comps = [kit.component("Src", "source", inline=[("c", "Real", "1.0")])]
    r = run(fmus, tmp_path, comps, parameter_sets=["strong", "late"], parameters={"Src.n0": "11"})
    assert (first(r, "Src.y"), first(r, "Src.n")) == (4.0, 11)  # after the bindings, before --param
    with pytest.raises(MasterError, match=r"^--parameter-set 'weak': the SSP has no parameter set of that "
                                          r"name \(it has: late, params, strong\)$"):
        run(fmus, tmp_path, comps, parameter_sets=["weak"])


def test_parameter_sets_that_bindings_hold_apply_by_name_to_their_components(fmus, tmp_path):
    # Ecos's --parameterSet NAME chooses so: our paper SSP's initial_conditions.ssv (bound to
    # the Vehicle, bare names) and its inline sets "paper"; before, the .ssv was refused
    # ("expected Component.variable") and an inline set was "no parameter set of that name"
    folder = tmp_path / "sys"
    folder.mkdir()
    kit.ssv_file(folder / "start.ssv", [("c", "Real", "4.0")])
    (folder / "start.ssv").write_text((folder / "start.ssv").read_text().replace('name="params"', 'name="start"'))
    comps = [kit.component("Src", "source", inline=[("c", "Real", "1.0")], ssv=["start.ssv"]),
             kit.component("Src2", "source", inline=[("c", "Real", "2.0")])]
    r = run(fmus, tmp_path, comps)
    assert (first(r, "Src.y"), first(r, "Src2.y")) == (4.0, 2.0)  # the bindings, in order
    r = run(fmus, tmp_path, comps, parameter_sets=["params"])  # both inline sets, again
    assert (first(r, "Src.y"), first(r, "Src2.y")) == (1.0, 2.0)
    r = run(fmus, tmp_path, comps, parameter_sets=["params", "start"], parameters={"Src2.c": "5"})
    assert (first(r, "Src.y"), first(r, "Src2.y")) == (4.0, 5.0)  # in order, before --param


@pytest.mark.parametrize("x_unit, g_unit, expected", [
    # Src.y (m) -> [offset 1] -> Sub.X (km) -> G.u (m): the offset is 1 km, where it leads
    # (0.0015 + 1 km = 1001.5 m); before, the system connector's unit was ignored and the
    # offset counted in metres (2.5)
    ('Real unit="km"', "m", 1001.5),
    # a system connector without a unit is transparent, as before: m -> km, then the offset
    ("Real", "km", 1.0015),
])
def test_units_of_system_connectors_on_the_way_count(fmus, tmp_path, x_unit, g_unit, expected):
    units = kit.units(m='m="1"', km='m="1" factor="1000"')
    sub = kit.system("Sub", [kit.component("G", "gain", connectors=[
        ("u", "input", f'Real unit="{g_unit}"'), ("y", "output", "Real")])],
        [kit.connection("Sub.X", "G.u").replace('startElement="Sub" ', "")],
        connectors=[("X", "input", x_unit)])
    comps = [kit.component("Src", "source", inline=[("c", "Real", "1.5")],
                           connectors=[("y", "output", 'Real unit="m"')]), sub]
    lt = '<ssc:LinearTransformation factor="1" offset="1"/>'
    r = run(fmus, tmp_path, comps, [kit.connection("Src.y", "Sub.X", lt)], unit_defs=units)
    assert first(r, "Sub.G.u") == pytest.approx(expected, rel=1e-15)


def test_suppressed_conversion_on_one_connection_of_the_way(fmus, tmp_path):
    # Src.y (m) -> Sub.X (km) with suppressUnitConversion: 1.5 taken as 1.5 km; then
    # Sub.X (km) -> G.u (m) converts: 1500 m (before: any suppression on the way dropped
    # every conversion, 1.5)
    units = kit.units(m='m="1"', km='m="1" factor="1000"')
    sub = kit.system("Sub", [kit.component("G", "gain", connectors=[
        ("u", "input", 'Real unit="m"'), ("y", "output", "Real")])],
        [kit.connection("Sub.X", "G.u").replace('startElement="Sub" ', "")],
        connectors=[("X", "input", 'Real unit="km"')])
    comps = [kit.component("Src", "source", inline=[("c", "Real", "1.5")],
                           connectors=[("y", "output", 'Real unit="m"')]), sub]
    r = run(fmus, tmp_path, comps, [kit.connection("Src.y", "Sub.X", suppress=True)],
            unit_defs=units)
    assert first(r, "Sub.G.u") == 1500.0
