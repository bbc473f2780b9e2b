"""The serial exchange in C (``master.run.native_exchange``, ``exchange.c``): used where the
system allows it, the results byte for byte those of the Python path, a failing FMI call
reported in the same words, the Python path wherever the C step cannot be used."""
from __future__ import annotations

import pytest

import fmu_kit
import mastertest_kit as kit
from master import MasterError, simulate
from master.run import native_exchange
from shared import once, shared_folder
from test_master_faults import check_kept, expected, spec

# every type the C step exchanges, a linear transformation and a unit conversion (P.ro
# -> G.u: degrees into radians, then x 2 + 1)
UNITS = kit.units(deg='rad="1" factor="0.017453292519943295"', rad='rad="1"')
COMPONENTS = [kit.component("Src", "source", inline=[("c", "Real", "2.0")],
                            connectors=[("y", "output", "Real"), ("n", "output", "Integer"),
                                        ("flag", "output", "Boolean")]),
              kit.component("P", "probe", connectors=[
                  ("ri", "input", "Real"), ("ii", "input", "Integer"), ("bi", "input", "Boolean"),
                  ("ro", "output", 'Real unit="deg"'), ("io", "output", "Integer"),
                  ("bo", "output", "Boolean")]),
              kit.component("G", "gain", connectors=[("u", "input", 'Real unit="rad"'),
                                                     ("y", "output", "Real")]),
              kit.component("I", "integrator", inline=[("x0", "Real", "1.0")]),
              kit.component("C", "c", inline=[("k", "Real", "3")]),
              kit.component("S", "stepper")]
LINKS = [kit.connection("Src.y", "P.ri"), kit.connection("Src.n", "P.ii"),
         kit.connection("Src.flag", "P.bi"),
         kit.connection("P.ro", "G.u", '<ssc:LinearTransformation factor="2" offset="1"/>'),
         kit.connection("G.y", "I.u"), kit.connection("I.x", "C.u"),
         kit.connection("P.bo", "C.b_in"), kit.connection("C.y", "S.u")]


@pytest.fixture
def steps_in_c(monkeypatch) -> list:
    """One entry per macro step that ``exchange.c`` made."""
    made = []
    original = native_exchange.Exchange.__init__

    def init(self, *args):
        original(self, *args)
        function = self.function

        def counted(plan, t, h):
            made.append(t)
            return function(plan, t, h)
        self.function = counted
    monkeypatch.setattr(native_exchange.Exchange, "__init__", init)
    return made


@pytest.fixture
def python_path(monkeypatch):
    """Run the serial exchange in Python (``AUVTRACK_EXCHANGE=python``)."""
    def use() -> None:
        monkeypatch.setenv(native_exchange.ENVIRONMENT, "python")
    return use


def system(fmus, tmp_path, links=LINKS):
    return kit.system_folder(tmp_path / "sys", fmus,
                             kit.ssd(COMPONENTS, links, stop="2.0", unit_defs=UNITS))


def test_the_serial_exchange_steps_in_c_with_the_python_paths_results(fmus, tmp_path, steps_in_c,
                                                                      python_path):
    path = system(fmus, tmp_path)
    in_c = simulate(path, tmp_path / "c", parallel=())
    assert len(steps_in_c) == in_c.rows - 1 == 20  # every macro step
    steps_in_c.clear()
    python_path()
    in_python = simulate(path, tmp_path / "python", parallel=())
    assert steps_in_c == []
    assert in_c.results_path.read_bytes() == in_python.results_path.read_bytes()
    results = tmp_path / "c" / "results.csv"
    ro, gu = kit.column(results, "P.ro"), kit.column(results, "G.u")
    assert gu[-1] == pytest.approx(2 * ro[-1] * 0.017453292519943295 + 1)  # converted
    assert kit.column(results, "C.b_in")[-1] == 1 and kit.column(results, "P.io")[-1] > 0
    assert kit.column(results, "S.x")[-1] > 3.0  # the values did travel


def test_an_observer_of_some_columns_gets_them_current(fmus, tmp_path, steps_in_c):
    path = system(fmus, tmp_path)
    every = simulate(path, tmp_path / "all", parallel=())
    observed = ["S.x", "P.io", "G.u", "C.b_in"]  # outputs, and inputs (one converted)
    some = simulate(path, tmp_path / "some", parallel=(), record=observed)
    assert steps_in_c
    for name in observed:
        assert kit.column(some.results_path, name) == kit.column(every.results_path, name)


def test_an_integer_mapping_keeps_the_python_path(fmus, tmp_path, steps_in_c, python_path):
    imap = ('<ssc:IntegerMappingTransformation><ssc:MapEntry source="3" target="30"/>'
            '</ssc:IntegerMappingTransformation>')
    links = [kit.connection("Src.n", "P.ii", imap) if 'endConnector="ii"' in link
             else link for link in LINKS]
    path = system(fmus, tmp_path, links)
    mapped = simulate(path, tmp_path / "mapped", parallel=())
    assert steps_in_c == []
    assert kit.column(mapped.results_path, "P.ii")[0] == 30
    python_path()
    assert mapped.results_path.read_bytes() == simulate(
        path, tmp_path / "python", parallel=()).results_path.read_bytes()


