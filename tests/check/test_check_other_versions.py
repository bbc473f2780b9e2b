"""`auvtrack check` on FMI 1.0 and 3.0 FMUs, co-simulation and Model Exchange: the project's C
test FMUs of those versions (c_fmu/fmi1/ramp1.c, me1/tank1.c, fmi3/types3.c, me3/bounce3.c)
pass every check the version has (the others skipped, saying why); each broken variant of
them (fmu_kit.BROKEN3, BROKEN1) fails exactly the check meant for it; two instances are not
run where canBeInstantiatedOnlyOncePerProcess is declared; the contract
of a role holds on every version (FMI 3.0 types mapped onto the contract's); ``--json``
names the version and the interfaces."""
from __future__ import annotations

import json

import fmpy
import pytest

import fmu_kit
from auvtrack.check import c_host
from auvtrack.check.compliance import check_contract, check_fmu
from test_check_command import check

DYNAMIC = ["simulation", "FMU state", "reset", "two instances", "logging off", "exit"]
C_HOST = ["C host", "self-contained"]   # hosts/fmi1_host.c, fmi3_host.c
STATIC = ["model description", "fmpy validation", "XSD", "units"]


def statuses(report) -> dict[str, tuple[str, str]]:
    return {r.name: (r.shown(report.strict), r.detail) for r in report.results}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``built(build, variant="")``: the FMU ``build`` makes, built once per module."""
    work, fmus = tmp_path_factory.mktemp("other_versions"), {}

    def get(build, variant: str = ""):
        if (build, variant) not in fmus:
            fmus[build, variant] = build(work, variant=variant) if variant else build(work)
        return fmus[build, variant]
    return get


@pytest.mark.parametrize("build, version, suffix, skipped, ends", [
    (fmu_kit.build_types3, "3.0", "", {}, "fmi3Terminate, fmi3FreeInstance"),
    (fmu_kit.build_bounce3, "3.0", " (ME)", {}, "fmi3Terminate, fmi3FreeInstance"),
    (fmu_kit.build_ramp1, "1.0", "",
     {"FMU state": "FMI 1.0 has no FMU state (fmiGetFMUstate is FMI 2.0's)"},
     "fmiTerminateSlave, fmiFreeSlaveInstance"),
    (fmu_kit.build_tank1, "1.0", " (ME)",
     {"FMU state": "FMI 1.0 has no FMU state (fmiGetFMUstate is FMI 2.0's)",
      "reset": "FMI 1.0 Model Exchange has no reset function"},
     "fmiTerminate, fmiFreeModelInstance"),
])
def test_the_test_fmus_of_fmi_1_and_3_pass(built, build, version, suffix, skipped, ends):
    report = check_fmu(built(build))
    got = statuses(report)
    assert report.passed, report.format()
    assert report.version == version
    assert list(got) == [*STATIC, *(n + suffix for n in DYNAMIC + C_HOST)]
    assert got["model description"][1].startswith(f"FMI {version} ")
    assert got["XSD"] == ("pass", "modelDescription.xml is valid against the FMI "
                                  f"{version} schema (fmpy/schema/fmi{version[0]}/"
                                  f"fmi{'3' if version == '3.0' else ''}ModelDescription.xsd)")
    for name in DYNAMIC:
        status, detail = got[name + suffix]
        assert (status, detail) == ("skip", skipped[name]) if name in skipped else \
            status == "pass", (name, status, detail)
    for name in C_HOST:
        status, detail = got[name + suffix]
        if name == "C host":
            assert status == "pass" and detail.endswith(
                f"{ends}, dlclose, main returned (empty environment)"), detail
        else:   # self-contained: skipped where namespaces or strace are missing
            assert status in ("pass", "skip"), detail
    if suffix:   # Model Exchange: events, and the same values as fmpy.simulate_fmu
        detail = got["simulation (ME)"][1]
        assert " state, " in detail and " time)" in detail, detail
        assert "agrees with fmpy.simulate_fmu at 501 points" in detail, detail


def test_fmi3_types_arrays_and_the_serialized_state(built):
    got = statuses(check_fmu(built(fmu_kit.build_types3)))
    # Float64, Float32, the Int types, Boolean, String, Binary and arrays, all read
    assert got["simulation"] == ("pass", "10 steps of 0.1 s, 18 outputs, all finite")
    assert got["FMU state"] == ("pass", "get/set and serialize/deserialize reproduce 10 steps "
                                        "exactly")
    assert got["reset"] == ("pass", "the run after fmi3Reset repeats 10 steps exactly")


# what each broken variant fails: the status shown ("fail": an error, "warn": a warning)
# and the words in its detail; "nan" is a defect every run meets: its outputs are not
# finite (a warning: FMI does not forbid NaN), and the runs that compare values repeat
# each other (a NaN where a NaN was)
BROKEN = {"state_keeps_count": {"FMU state": ("fail", "get/set: after ")},
          "reset_keeps_count": {"reset": ("fail", "the run after {reset} differs in ")},
          "shared": {"two instances": ("fail", "confirmed by fmpy's ")},
          "needs_logging": {"logging off": ("fail", "{init} returned {fmi}Error: {init}: "
                                                    "this FMU needs loggingOn=true")},
          "abort_at_exit": {"exit": ("warn", "the FMU crashed the process at exit (SIGABRT)"),
                            "C host": ("warn", "the FMU crashed the C host after the steps "
                                               "(in {ends}, dlclose or at exit) (SIGABRT)")},
          "nan": {"simulation": ("warn", "non-finite outputs")}}
# (builder, name suffix, the names of the version's calls, the checks the version lacks)
FMI3 = dict(reset="fmi3Reset", fmi="fmi3", init="fmi3ExitInitializationMode",
            ends="fmi3Terminate, fmi3FreeInstance")
FMUS = {"types3": (fmu_kit.build_types3, "", FMI3, ()),
        "bounce3": (fmu_kit.build_bounce3, " (ME)", FMI3, ()),
        "ramp1": (fmu_kit.build_ramp1, "", dict(reset="fmiResetSlave", fmi="fmi",
                                                init="fmiInitializeSlave",
                                                ends="fmiTerminateSlave, fmiFreeSlaveInstance"),
                  ("FMU state",)),
        "tank1": (fmu_kit.build_tank1, " (ME)", dict(fmi="fmi", init="fmiInitialize",
                                                    ends="fmiTerminate, fmiFreeModelInstance"),
                  ("FMU state", "reset"))}


@pytest.mark.parametrize("fmu, variant", [
    (fmu, variant) for fmu, (_, _, _, lacks) in FMUS.items() for variant, fails in BROKEN.items()
    if not set(fails) <= set(lacks)])
def test_a_broken_fmu_of_fmi_1_or_3_fails_exactly_its_check(built, fmu, variant):
    build, suffix, names, lacks = FMUS[fmu]
    report = check_fmu(built(build, variant))
    # every finding but the units' (a warning of the unbroken FMUs too)
    failed = {name: (status, detail) for name, (status, detail) in statuses(report).items()
              if status in ("fail", "warn") and name != "units"}
    expected = {name: (status, words.format(**names))
                for name, (status, words) in BROKEN[variant].items() if name not in lacks}
    if variant == "nan" and suffix:   # Model Exchange: the derivative, in every run
        expected = {name: ("warn", "gave non-finite values") for name in
                    ("simulation", "FMU state", "reset", "two instances", "logging off")
                    if name not in lacks}
        # and the C host's forward Euler sets a NaN state, which the FMU refuses
        expected["C host"] = ("warn", "SetContinuousStates returned ")
    assert list(failed) == [name + suffix for name in expected], report.format()
    for name, (status, words) in expected.items():
        assert failed[name + suffix][0] == status, (name, failed[name + suffix])
        assert words in failed[name + suffix][1], (name, failed[name + suffix])
    assert report.passed == all(status == "warn" for status, _ in expected.values())
    # every finding names its rule and severity
    assert all(r.rule and r.severity in ("error", "warning") for r in report.results
               if r.status == "fail"), report.format()


@pytest.mark.parametrize("build", [fmu_kit.build_types3, fmu_kit.build_ramp1])
def test_two_instances_is_not_run_where_the_fmu_can_be_instantiated_only_once(built, build):
    """The shared-state variant, declaring canBeInstantiatedOnlyOncePerProcess="true"."""
    report = check_fmu(built(build, "only_once"))
    assert report.passed, report.format()
    assert statuses(report)["two instances"] == (
        "skip", "canBeInstantiatedOnlyOncePerProcess is declared")


def _description(tmp_path, version: str, y_type: str):
    """A model description of an FMI ``version`` Target (fmus/contract.py's outputs), its
    output y of type ``y_type``."""
    units = ("m", "m/s", "rad")
    names = [("x", "m"), ("y", "m"), ("vx", "m/s"), ("vy", "m/s"), ("heading", "rad"),
             ("speed", "m/s")]
    if version == "3.0":
        variables = "".join(
            f'<{y_type if n == "y" else "Float64"} name="{n}" valueReference="{i}" '
            f'causality="output" variability="continuous" unit="{u}"/>'
            for i, (n, u) in enumerate(names))
        outputs = "".join(f'<Output valueReference="{i}"/>' for i in range(len(names)))
        xml = (f'<fmiModelDescription fmiVersion="3.0" modelName="T" instantiationToken="t">'
               f'<CoSimulation modelIdentifier="T"/><UnitDefinitions>'
               + "".join(f'<Unit name="{u}"/>' for u in units)
               + f"</UnitDefinitions><ModelVariables>{variables}</ModelVariables>"
               f"<ModelStructure>{outputs}</ModelStructure></fmiModelDescription>")
    else:
        def element(n, u):
            return f'<{y_type}/>' if n == "y" and y_type != "Real" else f'<Real unit="{u}"/>'
        variables = "".join(
            f'<ScalarVariable name="{n}" valueReference="{i}" causality="output">'
            f"{element(n, u)}</ScalarVariable>" for i, (n, u) in enumerate(names))
        xml = (f'<fmiModelDescription fmiVersion="1.0" modelName="T" modelIdentifier="T" '
               f'guid="t" numberOfContinuousStates="0" numberOfEventIndicators="0">'
               f"<ModelVariables>{variables}</ModelVariables><Implementation>"
               f'<CoSimulation_StandAlone><Capabilities/></CoSimulation_StandAlone>'
               f"</Implementation></fmiModelDescription>")
    path = tmp_path / f"md_{version}_{y_type}.xml"
    path.write_text(xml)
    return fmpy.read_model_description(str(path), validate=False)


@pytest.mark.parametrize("version, right, wrong, must", [
    ("3.0", "Float64", "Float32", "Float64"), ("1.0", "Real", "Integer", "Real")])
def test_the_contract_holds_on_every_version(tmp_path, version, right, wrong, must):
    assert check_contract(_description(tmp_path, version, right), "target").status == "pass"
    result = check_contract(_description(tmp_path, version, wrong), "target")
    assert result.status == "fail"
    assert f"'y' is {wrong}, must be {must}" in result.detail, result.detail


def test_json_names_the_version_and_the_interfaces(built):
    proc = check(built(fmu_kit.build_bounce3), "--json", "--role", "target")
    report = json.loads(proc.stdout)
    assert proc.returncode == 1   # Bounce3 is no Target
    assert (report["fmiVersion"], report["interfaces"]) == ("3.0", ["me"])
    contract = report["checks"][-1]
    assert contract["name"] == "contract target" and contract["status"] == "fail"
    assert "missing output 'x' [Real, m]" in contract["detail"], contract["detail"]


@pytest.mark.parametrize("version", ["1.0", "3.0"])
def test_the_c_hosts_of_fmi_1_and_3_compile_without_a_warning(tmp_path, version):
    exe = c_host.compile_host(tmp_path, flags=["-Werror"], version=version)
    assert exe.name == f"fmi{version[0]}_host"
    proc = c_host.run_host(exe, [], ["--steps", "x"])
    assert proc.returncode == 64 and proc.stderr.startswith(f"usage: fmi{version[0]}_host ")
