"""The master on small pythonfmu systems: inputs, initialization, Jacobi stepping, recording."""
import gc
import shutil

import fmpy
import mastertest_kit as kit
import pytest
from fmpy.fmi1 import FMICallException

import master.fmi.model
from master import MasterError, SimulationResult, simulate


def chain_ssd(**kw) -> str:
    """Src (c = 2) -> I1 -> I2: two integrators in a row."""
    return kit.ssd([kit.component("Src", "source", inline=[("c", "Real", "2.0")]),
                    kit.component("I1", "integrator"), kit.component("I2", "integrator")],
                   [kit.connection("Src.y", "I1.u"), kit.connection("I1.x", "I2.u")], **kw)


def ns_steps(h: float, steps: int, start: float = 0.0) -> list[float]:
    """The master's doStep sizes t_{k+1} - t_k on its nanosecond clock."""
    t = [(round(start * 1e9) + k * round(h * 1e9)) / 1e9 for k in range(steps + 1)]
    return [b - a for a, b in zip(t, t[1:])]


def expected_chain(h: float, steps: int, c: float = 2.0):
    """The Jacobi sequence by hand: every FMU steps on the inputs of t_k."""
    x1, x2, u2 = [0.0], [0.0], 0.0
    for dt in ns_steps(h, steps):
        x1.append(x1[-1] + c * dt)
        x2.append(x2[-1] + u2 * dt)
        u2 = x1[-1]
    return x1, x2


def test_bare_ssd_runs_jacobi_chain_exactly(fmus, tmp_path):
    ssd = kit.system_folder(tmp_path / "sys", fmus, chain_ssd())
    r = simulate(ssd, tmp_path / "out")
    assert isinstance(r, SimulationResult)
    assert (r.steps, r.start_time, r.stop_time, r.step_size) == (10, 0.0, 1.0, 0.1)
    assert r.components == ["Src", "I1", "I2"]
    assert r.results_path == tmp_path / "out" / "results.csv"
    x1, x2 = expected_chain(0.1, 10)
    assert kit.column(r.results_path, "I1.x") == x1
    assert kit.column(r.results_path, "I2.x") == x2  # one step behind I1 (Jacobi delay)
    assert kit.column(r.results_path, "I2.u") == x1  # inputs hold the exchange at t
    assert kit.column(r.results_path, "I1.u") == [2.0] * 11
    assert r.wall_time_s > 0


def test_csv_layout_and_first_row(fmus, tmp_path):
    ssd = kit.system_folder(tmp_path / "sys", fmus, chain_ssd(start="1.0", stop="1.3"))
    r = simulate(ssd, tmp_path / "out")
    header, rows = kit.read_csv(r.results_path)
    assert header == ["time", "Src.y", "Src.n", "Src.flag", "I1.u", "I1.x", "I2.u", "I2.x"]
    assert r.columns == header
    assert [row[0] for row in rows] == ["1.0", "1.1", "1.2", "1.3"]     # nanosecond clock
    assert rows[0] == ["1.0", "2.0", "3", "1", "2.0", "0.0", "0.0", "0.0"]
    assert rows[1][2] == "4"  # Integer as int; Src.n counts steps
    text = r.results_path.read_text()
    assert text.endswith("\n") and "\r" not in text
    assert not list((tmp_path / "out").glob(".results-*"))


def test_rerun_is_byte_identical(fmus, tmp_path):
    ssd = kit.system_folder(tmp_path / "sys", fmus, chain_ssd(stop="2.0", step="0.01"))
    a = simulate(ssd, tmp_path / "a").results_path.read_bytes()
    b = simulate(ssd, tmp_path / "b").results_path.read_bytes()
    assert a == b and len(a.splitlines()) == 202


def test_initialization_propagates_through_feedthrough(fmus, tmp_path):
    # Src.y is known in initialization mode; G.y = k*u is computed on read. Two hops.
    text = kit.ssd([kit.component("Src", "source", inline=[("c", "Real", "3.0")]),
                    kit.component("G", "gain"), kit.component("I", "integrator")],
                   [kit.connection("G.y", "I.u"), kit.connection("Src.y", "G.u")], stop="0.2")
    r = simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out")
    header, rows = kit.read_csv(r.results_path)
    first = dict(zip(header, rows[0]))
    assert (first["G.u"], first["G.y"], first["I.u"]) == ("3.0", "6.0", "6.0")
    h = ns_steps(0.1, 2)
    assert kit.column(r.results_path, "I.x") == [0.0, 6.0 * h[0], 6.0 * h[0] + 6.0 * h[1]]


def test_initialization_that_never_settles_is_an_error(fmus, tmp_path):
    text = kit.ssd([kit.component("G", "gain", inline=[("k", "Real", "1"), ("b", "Real", "1")])],
                   [kit.connection("G.y", "G.u")])
    with pytest.raises(MasterError, match=r"^initialization: the algebraic loop G\.y -> G\.u -> G\.y "
                                          r"did not converge in 100 iterations$"):
        simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out")
    assert not (tmp_path / "out" / "results.csv").exists()