def test_gauss_seidel_and_step_multiples_keep_the_python_path(fmus, tmp_path, steps_in_c):
    path = system(fmus, tmp_path)
    simulate(path, tmp_path / "gs", parallel=(), algorithm="gauss-seidel")
    simulate(path, tmp_path / "multiples", parallel=(), step_multiples={"I": 2})
    assert steps_in_c == []


def test_without_a_compiler_the_python_path_runs(fmus, tmp_path, steps_in_c, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    monkeypatch.setattr(native_exchange, "_loaded", [])
    path = system(fmus, tmp_path)
    results = simulate(path, tmp_path / "out", parallel=()).results_path.read_bytes()
    assert steps_in_c == []
    [failed] = (tmp_path / "cache" / "auvtrack" / "native").glob("exchange-*.failed")
    assert "false exited with 1" in failed.read_text()
    monkeypatch.setattr(native_exchange, "_loaded", [])
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.delenv("CC")
    assert results == simulate(path, tmp_path / "c", parallel=()).results_path.read_bytes()
    assert steps_in_c


# --- failing FMI calls: the fault matrix's FMU (test_master_faults) on the exchange's types

CONNECTORS = [(f"{t}_{d}", kind, family) for t, family in
              (("r", "Real"), ("i", "Integer"), ("b", "Boolean"))
              for d, kind in (("in", "input"), ("out", "output"))]
CALLS = [f"fmi2{d}{t}" for t in ("Real", "Integer", "Boolean") for d in ("Get", "Set")]


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    """F, the faulty FMU, each Real, Integer and Boolean output connected to its input."""
    def make(dest):
        fmu = fmu_kit.build_faulty(dest)
        comp = kit.component("F", "faulty", connectors=CONNECTORS)
        links = [kit.connection(f"F.{t}_out", f"F.{t}_in") for t in "rib"]
        ssd = kit.system_folder(dest / "sys", {"faulty": fmu}, kit.ssd([comp], links, stop="0.5"))
        return {"ssd": str(ssd)}
    return once(shared_folder(tmp_path_factory, "faulty_exchange_system"), make)["ssd"]


@pytest.mark.parametrize("function", CALLS + ["fmi2DoStep"])
@pytest.mark.parametrize("kind", ["error", "fatal", "discard"])
@pytest.mark.parametrize("path", ["C", "Python"])
def test_a_failed_call_reads_as_in_the_python_path(faulty, tmp_path, monkeypatch, steps_in_c,
                                                   python_path, function, kind, path):
    if path == "Python":
        python_path()
    monkeypatch.setenv("FAULTY_FMU", spec(function, kind))
    out = tmp_path / "out"
    with pytest.raises(MasterError) as e:
        simulate(faulty, out, parallel=(), warn=lambda w: None)
    text, kept = expected(function, kind, "serial")
    assert str(e.value).replace(str(out), "OUT") == (
        f"{text} (results up to t={kept!r} kept in OUT/results.incomplete.csv)")
    check_kept(out, kept, str(e.value))
    assert bool(steps_in_c) == (path == "C")


@pytest.mark.parametrize("path", ["C", "Python"])
def test_a_discarded_step_is_retried_after_the_c_step(faulty, tmp_path, monkeypatch, steps_in_c,
                                                      python_path, path):
    if path == "Python":
        python_path()
    monkeypatch.setenv("FAULTY_FMU", spec("fmi2DoStep", "discard"))
    r = simulate(faulty, tmp_path / "out", parallel=(), rollback=True)
    assert r.retried_steps == 1 and r.rows == 6
    assert kit.column(r.results_path, "F.r_out") == [round(0.1 * k, 10) for k in range(6)]
    assert bool(steps_in_c) == (path == "C")


def test_a_sessions_observer_without_columns_reads_every_slot_current(fmus, tmp_path, steps_in_c):
    """A run whose observer reads one column, then one whose observer names none: it may
    read any slot (master.output.recorder.Observer), so every slot is filled for it."""
    from master import Session

    class Rows:  # no ``columns``
        def __init__(self, slots):
            self.slots, self.rows = slots, []

        def observe(self, time, values):
            self.rows.append([values[s] for s in self.slots])

    class OneColumn(Rows):
        def __init__(self, column):
            super().__init__([column.slot])
            self.columns = (column,)

    path = system(fmus, tmp_path)
    with Session(path, record=["S.x", "G.u"]) as session:
        first = session.run()
        names = [c.name for c in session.columns]
        session.run(observer=OneColumn(session.columns[0]))
        rows = Rows([c.slot for c in session.columns])
        session.run(observer=rows)
    assert steps_in_c and sorted(names) == ["G.u", "S.x"]
    for j, name in enumerate(names):
        assert [r[j] for r in rows.rows] == list(first.columns[name])


def test_cc_may_be_a_command_line(fmus, tmp_path, steps_in_c, monkeypatch):
    """``$CC`` as build tools set it, e.g. ``ccache gcc``: a program and its arguments."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "env LC_ALL=C cc")
    monkeypatch.setattr(native_exchange, "_loaded", [])
    simulate(system(fmus, tmp_path), tmp_path / "out", parallel=())
    assert steps_in_c
    assert list((tmp_path / "cache" / "auvtrack" / "native").glob("exchange-*.so"))
