"""An FMU that asks to end the simulation (fmi2DoStep returns fmi2Discard, then
fmi2GetBooleanStatus(fmi2Terminated) is true), as the Reference FMU Stair does at t = 9: the
last row is the FMU's fmi2LastSuccessfulTime when every FMU reached it, as fmpy records it;
and the master's own status probes keep the FMU's answer out of the user's sight.

The FMUs: tests/c_fmu/ticker.c built to end at t = 0.5 (``ends``), inside a step
(``ends_inside``, t = 0.45) or without fmi2GetBooleanStatus (``ends_unasked``; and
``ends_unasked_stray``, whose "not supported" message comes without its environment, so
that fmpy's default logger prints it), the plain ticker, and tests/master/cfmu/mastertest_c.c (y = k u, x' = u) fed by a ticker."""
from __future__ import annotations

import logging
import shutil
from pathlib import Path

import fmpy
import fmu_kit
import numpy as np
import pytest
from mastertest_kit import component, connection, read_csv, ssd

from master import MasterError, simulate
from master.session import Session

C_MODEL = Path(__file__).resolve().parent / "cfmu"
TICKER = [("x", "output", "Real"), ("n", "output", "Integer")]
C_IN = [("u", "input", "Real"), ("y", "output", "Real"), ("x", "output", "Real")]
UNSUPPORTED = "FMI function not supported: fmi2GetBooleanStatus"


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    dest = tmp_path_factory.mktemp("ending_fmus")
    made = {v or "plain": fmu_kit.build_ticker(dest, v)
            for v in ("", "ends", "ends_inside", "ends_unasked", "ends_unasked_stray")}
    made["c"] = fmu_kit.compile_c_fmu(C_MODEL / "mastertest_c.c", C_MODEL / "modelDescription.xml",
                                      "mastertest_c", dest)
    made["types3"], made["types3_ends"] = (fmu_kit.build_types3(dest),
                                           fmu_kit.build_types3(dest, end_at=0.5))
    return made


def system(folder: Path, built, tickers: dict[str, str], fed: str | None = None) -> Path:
    """``folder`` with the tickers (component name -> variant) and, when ``fed`` names one
    of them, a C component whose input u it feeds with its x; 0..1 s at 0.1 s."""
    folder.mkdir()
    components, connections = [], []
    for name, variant in tickers.items():
        shutil.copy(built[variant], folder / f"{name}.fmu")
        components.append(component(name, "ticker", f"{name}.fmu", connectors=TICKER))
    if fed is not None:
        shutil.copy(built["c"], folder / "C.fmu")
        components.append(component("C", "c", "C.fmu", connectors=C_IN))
        connections.append(connection(f"{fed}.x", "C.u"))
    (folder / "SystemStructure.ssd").write_text(ssd(components, connections, stop="1.0", step="0.1"))
    return folder


def rows(result) -> dict[str, list[float]]:
    header, lines = read_csv(result.results_path)
    return {name: [float(r[i]) for r in lines] for i, name in enumerate(header)}


OPTIONS = {"jacobi": {"parallel": ()}, "gauss-seidel": {"algorithm": "gauss-seidel"},
           "ender in a worker": {"parallel": ["T"]}, "the other in a worker": {"parallel": ["P"]},
           "gauss-seidel, ender in a worker": {"algorithm": "gauss-seidel", "parallel": ["T"]},
           "rollback on": {"parallel": (), "rollback": True}}


@pytest.mark.parametrize("options", OPTIONS.values(), ids=OPTIONS.keys())
def test_the_last_row_is_the_end_of_the_step_every_fmu_reached(built, tmp_path, options):
    if options.get("parallel"):
        from master.workers.remote import available
        if available() is not None:
            pytest.skip(available())
    folder = system(tmp_path / "sys", built, {"T": "ends", "P": "plain"}, fed="T")
    r = simulate(folder, tmp_path / "out", warn=lambda m: None, **options)
    assert r.ended.startswith("component 'T' ended the simulation at t=0.5 (its fmi2DoStep "
                              "returned fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated)")
    assert r.end_time == 0.5 and Path(r.results_path).name == "results.csv"
    c = rows(r)
    assert c["time"] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert c["T.n"][-1] == 5 and c["T.x"][-1] == pytest.approx(1.0, abs=1e-12)  # the step it ended in
    # every row, the last included, is the row of the same system whose ticker goes on
    # (P stepped, C's input exchanged at t = 0.5)
    on = rows(simulate(system(tmp_path / "on", built, {"T": "plain", "P": "plain"}, fed="T"),
                       tmp_path / "out_on", warn=lambda m: None, **options))
    assert {name: column[:6] for name, column in on.items()} == c


def test_the_ending_fmu_alone_gives_fmpys_rows(built, tmp_path):
    """fmpy.simulate_fmu records a last row at the FMU's fmi2LastSuccessfulTime."""
    r = simulate(system(tmp_path / "sys", built, {"T": "ends"}), tmp_path / "out",
                 warn=lambda m: None)
    ours = rows(r)
    theirs = fmpy.simulate_fmu(built["ends"], stop_time=1.0, output_interval=0.1)
    times = [round(float(t), 12) for t in theirs["time"]]
    assert times[-1] == 0.5 and times[-2] == 0.4   # fmpy: 0.0 ... 0.5, the last its end time
    assert ours["time"] == times
    assert ours["T.n"] == [float(n) for n in theirs["n"]]
    assert np.allclose(ours["T.x"], theirs["x"], rtol=0, atol=1e-12)


