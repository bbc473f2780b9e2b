"""Initialization order, Jacobi and Gauss-Seidel, step multiples, rollback on discard."""
import mastertest_kit as kit
import pytest

from master import MasterError, simulate
from master.run.algorithm import step_order


def run(fmus, tmp_path, components, connections=(), stop="1.0", step="0.1", **kw):
    text = kit.ssd(components, connections, stop=stop, step=step)
    return simulate(kit.system_folder(tmp_path / "sys", fmus, text), tmp_path / "out", **kw)


CHAIN = ([kit.component("Src", "source", inline=[("c", "Real", "2.0")]),
          kit.component("I1", "integrator"), kit.component("I2", "integrator")],
         [kit.connection("Src.y", "I1.u"), kit.connection("I1.x", "I2.u")])


def test_gauss_seidel_chain_sees_this_steps_outputs(fmus, tmp_path):
    r = run(fmus, tmp_path, *CHAIN, algorithm="gauss-seidel")
    assert r.algorithm == "gauss-seidel" and r.order == ["Src", "I1", "I2"]
    x1 = [round(2.0 * 0.1 * k, 12) for k in range(11)]
    assert [round(v, 12) for v in kit.column(r.results_path, "I1.x")] == x1
    # I2 integrates the x1 that I1 produced in the same macro step (no Jacobi delay)
    x2, expected = 0.0, [0.0]
    for k in range(10):
        x2 += (k + 1) * 0.2 * 0.1
        expected.append(x2)
    assert kit.column(r.results_path, "I2.x") == pytest.approx(expected, abs=1e-12)
    assert kit.column(r.results_path, "I2.u") == kit.column(r.results_path, "I1.x")


def test_gauss_seidel_order_follows_the_data_flow_not_the_ssd(fmus, tmp_path):
    comps, conns = CHAIN
    r = run(fmus, tmp_path, [comps[2], comps[1], comps[0]], conns, algorithm="gauss-seidel")
    assert r.order == ["Src", "I1", "I2"] and r.components == ["I2", "I1", "Src"]


def test_step_order_breaks_cycles_by_ssd_order():
    # 0 -> 1 -> 2 -> 1 (cycle 1, 2), 3 -> 0; 4 alone
    assert step_order(5, [(0, 1), (1, 2), (2, 1), (3, 0)]) == [3, 0, 1, 2, 4]
    assert step_order(3, [(2, 1), (1, 0), (0, 2)]) == [0, 1, 2]  # one cycle: SSD order


def test_jacobi_and_gauss_seidel_agree_without_coupling_delay(fmus, tmp_path):
    comps = [kit.component("Src", "source", inline=[("c", "Real", "1.5")]), kit.component("I", "integrator")]
    a = run(fmus, tmp_path / "a", comps, [kit.connection("Src.y", "I.u")])
    b = run(fmus, tmp_path / "b", comps, [kit.connection("Src.y", "I.u")], algorithm="gauss-seidel")
    assert a.results_path.read_bytes() == b.results_path.read_bytes()


def test_initialization_follows_initial_unknowns_through_direct_feedthrough(fmus, tmp_path):
    # Src -> C1.u, C1.y = k u -> C2.u, C2.y -> G.u: three hops, settled in one pass
    comps = [kit.component("G", "gain"), kit.component("C2", "c", inline=[("k", "Real", "3")]),
             kit.component("C1", "c", inline=[("k", "Real", "2")]),
             kit.component("Src", "source", inline=[("c", "Real", "1.5")])]
    conns = [kit.connection("C2.y", "G.u"), kit.connection("C1.y", "C2.u"), kit.connection("Src.y", "C1.u")]
    r = run(fmus, tmp_path, comps, conns, stop="0.1")
    header, rows = kit.read_csv(r.results_path)
    row = dict(zip(header, rows[0]))
    assert (row["C1.y"], row["C2.y"], row["G.u"], row["G.y"]) == ("3.0", "9.0", "9.0", "18.0")


def test_converging_algebraic_loop_is_solved(fmus, tmp_path):
    # G.u = G.y = 0.5 u + 1 -> the fixed point u = 2
    comps = [kit.component("G", "gain", inline=[("k", "Real", "0.5"), ("b", "Real", "1")])]
    r = run(fmus, tmp_path, comps, [kit.connection("G.y", "G.u")], stop="0.1")
    assert kit.column(r.results_path, "G.u")[0] == pytest.approx(2.0, rel=1e-9)


def test_step_multiples(fmus, tmp_path):
    comps = [kit.component("Src", "source", inline=[("c", "Real", "1.0")]),
             kit.component("S", "stepper"), kit.component("I", "integrator")]
    conns = [kit.connection("Src.y", "S.u"), kit.connection("S.x", "I.u")]
    for algorithm in ("jacobi", "gauss-seidel"):
        r = run(fmus, tmp_path / algorithm, comps, conns, stop="0.5", algorithm=algorithm,
                step_multiples={"S": 2})
        # S steps at t = 0, 0.2, 0.4 over 0.2, 0.2, 0.1; its outputs appear when time catches up
        assert kit.column(r.results_path, "S.steps") == [0, 0, 1, 1, 2, 3]
        assert kit.column(r.results_path, "S.x") == pytest.approx([0, 0, 0.2, 0.2, 0.4, 0.5])
    with pytest.raises(MasterError, match=r"^--step-multiple 'Nope=2': no component 'Nope'$"):
        run(fmus, tmp_path / "x", comps, conns, step_multiples={"Nope": 2})


@pytest.mark.parametrize("kind", ["stepper", "c"])
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_discarded_step_is_rolled_back_and_retried_in_sub_steps(fmus, tmp_path, kind, algorithm):
    # max_step 0.03 < h = 0.1: every macro step is discarded, then done in 4 sub-steps
    # (every FMU must support FMU state: the input u is left unconnected and set to 1)
    comps = [kit.component("S", kind, inline=[("max_step", "Real", "0.03"), ("u", "Real", "1.0")])]
    r = run(fmus, tmp_path, comps, stop="0.3", algorithm=algorithm, rollback=True,
            warn=lambda w: None)
    assert r.retried_steps == 3
    assert kit.column(r.results_path, "S.x") == pytest.approx([0.0, 0.1, 0.2, 0.3], abs=1e-12)
    counter = "S.steps" if kind == "stepper" else "S.n"
    assert kit.column(r.results_path, counter) == [0, 4, 8, 12]  # the discarded attempts left no trace


def test_rollback_gives_up_after_bounded_halvings(fmus, tmp_path):
    comps = [kit.component("S", "c", inline=[("max_step", "Real", "0.001")])]
    with pytest.raises(MasterError, match=r"^component 'S': fmi2DoStep failed \(discard\) at t=0\.0 "
                                          r"\(step size 0\.0125\): step size 0\.0125 exceeds max_step 0\.001 "
                                          r"\(still discarded after rollback with 8 sub-steps\) "
                                          r"\(results up to t=0\.0 kept in .*results\.incomplete\.csv\)$"):
        run(fmus, tmp_path, comps, rollback=True, warn=lambda w: None)


def test_rollback_is_off_by_default(fmus, tmp_path):
    comps = [kit.component("S", "c", inline=[("max_step", "Real", "0.03")])]
    with pytest.raises(MasterError, match=r"fmi2DoStep failed \(discard\) at t=0\.0 \(step size 0\.1\): "
                                          r"step size 0\.1 exceeds max_step 0\.03 \(rollback is off\) "
                                          r"\(results up to"):
        run(fmus, tmp_path, comps, warn=lambda w: None)
