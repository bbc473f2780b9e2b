"""The Python API's arguments of the wrong kind (``master.simulate``, ``master.Session``,
``auvtrack.simulate``): one ``MasterError`` naming the argument, what it needs and what it
got, before anything is loaded or written; one string where a list of names belongs is that
one name (it was read letter by letter: ``record="I.*"`` recorded the glob ``'I'``)."""
import re
from pathlib import Path

import pytest

import auvtrack
import mastertest_kit as kit
from master import MasterError, simulate
from master.session import Session

SRC_I = [kit.component("Src", "source"), kit.component("I", "integrator")]


@pytest.fixture
def system(fmus, tmp_path) -> Path:
    return kit.system_folder(tmp_path / "sys", fmus,
                             kit.ssd(SRC_I, [kit.connection("Src.y", "I.u")]))


BAD = [
    ({"parameters": ["I.x"]}, r"^parameters must be a dict of \"Component\.variable\" -> value "
                              r"\(got list \['I\.x'\]\)$"),
    ({"parameters": {1: 2.0}}, r"^parameters must be a dict .* \(got the key int 1\)$"),
    ({"record": [3]}, r"^record must be a list of strings \(got int 3 in it\)$"),
    ({"record": 3}, r"^record must be a list of strings \(got int 3\)$"),
    ({"parameter_sets": [None]}, r"^parameter_sets must be a list of strings \(got NoneType None in it\)$"),
    ({"parallel": 5}, r"^parallel must be a list of strings \(got int 5\)$"),
    ({"step_multiples": [("I", 2)]}, r"^step_multiples must be a dict of component -> value"),
    ({"step_multiples": {"I": "2"}}, r"^--step-multiple 'I=2': the multiple must be an integer "
                                     r">= 1 \(got '2'\)$"),
    ({"events": 7}, r"^events must be a path \(str or os\.PathLike\) or None \(got int 7\)$"),
]


@pytest.mark.parametrize("kw, match", BAD)
def test_simulate_names_the_argument(system, tmp_path, kw, match):
    out = tmp_path / "out"
    with pytest.raises(MasterError) as e:
        simulate(system, out, **kw)
    assert re.search(match, str(e.value)), str(e.value)
    assert not out.exists()


@pytest.mark.parametrize("kw, match", [
    ({"ssp_path": 5}, r"^ssp_path must be a path \(str or os\.PathLike\) \(got int 5\)$"),
    ({"out_dir": 5}, r"^out_dir must be a path \(str or os\.PathLike\) or None \(got int 5\)$"),
    ({"ssp_path": ""}, r"^ssp_path must be a path .* \(got str ''\)$"),
])
def test_simulate_paths(system, kw, match):
    args = {"ssp_path": system, "out_dir": None, **kw}
    with pytest.raises(MasterError, match=match):
        simulate(args.pop("ssp_path"), args.pop("out_dir"))


def test_one_string_is_one_name(system):
    """record="I.*" records I's variables (was: the glob 'I', 'matches no variable')."""
    r = simulate(system, record="I.*")
    assert {"I.u", "I.x"} <= set(r.data) and all(c.startswith("I.") for c in list(r.data)[1:])
    assert r.data["I.x"][-1] > 0
    assert simulate(system, record=["I.*"]).data["I.x"].tolist() == r.data["I.x"].tolist()
    with pytest.raises(MasterError, match=r"^--record 'Nope\.\*': matches no variable"):
        simulate(system, record="Nope.*")
    with pytest.raises(MasterError, match=r"^--parameter-set 'some_set': the SSP has no "
                                          r"parameter set of that name"):
        simulate(system, parameter_sets="some_set")


def test_session_arguments(system):
    with pytest.raises(MasterError, match=r"^ssp_path must be a path"):
        Session(5)
    with pytest.raises(MasterError, match=r"^record must be a list of strings \(got int 1 in it\)$"):
        Session(system, record=[1])
    with Session(system, record="I.x") as session:
        assert session.column_names == ["time", "I.x"]
        with pytest.raises(MasterError, match=r"^parameters must be a dict"):
            session.run(["I.x"])
        assert session.usable
        assert session.run({}).columns["I.x"][-1] > 0


def test_auvtrack_simulate_checks_before_building(system, tmp_path, monkeypatch):
    """Checked before the paper scenario would be built: the build is never reached."""
    import auvtrack.build

    def no_build(*a, **k):
        raise AssertionError("built before the arguments were checked")
    monkeypatch.setattr(auvtrack.build, "build", no_build)
    out = tmp_path / "out"
    for kw, match in [({"parameters": ["Sonar.seed"]}, r"^parameters must be a dict"),
                      ({"record": [None]}, r"^record must be a list of strings"),
                      ({"ssp": 3}, r"^ssp must be a path \(str or os\.PathLike\) or None"),
                      ({"out": 3}, r"^out must be a path"),
                      ({"build_dir": 3}, r"^build_dir must be a path")]:
        with pytest.raises(MasterError, match=match):
            auvtrack.simulate(**{"out": out, **kw})
        assert not out.exists()
    r = auvtrack.simulate(system, record="I.x")
    assert list(r.columns) == ["time", "I.x"] and r.claims == []