@pytest.mark.parametrize("parallel", [(), ["F"]], ids=["in-process", "worker"])
def test_an_fmi3_fmu_that_ends_the_simulation_at_the_end_of_its_step(built, tmp_path, parallel):
    """FMI 3.0: fmi3DoStep's terminateSimulation and lastSuccessfulTime (Types3 built to end
    at t = 0.5), beside an FMI 2.0 ticker."""
    if parallel:
        from master.workers.remote import available
        if available() is not None:
            pytest.skip(available())
    results = {}
    for variant, fmu in (("ends", built["types3_ends"]), ("on", built["types3"])):
        folder = system(tmp_path / variant, built, {"P": "plain"})
        shutil.copy(fmu, folder / "F.fmu")
        types3 = component("F", "", "F.fmu", connectors=[("x", "output", "Real"),
                                                          ("count", "output", "Integer")])
        text = (folder / "SystemStructure.ssd").read_text()
        (folder / "SystemStructure.ssd").write_text(text.replace("</ssd:Elements>",
                                                                 types3 + "</ssd:Elements>"))
        results[variant] = simulate(folder, tmp_path / f"out_{variant}", warn=lambda m: None,
                                    parallel=parallel)
    ended = results["ends"]
    assert ended.ended == ("component 'F' ended the simulation at t=0.5 (its fmi3DoStep "
                           "returned terminateSimulation = true)")
    c, on = rows(ended), rows(results["on"])
    assert c["time"][-1] == 0.5 and c["F.count"][-1] == 5
    assert {name: column[:6] for name, column in on.items()} == c


def test_two_fmus_that_end_at_the_same_time(built, tmp_path):
    folder = system(tmp_path / "sys", built, {"T": "ends", "U": "ends"})
    r = simulate(folder, tmp_path / "out", warn=lambda m: None)
    assert r.ended.startswith("component 'T' ended the simulation at t=0.5")
    c = rows(r)
    assert c["time"][-1] == 0.5 and c["T.n"][-1] == c["U.n"][-1] == 5


@pytest.mark.parametrize("tickers, ender", [({"T": "ends_inside", "P": "plain"}, "T"),
                                            ({"T": "ends", "U": "ends_inside"}, "T")],
                         ids=["inside its step", "another stops inside the step"])
def test_a_time_that_not_every_fmu_reached_ends_at_the_steps_start(built, tmp_path, tickers, ender):
    """An FMU that ended inside the step (at 0.45 of 0.4 .. 0.5), or beside one that did:
    no time after 0.4 is shared by every FMU, so the rows end at the step's start."""
    r = simulate(system(tmp_path / "sys", built, tickers), tmp_path / "out", warn=lambda m: None)
    assert r.ended.startswith(f"component '{ender}' ended the simulation at t=0.4")
    c = rows(r)
    assert c["time"][-1] == 0.4 and c[f"{ender}.n"][-1] == 4


def test_a_session_runs_again_after_a_run_an_fmu_ended(built, tmp_path):
    folder = system(tmp_path / "sys", built, {"T": "ends", "P": "plain"}, fed="T")
    with Session(folder) as session:
        first, second = session.run(), session.run()
    for run in (first, second):
        assert run.ended.startswith("component 'T' ended the simulation at t=0.5")
        assert list(run.columns["time"]) == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
        assert run.columns["P.n"][-1] == 5 and run.columns["C.u"][-1] == run.columns["T.x"][-1]


@pytest.mark.parametrize("parallel", [(), ["T"]], ids=["in-process", "worker"])
def test_the_fmus_answer_to_the_masters_status_probe_is_absorbed(built, tmp_path, caplog,
                                                                  parallel):
    """ends_unasked does not implement fmi2GetBooleanStatus and says so in an error
    message: the user asked for no such call, so neither the logger nor the error shows it;
    the FMU's other messages (its discard) still reach both."""
    if parallel:
        from master.workers.remote import available
        if available() is not None:
            pytest.skip(available())
    folder = system(tmp_path / "sys", built, {"T": "ends_unasked", "P": "plain"})
    with caplog.at_level(logging.DEBUG, logger="master.fmu"):
        with pytest.raises(MasterError) as e:
            simulate(folder, tmp_path / "out", warn=lambda m: None, parallel=parallel)
    logged = [r.getMessage() for r in caplog.records if r.name == "master.fmu"]
    assert "T: the ticker ends the simulation at t = 0.5" in logged
    assert not [m for m in logged if UNSUPPORTED in m]
    assert str(e.value).startswith("component 'T': fmi2DoStep failed (discard) at t=0.4 "
                                   "(step size 0.1): the ticker ends the simulation at t = 0.5")
    assert UNSUPPORTED not in str(e.value)


def test_a_probe_message_without_environment_is_not_printed(built, tmp_path, capfd):
    """An FMU that logs its "not supported" answer without the componentEnvironment the
    master gave it: fmpy's default logger would print ``[ERROR] FMI function not supported:
    fmi2GetBooleanStatus`` to the user's terminal, though the user asked for no such call."""
    folder = system(tmp_path / "sys", built, {"T": "ends_unasked_stray", "P": "plain"})
    capfd.readouterr()
    with pytest.raises(MasterError, match="the ticker ends the simulation at t = 0.5"):
        simulate(folder, tmp_path / "out", warn=lambda m: None, parallel=())
    out, err = capfd.readouterr()
    assert UNSUPPORTED not in out + err