def test_integer_boolean_connections_and_untyped_connectors(fmus, tmp_path):
    text = kit.ssd([kit.component("Src", "source", typed=False, inline=[("flag0", "Boolean", "false")]),
                    kit.component("P", "probe", typed=False)],
                   [kit.connection("Src.n", "P.ii"), kit.connection("Src.flag", "P.bi"),
                    kit.connection("Src.y", "P.ri")], stop="0.3")
    r = simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out")
    n = kit.column(r.results_path, "Src.n")
    assert n == [3, 4, 5, 6]
    assert kit.column(r.results_path, "P.ii") == n
    io = kit.column(r.results_path, "P.io")
    assert io[0] == n[0] and io[1:] == n[:-1]  # outputs are read before inputs are set
    assert kit.column(r.results_path, "P.bi") == [0] * 4
    assert kit.column(r.results_path, "P.ri") == [1.0] * 4


def test_linear_transformation_is_applied(fmus, tmp_path):
    lt = '<ssc:LinearTransformation factor="3" offset="1"/>'
    text = kit.ssd([kit.component("Src", "source", inline=[("c", "Real", "2")]),
                    kit.component("G", "gain")], [kit.connection("Src.y", "G.u", lt)], stop="0.2")
    r = simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out")
    assert kit.column(r.results_path, "G.u") == [7.0] * 3
    assert kit.column(r.results_path, "G.y") == [14.0] * 3


def test_folder_and_ssp_archive_inputs_give_the_same_results(fmus, tmp_path):
    folder = tmp_path / "sys"
    (folder / "params").mkdir(parents=True)
    (folder / "fmus").mkdir()
    kit.ssv_file(folder / "params" / "src.ssv", [("c", "Real", "0.5")])
    text = kit.ssd([kit.component("Src", "source", "fmus/source.fmu", ssv=["params/src.ssv"]),
                    kit.component("I", "integrator", "fmus/integrator.fmu")],
                   [kit.connection("Src.y", "I.u")])
    (folder / "SystemStructure.ssd").write_text(text)
    for kind in ("source", "integrator"):
        shutil.copy(fmus[kind], folder / "fmus" / f"{kind}.fmu")
    before = kit.master_temp_dirs()
    by_folder = simulate(folder, tmp_path / "a").results_path.read_bytes()
    by_ssd = simulate(folder / "SystemStructure.ssd", tmp_path / "b").results_path.read_bytes()
    archive = kit.zip_folder(folder, tmp_path / "system.ssp")
    by_ssp = simulate(archive, tmp_path / "c").results_path.read_bytes()
    assert by_folder == by_ssd == by_ssp
    assert kit.column(tmp_path / "c" / "results.csv", "I.x")[-1] == pytest.approx(0.5)
    assert kit.master_temp_dirs() <= before  # the extracted archive and FMUs are gone


def test_each_fmu_file_is_extracted_once(fmus, tmp_path, monkeypatch):
    monkeypatch.setenv("AUVTRACK_FMU_CACHE", str(tmp_path / "extracted"))   # none yet
    calls = []
    real = master.fmi.model.fmpy.extract
    monkeypatch.setattr(master.fmi.model.fmpy, "extract", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    simulate(kit.system_folder(tmp_path / "sys", fmus, chain_ssd()), tmp_path / "out")
    assert len(calls) == 2  # source.fmu, integrator.fmu (used twice)


def test_experiment_arguments_override_the_ssd(fmus, tmp_path):
    ssd = kit.system_folder(tmp_path / "sys", fmus, chain_ssd())
    r = simulate(ssd, tmp_path / "out", start_time=0.5, stop_time=0.75, step_size=0.05)
    assert (r.steps, r.start_time, r.stop_time, r.step_size) == (5, 0.5, 0.75, 0.05)
    times = [row[0] for row in kit.read_csv(r.results_path)[1]]
    assert times == [repr(0.5 + k * 0.05) for k in range(6)]


def test_step_size_argument_when_the_ssd_has_none(fmus, tmp_path):
    ssd = kit.system_folder(tmp_path / "sys", fmus, chain_ssd(step=None))
    assert simulate(ssd, tmp_path / "out", step_size=0.25).steps == 4


def test_progress_bar_gets_total_and_every_step(fmus, tmp_path):
    events = []

    class Bar:
        def update(self, n):
            events.append(n)

        def close(self):
            events.append("closed")

    def factory(total):
        events.append(("total", total))
        return Bar()

    simulate(kit.system_folder(tmp_path / "sys", fmus, chain_ssd()), tmp_path / "out", progress=factory)
    assert events == [("total", 10)] + [1] * 10 + ["closed"]


def test_out_dir_is_created_and_old_results_replaced(fmus, tmp_path):
    ssd = kit.system_folder(tmp_path / "sys", fmus, chain_ssd())
    out = tmp_path / "deep" / "er" / "out"
    simulate(ssd, out)
    (out / "results.csv").write_text("old")
    simulate(ssd, out)
    assert (out / "results.csv").read_text().startswith("time,")
    assert sorted(p.name for p in out.iterdir()) == ["results.csv"]


def test_fmpy_default_logging_still_works_after_a_run(fmus, tmp_path, capsys):
    # fmpy's native log formatter has one process-wide target; a run must not leave it dangling
    simulate(kit.system_folder(tmp_path / "sys", fmus, chain_ssd()), tmp_path / "out")
    gc.collect()
    with pytest.raises(FMICallException):   # the step raises: fmi2Error, logged
        fmpy.simulate_fmu(fmus["integrator"], validate=False, stop_time=0.1,
                          output_interval=0.1, start_values={"fail_at": 0.0}, debug_logging=True)
    assert "integrator blew up at t=0.0" in capsys.readouterr().out
