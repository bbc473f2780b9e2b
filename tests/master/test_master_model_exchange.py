"""FMI 2.0 Model Exchange FMUs in a co-simulation (issue 15): the master integrates Decay
(``fmu_kit.build_decay``: x' = -k x + u, a state event resetting x at a level, time
events sampling x) between communication points, beside co-simulation FMUs of FMI 2.0
(pythonfmu), FMI 1.0 (Ramp1) and FMI 3.0 (Types3), checked against analytic solutions:

* u constant (an FMI 2.0 source, c = U): between resets at n CYCLE,
  x = U/K + (X_RESET - U/K) exp(-K (t - n CYCLE)); an FMI 2.0 integrator fed x gives
  sum_k h x(t_k) (Jacobi) or sum_k h x(t_k+1) (Gauss-Seidel: Decay steps first);
* u held over each step (Ramp1's x_R = 1 + t/2, no event): the exact recurrence
  x_k+1 = u_k/K + (x_k - u_k/K) exp(-K h), u_k = x_R(t_k) (Jacobi) or x_R(t_k+1)
  (Gauss-Seidel).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import fmu_kit
import master
from master.errors import MasterError
from master.session import Session
from mastertest_kit import component, connection, solver_annotation, write_system

K, U, LEVEL, X_RESET, PERIOD = 2.0, 0.1, 0.5, 1.0, 0.25
CYCLE = math.log((X_RESET - U / K) / (LEVEL - U / K)) / K
H, STOP = 0.05, 3.0
D = [("u", "input", "Real"), ("x", "output", "Real"), ("sample", "output", "Real"),
     ("resets", "output", "Integer")]
SOLVER = solver_annotation("1e-10")


def decay(t):
    n = np.floor(t / CYCLE + 1e-12)
    return U / K + (X_RESET - U / K) * np.exp(-K * (t - n * CYCLE)), n


def conn(start: str, end: str) -> str:
    return connection(start, end, suppress=True)


def with_annotation(element: str, annotation: str) -> str:
    return element.replace("</ssd:Component>", annotation + "</ssd:Component>")


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("me_fmus")
    return {"Decay": fmu_kit.build_decay(folder), "Ramp1": fmu_kit.build_ramp1(folder),
            "Types3": fmu_kit.build_types3(folder)}


def write(folder, files: dict, components, connections, stop=STOP, step=H):
    return write_system(folder, files, components, connections, stop=stop, step=step)


@pytest.fixture
def decay_system(tmp_path, kit, fmus):
    def make(annotation: str = SOLVER, name: str = "sys"):
        return write(tmp_path / name, {"Decay.fmu": kit["Decay"], "source.fmu": fmus["source"],
                                       "integrator.fmu": fmus["integrator"]}, [
            component("S", "source", connectors=[("y", "output", "Real")],
                      inline=[("c", "Real", str(U))]),
            with_annotation(component("D", "", "Decay.fmu", connectors=D,
                                      inline=[("k", "Real", str(K))]), annotation),
            component("I", "integrator")], [conn("S.y", "D.u"), conn("D.x", "I.u")])
    return make


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_me_decay_events_beside_fmi2_cs_against_analytic(decay_system, algorithm):
    data = master.simulate(decay_system(), algorithm=algorithm, warn=lambda w: None).data
    t = data["time"]
    x, n = decay(t)
    # CVode at rtol 1e-10 through 8 resets and 12 samples: measured 1.9e-9
    assert np.abs(data["D.x"] - x).max() < 3e-8
    assert data["D.resets"].tolist() == n.tolist()
    sampled = np.floor(t / PERIOD + 1e-9) * PERIOD
    assert np.abs(data["D.sample"] - decay(sampled)[0]).max() < 3e-8
    held = x[:-1] if algorithm == "jacobi" else x[1:]
    assert np.abs(data["I.x"][1:] - np.cumsum(H * held)).max() < 3e-9


def test_me_default_solver_and_the_option_winning_over_the_annotation(decay_system):
    x = decay(np.arange(61) * H)[0]
    default = master.simulate(decay_system(""), warn=lambda w: None).data
    # CVode's default rtol 1e-6: the error grows with the resets, measured 9.9e-5
    assert 1e-6 < np.abs(default["D.x"] - x).max() < 3e-4
    annotated = decay_system(name="annotated")
    overridden = master.simulate(annotated, solvers=["D=cvode:rtol=1e-6"], warn=lambda w: None)
    np.testing.assert_array_equal(overridden.data["D.x"], default["D.x"])


def test_me_forward_euler_is_first_order(decay_system):
    # without events (level -1, period 100): x = U/K + (X_RESET - U/K) exp(-K t)
    t = np.arange(61) * H
    x = U / K + (X_RESET - U / K) * np.exp(-K * t)
    path = decay_system()

    def error(step):
        data = master.simulate(path, solvers=[f"D=euler:max-step={step}"], warn=lambda w: None,
                               parameters={"D.level": "-1", "D.period": "100"}).data
        return np.abs(data["D.x"] - x).max()
    coarse, fine = error(0.001), error(0.0001)
    assert 1e-4 < coarse < 1e-2 and 9 < coarse / fine < 11      # measured 6.6e-4, ratio 10


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_me_inputs_held_over_each_step_from_fmi1_and_fmi3(tmp_path, kit, algorithm):
    # Ramp1 (FMI 1.0) -> Decay (ME, no event) -> Types3 (FMI 3.0, x' = u)
    path = write(tmp_path / "held", {"Decay.fmu": kit["Decay"], "Ramp1.fmu": kit["Ramp1"],
                                     "Types3.fmu": kit["Types3"]}, [
        component("R", "", "Ramp1.fmu", connectors=[("x", "output", "Real")]),
        component("D", "", "Decay.fmu", connectors=D[:2], inline=[
            ("k", "Real", str(K)), ("level", "Real", "-1"), ("period", "Real", "100")]),
        component("T", "", "Types3.fmu", connectors=[("u", "input", "Real"),
                                                      ("x", "output", "Real")],
                  inline=[("k", "Real", "0"), ("x0", "Real", "0")])],
        [conn("R.x", "D.u"), conn("D.x", "T.u")], stop=1.0, step=0.1)
    data = master.simulate(path, algorithm=algorithm, solvers=["D=cvode:rtol=1e-10"],
                           warn=lambda w: None).data
    t = data["time"]
    u = 1 + 0.5 * (t[:-1] if algorithm == "jacobi" else t[1:])
    x = [X_RESET]
    for uk in u:
        x.append(uk / K + (x[-1] - uk / K) * math.exp(-K * 0.1))
    assert np.abs(data["D.x"] - x).max() < 1e-8                # measured 2e-10
    held = np.array(x[:-1] if algorithm == "jacobi" else x[1:])
    np.testing.assert_allclose(data["T.x"][1:], np.cumsum(0.1 * held), rtol=1e-8)


def test_me_in_a_session_runs_alike_twice(decay_system):
    with Session(decay_system()) as session:
        first, second = session.run(), session.run()
    for name in first.columns:
        np.testing.assert_array_equal(first.columns[name], second.columns[name], err_msg=name)
    assert first.columns["D.resets"][-1] == 8


@pytest.mark.parametrize("spec, message", [
    ("D=rk4", "--solver 'D=rk4': unknown solver 'rk4' (supported: cvode, euler)"),
    ("D=cvode:rtol=-1", "--solver 'D=cvode:rtol=-1': solver option rtol must be a positive "
                        "number (got '-1')"),
    ("D=cvode:order=2", "--solver 'D=cvode:order=2': unknown solver option 'order' "
                        "(supported: rtol, max-step)"),
    ("I=cvode", "--solver 'I=cvode': component 'I' is not a Model Exchange FMU (those here: D)"),
])
def test_solver_errors_are_one_line(decay_system, spec, message):
    with pytest.raises(MasterError) as e:
        master.simulate(decay_system(), solvers=[spec], warn=lambda w: None)
    assert str(e.value) == message


def test_me_integrated_in_a_worker_process_as_in_the_master(decay_system):
    path = decay_system()
    serial = master.simulate(path, parallel=(), warn=lambda w: None)
    remote = master.simulate(path, parallel=["D"], warn=lambda w: None)
    assert remote.parallel == ["D"] and serial.parallel == []
    for name, values in serial.data.items():
        np.testing.assert_array_equal(remote.data[name], values, err_msg=name)


@pytest.mark.parametrize("fmu, implementation, message", [
    ("Types3", "ModelExchange", "implementation 'ModelExchange': the FMU (FMI 3.0) has no "
                                "Model Exchange interface"),
    ("Decay", "CoSimulation", "implementation 'CoSimulation': the FMU has no co-simulation "
                              "interface"),
])
def test_the_ssd_implementation_is_checked_against_the_fmu(tmp_path, kit, fmu, implementation,
                                                           message):
    element = component("X", "", f"{fmu}.fmu", connectors=[("x", "output", "Real")])
    element = element.replace('<ssd:Component name="X"',
                              f'<ssd:Component name="X" implementation="{implementation}"')
    path = write(tmp_path / "impl", {f"{fmu}.fmu": kit[fmu]}, [element], [])
    with pytest.raises(MasterError) as e:
        master.simulate(path, warn=lambda w: None)
    assert str(e.value).endswith(f"{fmu}.fmu: {message}") and "\n" not in str(e.value)


def test_implementation_model_exchange_runs_an_me_fmu(decay_system, tmp_path):
    path = decay_system()
    text = path.read_text().replace('<ssd:Component name="D"',
                                    '<ssd:Component name="D" implementation="ModelExchange"')
    path.write_text(text)
    data = master.simulate(path, warn=lambda w: None).data
    assert data["D.resets"][-1] == 8


@pytest.mark.parametrize("variant, message", [
    # fmi2GetDerivatives fails inside CVode's right-hand side (called from C): the run
    # stops there with the FMU's failure, not with what CVode made of a stale buffer
    # (CVode's steps reach past t = 1 from 0.95 on)
    ("error", r"^component 'D': fmi2GetDerivatives failed \(error\) at t=0\.95 \(step size "
              r"0\.05\): fmi2GetDerivatives: refused after t = 1$"),
    # NaN derivatives: CVode's own failure, one line naming the component and the interval
    ("nan", r"^component 'D': CVode failed integrating from t=1\.0 to 1\.05: CVode error"),
])
@pytest.mark.parametrize("parallel", [(), ["D"]], ids=["serial", "worker"])
def test_me_failure_inside_the_solver_stops_the_run(tmp_path, fmus, variant, message, parallel):
    # the same message from a worker process (the worker's adapter says which call failed)
    fmu = fmu_kit.build_decay(tmp_path, variant)
    path = write(tmp_path / "sys", {"Decay.fmu": fmu, "source.fmu": fmus["source"]}, [
        component("S", "source", connectors=[("y", "output", "Real")],
                  inline=[("c", "Real", str(U))]),
        with_annotation(component("D", "", "Decay.fmu", connectors=D), SOLVER)],
        [conn("S.y", "D.u")])
    with pytest.raises(MasterError, match=message) as e:
        master.simulate(path, warn=lambda w: None, parallel=parallel)
    assert "\n" not in str(e.value)
