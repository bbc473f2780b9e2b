"""Model Exchange FMUs of FMI 3.0 and FMI 1.0 in a co-simulation (issue 15): the master
integrates Bounce3 (``fmu_kit.build_bounce3``, FMI 3.0: a bouncing ball whose state is
the Float64 array s = (h, v), state events at the floor, time events every period, a
discrete Boolean input kick) and Tank1 (``fmu_kit.build_tank1``, FMI 1.0: a level
x' = q_in - c x that overflows at a level, sampled at time events), each beside FMI 2.0
co-simulation FMUs, against their analytic solutions:

* Bounce3, between events: h = h_n + v_n (t - t_n) - g (t - t_n)^2 / 2, v = v_n - g (t - t_n);
  at the floor v := -e v (at rest below 0.1 m/s); a kick adds kick_speed to v. Fed to an FMI
  2.0 integrator (y' = u): y = sum_k h s1(t_k) (Jacobi) or sum_k h s1(t_k+1) (Gauss-Seidel).
* Tank1 with a constant q_in = Q from an FMI 2.0 source: between overflows
  x = Q/c + (x_n - Q/c) exp(-c (t - t_n)), from 0 to the first overflow at ln 4 s, then every
  ln 3 s (from drain_to 0.5 to high 1.5, Q/c = 2); sample = x at each multiple of 0.3 s.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import fmu_kit
import master
from master.errors import MasterError
from master.session import Session
from mastertest_kit import component, connection, with_solver, write_system

G, E, H0, KICK_SPEED, REST_SPEED, PERIOD = 9.81, 0.7, 1.0, 3.0, 0.1, 0.25
Q, C, HIGH, DRAIN_TO, SAMPLE_PERIOD = 2.0, 1.0, 1.5, 0.5, 0.3
H, STOP = 0.05, 3.0
B = [("s[1]", "output", "Real"), ("s[2]", "output", "Real"), ("bounces", "output", "Integer"),
     ("ticks", "output", "Integer"), ("phase", "output", "String"),
     ("kick", "input", "Boolean")]
T = [("q_in", "input", "Real"), ("x", "output", "Real"), ("sample", "output", "Real"),
     ("overflows", "output", "Integer")]


def ball(t_end: float, kick_at: float | None = None):
    """(h, v, bounces) of the ball at ``t_end``, from its events in closed form."""
    t, h, v, n, resting, kicked = 0.0, H0, 0.0, 0, False, kick_at is None
    while True:
        impact = math.inf if resting else t + (v + math.sqrt(v * v + 2 * G * h)) / G
        kick = math.inf if kicked else kick_at
        nxt = min(impact, kick)
        if nxt > t_end:
            dt = t_end - t
            return (0.0, 0.0, n) if resting else (h + v * dt - G * dt * dt / 2, v - G * dt, n)
        dt = nxt - t
        if nxt == kick:
            if not resting:
                h, v = h + v * dt - G * dt * dt / 2, v - G * dt
            v, resting, kicked = v + KICK_SPEED, False, True
        else:
            h, v, n = 0.0, -E * (v - G * dt), n + 1
            if abs(v) < REST_SPEED:
                resting, v = True, 0.0
        t = nxt


def tank(t):
    """(x, overflows) of the tank at times ``t`` (q_in = Q from the start)."""
    first = math.log(Q / C / (Q / C - HIGH)) / C
    cycle = math.log((Q / C - DRAIN_TO) / (Q / C - HIGH)) / C
    n = np.where(t < first, 0, 1 + np.floor((t - first) / cycle + 1e-12))
    start, x_n = np.where(n == 0, 0.0, first + (n - 1) * cycle), np.where(n == 0, 0.0, DRAIN_TO)
    return Q / C + (x_n - Q / C) * np.exp(-C * (t - start)), n


def conn(start: str, end: str) -> str:
    return connection(start, end, suppress=True)


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("me_versions")
    return {"Bounce3": fmu_kit.build_bounce3(folder), "Tank1": fmu_kit.build_tank1(folder)}


def write(folder, files: dict, components, connections, stop=STOP, step=H):
    return write_system(folder, files, components, connections, stop=stop, step=step)


def ball_system(tmp_path, kit, fmus, name="ball", extra=(), extra_files=None):
    element = with_solver(component("B", "", "Bounce3.fmu", connectors=B))
    return write(tmp_path / name, {"Bounce3.fmu": kit["Bounce3"],
                                   "integrator.fmu": fmus["integrator"], **(extra_files or {})},
                 [element, component("I", "integrator"), *extra], [conn("B.s[1]", "I.u")])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi3_me_ball_with_a_kick_beside_fmi2_cs_against_analytic(tmp_path, kit, fmus,
                                                                   algorithm):
    events = tmp_path / "kick.toml"
    events.write_text('[[event]]\ntime = 1.0\nset = { "B.kick" = true }\n')
    data = master.simulate(ball_system(tmp_path, kit, fmus), algorithm=algorithm,
                           events=events, warn=lambda w: None).data
    t = data["time"]
    want = np.array([ball(tk, kick_at=1.0) for tk in t])
    # CVode at rtol 1e-10, events located by its root finding: measured 4.9e-9 m, 1.6e-7 m/s
    assert np.abs(data["B.s[1]"] - want[:, 0]).max() < 5e-8
    assert np.abs(data["B.s[2]"] - want[:, 1]).max() < 2e-6
    np.testing.assert_array_equal(data["B.bounces"], want[:, 2])
    np.testing.assert_array_equal(data["B.ticks"], np.floor(t / PERIOD + 1e-9))  # time events
    phase = np.where(want[:, 1] > 0, "rising", "falling")
    phase[(want[:, 0] == 0) & (want[:, 1] == 0)] = "resting"
    np.testing.assert_array_equal(data["B.phase"], phase)
    assert set(phase) == {"rising", "falling", "resting"}
    held = want[:-1, 0] if algorithm == "jacobi" else want[1:, 0]
    np.testing.assert_allclose(data["I.x"][1:], np.cumsum(H * held), atol=1e-8)


def test_fmi3_me_ball_against_fmpy_simulate_fmu(tmp_path, kit, fmus):
    import fmpy

    ours = master.simulate(ball_system(tmp_path, kit, fmus), warn=lambda w: None).data
    theirs = fmpy.simulate_fmu(kit["Bounce3"], stop_time=STOP, output_interval=H,
                               relative_tolerance=1e-10, output=["s", "bounces"])
    # fmpy records a row before and after each event too: compare at the communication
    # points (the last row of each time)
    last = np.append(np.diff(theirs["time"]) > 0, True)
    grid = np.isclose(theirs["time"] / H, np.round(theirs["time"] / H), rtol=0, atol=1e-9)
    rows = last & grid
    np.testing.assert_allclose(theirs["time"][rows], ours["time"], rtol=0, atol=1e-12)
    assert np.abs(theirs["s"][rows][:, 0] - ours["B.s[1]"]).max() < 5e-10   # measured 2.0e-11
    np.testing.assert_array_equal(theirs["bounces"][rows], ours["B.bounces"])


def test_fmi3_me_ball_rolled_back_with_its_fmu_state(tmp_path, kit, fmus):
    # a stepper that discards steps over 0.03 s makes every macro step roll back; Bounce3
    # is restored with fmi3SetFMUState and integrated again in sub-steps
    element = with_solver(component("B", "", "Bounce3.fmu", connectors=B))
    path = write(tmp_path / "rollback", {"Bounce3.fmu": kit["Bounce3"],
                                         "stepper.fmu": fmus["stepper"]},
                 [element, component("S", "stepper", inline=[("max_step", "Real", "0.03")])], [])
    result = master.simulate(path, rollback=True, warn=lambda w: None)
    data = result.data
    want = np.array([ball(tk) for tk in data["time"]])
    assert result.retried_steps == len(data["time"]) - 1
    assert np.abs(data["B.s[1]"] - want[:, 0]).max() < 2e-7   # measured 1.9e-8
    np.testing.assert_array_equal(data["B.bounces"], want[:, 2])


@pytest.fixture
def tank_system(tmp_path, kit, fmus):
    def make(name="tank", inline=()):
        element = with_solver(component("T", "", "Tank1.fmu", connectors=T,
                                        inline=list(inline)))
        return write(tmp_path / name, {"Tank1.fmu": kit["Tank1"], "source.fmu": fmus["source"]}, [
            component("S", "source", connectors=[("y", "output", "Real")],
                      inline=[("c", "Real", str(Q))]), element], [conn("S.y", "T.q_in")],
            stop=5.0, step=0.1)
    return make


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi1_me_tank_beside_fmi2_cs_against_analytic(tank_system, algorithm):
    data = master.simulate(tank_system(), algorithm=algorithm, warn=lambda w: None).data
    t = data["time"]
    x, n = tank(t)
    assert np.abs(data["T.x"] - x).max() < 2e-8     # measured 2.0e-9
    np.testing.assert_array_equal(data["T.overflows"], n)
    assert n[-1] == 4
    sampled = np.floor(t / SAMPLE_PERIOD + 1e-9) * SAMPLE_PERIOD
    assert np.abs(data["T.sample"] - tank(sampled)[0]).max() < 2e-8  # measured 2.0e-9


def test_fmi1_me_in_a_session_runs_alike_twice(tank_system):
    with Session(tank_system()) as session:   # FMI 1.0 ME has no reset: a new instance
        first, second = session.run(), session.run()
    for name in first.columns:
        np.testing.assert_array_equal(first.columns[name], second.columns[name], err_msg=name)
    assert first.columns["T.overflows"][-1] == 4


@pytest.mark.parametrize("inline, message", [
    ([("period", "Real", "-1")], r"^component 'T': fmiInitialize failed \(error\) at t=0\.0 \(during initialization\): "
      r".*period = -1"),
])
def test_fmi1_me_failures_name_the_fmi1_function(tank_system, inline, message):
    with pytest.raises(MasterError, match=message):
        master.simulate(tank_system(inline=inline), warn=lambda w: None)


def test_fmi3_me_failures_name_the_fmi3_function(tmp_path, kit, fmus):
    path = ball_system(tmp_path, kit, fmus)
    with pytest.raises(MasterError, match=r"^component 'B': fmi3ExitInitializationMode failed "
                                          r"\(error\) at t=0\.0 \(during initialization\): "
                                          r".*g = -1"):
        master.simulate(path, parameters={"B.g": "-1"}, warn=lambda w: None)


def test_fmi3_me_ball_in_a_worker_process_as_in_the_master(tmp_path, kit, fmus):
    # integrated in the worker, rolled back there with its FMU state, kicked by an event
    events = tmp_path / "kick.toml"
    events.write_text('[[event]]\ntime = 1.0\nset = { "B.kick" = true }\n')
    element = with_solver(component("B", "", "Bounce3.fmu", connectors=B))
    path = write(tmp_path / "remote", {"Bounce3.fmu": kit["Bounce3"],
                                       "stepper.fmu": fmus["stepper"]},
                 [element, component("S", "stepper", inline=[("max_step", "Real", "0.03")])], [])
    options = dict(rollback=True, events=events, warn=lambda w: None)
    serial = master.simulate(path, parallel=(), **options)
    remote = master.simulate(path, parallel=["B"], **options)
    assert remote.parallel == ["B"] and remote.retried_steps == serial.retried_steps == 60
    for name, values in serial.data.items():
        np.testing.assert_array_equal(remote.data[name], values, err_msg=name)


def test_fmi1_me_tank_in_a_worker_process_as_in_the_master(tank_system):
    path = tank_system()
    serial = master.simulate(path, parallel=(), warn=lambda w: None)
    remote = master.simulate(path, parallel=["T"], warn=lambda w: None)
    assert remote.parallel == ["T"]
    for name, values in serial.data.items():
        np.testing.assert_array_equal(remote.data[name], values, err_msg=name)
