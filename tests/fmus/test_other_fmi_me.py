"""Model Exchange FMUs of FMI 3.0 and FMI 1.0, hand-written in C from the standards
(tests/c_fmu/me3/bounce3.c, tests/c_fmu/me1/tank1.c; fmu_kit compiles them against fmpy's
copies of the standards' headers), each checked against its analytic solution when fmpy
runs it (``fmpy.simulate_fmu``: CVode, rtol 1e-10) and when fmpy's classes are called one by
one, as an importer calls them (``FMU3Model``, ``FMU1Model``, with fmpy's ``CVodeSolver``):

* Bounce3, FMI 3.0: a bouncing ball, the Float64[2] state s = (h, v); state events (the
  bounces, the apexes), time events (ticks), a discrete input (kick) set in Event Mode, a
  String output (phase), the FMU state;
* Tank1, FMI 1.0: x' = q_in - c x, an overflow at high (a state event, x := drain_to) and a
  sampled output (time events, from fmiInitialize on).

What fmpy 0.3.32 does with them that a strict FMU notices is pinned here (each such test
says so and fails when fmpy changes): ``CVodeSolver.g`` sets the discrete inputs in
Continuous-Time Mode, ``Recorder`` leaves String outputs out, ``simulateME`` never calls an
FMI 1.0 FMU's fmiCompletedIntegratorStep.
"""
from __future__ import annotations

import ctypes
import math

import fmpy
import fmpy.validation
import numpy as np
import pytest
from shared import unzip
from fmpy.fmi1 import (FMICallException, FMU1Model, fmi1CallbackAllocateMemoryTYPE,
                       fmi1CallbackFreeMemoryTYPE, fmi1CallbackFunctions,
                       fmi1CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, FMU3ScheduledExecution, FMU3Slave
from fmpy.simulation import Input
from fmpy.sundials import CVodeSolver

from fmu_kit import build_bounce3, build_tank1


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("other_me")
    built = {"Bounce3": build_bounce3(folder), "Tank1": build_tank1(folder)}
    return {name: (fmu, fmpy.extract(str(fmu), unzipdir=folder / name))
            for name, fmu in built.items()}


def test_each_is_valid_model_exchange_only(fmus):
    for name, version in (("Bounce3", "3.0"), ("Tank1", "1.0")):
        fmu = str(fmus[name][0])
        assert fmpy.validation.validate_fmu(fmu) == [], name
        md = fmpy.read_model_description(fmu, validate=True)
        assert (md.fmiVersion, md.coSimulation, md.modelExchange.modelIdentifier) == \
            (version, None, name)
        assert (md.numberOfContinuousStates, md.numberOfEventIndicators) == \
            ((2, 2) if name == "Bounce3" else (1, 1))


# -- Bounce3, FMI 3.0 ------------------------------------------------------------------------

G, E, H0, V0, PERIOD, REST = 9.81, 0.7, 1.0, 1.0, 0.25, 0.1     # REST: bounce3.c's REST_SPEED


def flights(t0, h0, v0, g=G, e=E):
    """The ball from (t0, h0, v0) on: the starts (t_n, h_n, v_n, g_n) of its flights, the last
    one at rest (0, 0, 0), and the bounce times."""
    starts, bounces = [(t0, h0, v0, g)], []
    w = math.sqrt(v0 ** 2 + 2 * g * h0)       # the speed at each impact is that of the launch
    t = t0 + (v0 + w) / g
    while True:
        bounces.append(t)
        w *= e
        if w < REST:
            return starts + [(t, 0.0, 0.0, 0.0)], bounces
        starts.append((t, 0.0, w, g))
        t += 2 * w / g


def ball(t, starts):
    """(h, v, phase) at times t, between events: the analytic solution."""
    t = np.asarray(t, dtype=float)
    t_n, h_n, v_n, g_n = map(np.array, zip(*starts))
    n = np.searchsorted(t_n, t, side="right") - 1
    dt = t - t_n[n]
    v = v_n[n] - g_n[n] * dt
    phase = np.where(g_n[n] == 0.0, "resting", np.where(v > 0.0, "rising", "falling"))
    return h_n[n] + v_n[n] * dt - g_n[n] * dt ** 2 / 2, v, phase


def count(bounces, t):
    return np.searchsorted(bounces, t, side="right").tolist()


def test_bounce3_in_simulate_fmu_is_the_analytic_ball(fmus):
    fmu = str(fmus["Bounce3"][0])
    starts, bounces = flights(0.0, H0, V0)
    assert len(bounces) == 11 and bounces[-1] < 2.7        # then at rest, to the end
    grid = fmpy.simulate_fmu(fmu, stop_time=3.5, output_interval=0.05,
                             relative_tolerance=1e-10, start_values={"v0": V0},
                             record_events=False, output=["s", "bounces", "ticks", "phase"])
    t = grid["time"]
    assert len(t) == 71 and np.allclose(t, 0.05 * np.arange(71))
    h, v, _ = ball(t, starts)
    # CVode's global error (rtol 1e-10, atol 1e-10 x the nominals 1) moves the bounce times
    # by up to 2.3e-8 s (below), and v after a bounce by (1 + e) g times that: measured
    # 5.5e-9 in h, 2.0e-7 in v (the grid is at least 4e-4 s from any bounce)
    assert np.abs(grid["s"][:, 0] - h).max() < 2e-8
    assert np.abs(grid["s"][:, 1] - v).max() < 1e-6
    assert grid["bounces"].tolist() == count(bounces, t)
    assert grid["ticks"].tolist() == np.floor(t / PERIOD + 1e-9).astype(int).tolist()
    assert (grid["s"][t > 2.7] == 0.0).all()               # at rest: exactly
    assert (grid.dtype["bounces"], grid.dtype["ticks"]) == (np.int8, np.uint16)
    # fmpy's Recorder makes columns for the numeric and Boolean types only: it leaves the
    # String phase out without a word (the by-hand tests below read it)
    assert "phase" not in grid.dtype.names, "fmpy now records Strings: check phase here"

    events = fmpy.simulate_fmu(fmu, stop_time=3.5, output_interval=0.05,
                               relative_tolerance=1e-10, start_values={"v0": V0},
                               output=["s", "bounces"])
    jumps = np.flatnonzero(np.diff(events["bounces"]))
    assert len(jumps) == 11
    at = events["time"][jumps]
    assert np.array_equal(at, events["time"][jumps + 1])   # a row before, a row after
    assert np.abs(at - bounces).max() < 1e-7               # measured 2.3e-8
    before, after = events["s"][jumps], events["s"][jumps + 1]
    assert np.abs(before[:, 0]).max() < 1e-12              # the root: h measured 4.4e-14
    speeds = np.sqrt(V0 ** 2 + 2 * G * H0) * E ** np.arange(11)
    assert np.abs(-before[:, 1] - speeds).max() < 1e-7     # impact speeds: 2.8e-8
    assert (after[:, 0] == 0.0).all()
    assert after[:-1, 1].tolist() == (-E * before[:-1, 1]).tolist()    # v := -e v, exactly
    assert after[-1, 1] == 0.0 and -E * before[-1, 1] < REST           # the last: at rest
    # the apexes are state events too (v = 0): a row pair each, at the analytic heights
    pairs = np.flatnonzero(np.diff(events["time"]) == 0)
    apex = [j for j in pairs if j not in set(jumps)
            and abs(events["time"][j] / PERIOD - round(events["time"][j] / PERIOD)) > 1e-6]
    heights = [h0 + v0 ** 2 / (2 * G) for _, h0, v0, _ in starts[:-1]]
    assert len(apex) == len(heights) == 11
    assert np.abs(events["s"][apex, 0] - heights).max() < 1e-8         # measured 1.3e-9
    assert np.abs(events["s"][apex, 1]).max() < 1e-12                   # the root: 2.8e-13


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_bounce3_kick_in_simulate_fmu_is_refused_by_fmpy(fmus):
    """fmpy's CVodeSolver.g calls Input.apply(t) with the discrete inputs too, in
    Continuous-Time Mode, where FMI 3.0 allows continuous inputs only: Bounce3 refuses kick
    there (fmi3Error), the exception is lost in the ctypes callback, and CVode's root finding
    fails. The kick is checked by hand below."""
    signal = np.array([(0.0, False), (3.0, False), (3.0, True), (3.5, True)],
                      dtype=[("time", float), ("kick", np.bool_)])
    messages = []
    with pytest.raises(RuntimeError, match="rootfinding"):
        # an unzipped folder: fmpy leaves its own extraction behind when it raises
        fmpy.simulate_fmu(unzip(fmus["Bounce3"][0]), stop_time=3.5, output_interval=0.05,
                          relative_tolerance=1e-10, input=signal,
                          logger=lambda env, status, category, text: messages.append(text))
    assert b"fmi3SetBoolean: kick cannot be set in Continuous-Time Mode" in messages, \
        "fmpy now sets discrete inputs in Event Mode only: test kick in simulate_fmu"


class Ball:
    """Bounce3 driven as a Model Exchange importer drives it: fmpy's FMU3Model, the states
    integrated by fmpy's CVodeSolver, fmi3CompletedIntegratorStep after each step, Event
    Mode at the state events, the time events (nextEventTime) and where kick is set (there,
    in Event Mode). ``rows``: (t, h, v, bounces, ticks, phase) at t = 0, grid, 2 grid, ...;
    ``events``: the same after each event."""

    def __init__(self, fmus, start=None, name="ball"):
        fmu, unzipped = fmus["Bounce3"]
        self.md = md = fmpy.read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.model = FMU3Model(guid=md.guid, modelIdentifier="Bounce3",
                               unzipDirectory=unzipped, instanceName=name)
        self.log = []
        self.model.instantiate(logMessage=lambda env, status, category, text:
                               self.log.append(text.decode()))
        kinds = {v.name: v.type for v in md.modelVariables}
        for key, value in (start or {}).items():
            getattr(self.model, "set" + kinds[key])([self.vr[key]], [value])
        self.model.enterInitializationMode(startTime=0.0)
        self.model.exitInitializationMode()
        self.t, self.next_event = 0.0, self.event_iteration()
        self.model.enterContinuousTimeMode()
        m = self.model
        self.solver = CVodeSolver(nx=2, nz=2, get_x=m.getContinuousStates,
                                  set_x=m.setContinuousStates,
                                  get_dx=m.getContinuousStateDerivatives,
                                  get_z=m.getEventIndicators,
                                  get_nominals=m.getNominalsOfContinuousStates,
                                  set_time=m.setTime, input=Input(m, md, None),
                                  startTime=0.0, maxStep=0.05, relativeTolerance=1e-10)
        self.rows, self.events = [self.snapshot()], []

    def event_iteration(self) -> float:
        while True:
            update, terminate, _, _, defined, next_time = self.model.updateDiscreteStates()
            assert not terminate
            if not update:
                return next_time if defined else math.inf

    def snapshot(self):
        m, vr = self.model, self.vr
        return (self.t, *m.getFloat64([vr["s"]], nValues=2), m.getInt8([vr["bounces"]])[0],
                m.getUInt16([vr["ticks"]])[0], m.getString([vr["phase"]])[0])

    def run(self, stop, grid=0.05, kick_at=math.inf):
        close = 1e-9
        assert kick_at >= self.t
        while stop - self.t > close:
            next_grid = (math.floor(self.t / grid + close) + 1) * grid
            goal = min(next_grid, self.next_event, kick_at, stop)
            if goal - self.t > close:
                state_event, _, self.t = self.solver.step(self.t, goal)
            else:                   # closer than that, CVode refuses to step
                state_event, self.t = False, goal
            self.model.setTime(self.t)      # CVode's last call may have been later
            assert self.model.completedIntegratorStep() == (False, False)
            kick = abs(self.t - kick_at) <= close
            if state_event or self.next_event - self.t <= close or kick:
                self.model.enterEventMode()
                if kick:
                    self.model.setBoolean([self.vr["kick"]], [True])
                    kick_at = math.inf
                self.next_event = self.event_iteration()
                self.model.enterContinuousTimeMode()
                self.solver.reset(self.t)
                self.events.append(self.snapshot())
            if abs(self.t - next_grid) <= close or abs(self.t - stop) <= close:
                self.rows.append(self.snapshot())

    def close(self):
        self.model.terminate()
        self.model.freeInstance()


def test_bounce3_by_hand_kicked_from_rest(fmus):
    run = Ball(fmus, start={"v0": V0, "kick_speed": 2.0})
    run.run(3.0)
    assert run.rows[-1][1:] == (0.0, 0.0, 11, 12, "resting")
    run.run(6.0, kick_at=3.01)
    assert run.log == []
    rows = run.rows
    t = np.array([r[0] for r in rows])
    assert len(t) == 121 and np.allclose(t, 0.05 * np.arange(121))
    first, bounces = flights(0.0, H0, V0)
    kicked, more = flights(3.01, 0.0, 2.0)                 # kick_speed (Float32) 2 exactly
    assert len(more) == 9 and more[-1] < 6.0
    h, v, phase = ball(t, first + kicked)
    assert np.abs(np.array([r[1] for r in rows]) - h).max() < 2e-8     # measured 5.5e-9
    assert np.abs(np.array([r[2] for r in rows]) - v).max() < 1e-6     # measured 2.0e-7
    assert [r[3] for r in rows] == count(bounces + more, t)            # 11, then 20
    assert rows[-1][3] == 20
    assert [r[4] for r in rows] == np.floor(t / PERIOD + 1e-9).astype(int).tolist()
    assert [r[5] for r in rows] == phase.tolist()
    assert {r[5] for r in rows} == {"rising", "falling", "resting"}
    kick = [e for e in run.events if abs(e[0] - 3.01) < 1e-12]
    assert kick == [(3.01, 0.0, 2.0, 11, 12, "rising")]    # v += kick_speed at that event
    run.close()


def test_bounce3_fmu_state_restores_it_exactly(fmus):
    run = Ball(fmus, start={"v0": V0})
    run.run(1.0)
    state = run.model.getFMUState()
    saved, at_1 = (run.t, run.next_event), run.snapshot()
    run.solver.reset(run.t)                # both passes from 1.0 with a fresh CVode
    n, m = len(run.rows), len(run.events)
    run.run(2.0)
    first, events = run.rows[n:], run.events[m:]
    assert first[-1][3] > at_1[3] and events      # bounced on the way
    run.model.setFMUState(state)
    run.t, run.next_event = saved
    assert run.snapshot() == at_1
    run.solver.reset(run.t)
    run.run(2.0)
    assert run.rows[n + len(first):] == first     # the same, to the last bit
    assert run.events[m + len(events):] == events
    run.model.freeFMUState(state)
    run.close()


def test_bounce3_errors(fmus):
    fmu, unzipped = fmus["Bounce3"]
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    log = []

    def logger(env, status, category, text):
        log.append((status, text.decode()))

    def make(cls, guid=md.guid):
        return cls(guid=guid, modelIdentifier="Bounce3", unzipDirectory=unzipped)

    with pytest.raises(Exception, match="Failed to instantiate"):
        make(FMU3Model, "{00000000-0000-0000-0000-000000000000}").instantiate(logMessage=logger)
    assert log[-1][0] == 3 and "wrong instantiation token" in log[-1][1]
    for cls in (FMU3Slave, FMU3ScheduledExecution):
        with pytest.raises(Exception, match="Failed to instantiate"):
            make(cls).instantiate(logMessage=logger)
        assert "Bounce3 is Model Exchange only" in log[-1][1]

    model = make(FMU3Model)
    model.instantiate(logMessage=logger)
    del log[:]

    def refused(call, *args, **kwargs):
        with pytest.raises(FMICallException, match="status 3"):
            call(*args, **kwargs)
        return log[-1][1]

    assert refused(model.updateDiscreteStates) == \
        "fmi3UpdateDiscreteStates: not allowed in Instantiated"
    assert "not allowed" in refused(model.enterContinuousTimeMode)
    assert "not allowed" in refused(model.setTime, 0.0)
    assert "not a variable of this type" in refused(model.getFloat64, [99])
    assert "not a variable of this type" in refused(model.getFloat64, [vr["bounces"]])
    assert "not a variable of this type" in refused(model.getInt32, [vr["bounces"]])
    assert "not nValues = 1" in refused(model.getFloat64, [vr["s"]])   # an array of 2
    assert model.getFloat64([vr["s"], vr["g"]], nValues=3) == [1.0, 0.0, 9.81]
    assert "not finite" in refused(model.setFloat64, [vr["g"]], [math.inf])
    assert "not finite" in refused(model.setFloat32, [vr["kick_speed"]], [math.nan])
    assert "cannot be set" in refused(model.setInt8, [vr["bounces"]], [1])
    assert "cannot be set" in refused(model.setFloat64, [vr["s"]], [1.0, 2.0])
    assert (model.getInt8([vr["bounces"]]), model.getString([vr["phase"]])) == ([0], ["falling"])
    model.setFloat64([vr["e"]], [1.5])
    model.enterInitializationMode(startTime=0.0)
    assert "0 <= e <= 1" in refused(model.exitInitializationMode)
    model.setFloat64([vr["e"]], [0.5])
    model.exitInitializationMode()                                   # now in Event Mode
    assert "cannot be set in Event Mode" in refused(model.setFloat64, [vr["g"]], [1.0])
    model.setBoolean([vr["kick"]], [True])                           # discrete input: here
    model.updateDiscreteStates()
    model.enterContinuousTimeMode()
    assert "kick cannot be set in Continuous-Time Mode" in \
        refused(model.setBoolean, [vr["kick"]], [False])
    three = (ctypes.c_double * 3)()
    assert "not 3" in refused(model.getContinuousStates, three, 3)
    assert "not 3" in refused(model.getEventIndicators, three, 3)
    assert "must be finite" in refused(model.setContinuousStates,
                                       (ctypes.c_double * 2)(0.0, math.nan), 2)
    model.setFloat64([vr["s"]], [0.5, -1.0])          # a state: in Continuous-Time Mode
    assert model.getFloat64([vr["s"], vr["der(s)"]], nValues=4) == [0.5, -1.0, -1.0, -9.81]
    model.setTime(0.1)
    model.enterEventMode()
    model.updateDiscreteStates()
    model.enterContinuousTimeMode()
    assert "not before the last event" in refused(model.setTime, 0.05)
    assert "no partial derivatives" in refused(model.getDirectionalDerivative,
                                               [vr["der(s)"]], [vr["s"]], [1.0])
    assert (model.getNumberOfContinuousStates(), model.getNumberOfEventIndicators()) == (2, 2)
    model.terminate()
    assert "not allowed in Terminated" in refused(model.enterEventMode)
    model.reset()
    assert model.getFloat64([vr["e"]]) == [0.7]
    model.freeInstance()
    assert all(status == 3 for status, _ in log)


# -- Tank1, FMI 1.0 --------------------------------------------------------------------------

Q, C, HIGH, DRAIN, SAMPLE = 2.0, 1.0, 1.5, 0.5, 0.3


def tank(t, t_n, x_n, q=Q, c=C):
    return q / c + (x_n - q / c) * np.exp(-c * (np.asarray(t) - t_n))


def tank_course(q_after=Q, t_switch=math.inf, stop=5.0):
    """The overflow times and the level at times t (a function) for q_in = Q until
    t_switch, q_after from there on, x(0) = 0."""
    starts, t, x, q = [(0.0, 0.0, Q)], 0.0, 0.0, Q
    overflows = []
    while True:
        if q / C > HIGH:
            t_hit = t + math.log((q / C - x) / (q / C - HIGH)) / C
        else:
            t_hit = math.inf
        if t_hit < t_switch and t_hit < stop:
            overflows.append(t_hit)
            t, x = t_hit, DRAIN
            starts.append((t, x, q))
        elif t_switch < stop and q != q_after:
            x, t, q = float(tank(t_switch, t, x, q)), t_switch, q_after
            starts.append((t, x, q))
        else:
            break

    def level(times):
        times = np.asarray(times, dtype=float)
        i = np.searchsorted([s[0] for s in starts], times, side="right") - 1
        return np.array([tank(tt, *starts[k][:2], q=starts[k][2]) for tt, k in zip(times, i)])
    return overflows, level


def test_tank1_in_simulate_fmu_is_the_analytic_tank(fmus):
    """q_in = 2 until t = 3, then 1 (an input event; q_in / c < high: no more overflows)."""
    fmu = str(fmus["Tank1"][0])
    signal = np.array([(0.0, Q), (3.0, Q), (3.0, 1.0), (5.0, 1.0)],
                      dtype=[("time", float), ("q_in", float)])
    overflows, level = tank_course(q_after=1.0, t_switch=3.0)
    assert len(overflows) == 2                     # at ln 4, ln 4 + ln 3
    calls = set()
    grid = fmpy.simulate_fmu(fmu, stop_time=5.0, output_interval=0.05,
                             relative_tolerance=1e-10, input=signal, record_events=False,
                             output=["x", "sample", "overflows"],
                             fmi_call_logger=lambda text: calls.add(text.split("(")[0]))
    t = grid["time"]
    assert len(t) == 101
    # CVode's global error, 10-100 times its tolerance (rtol 1e-10, atol 1e-10 x the
    # nominal 1), plus the overflow times' error times |x'|: measured 1.3e-8
    assert np.abs(grid["x"] - level(t)).max() < 5e-8
    assert grid["overflows"].tolist() == [sum(o <= tt for o in overflows) for tt in t]
    sampled = np.floor(t / SAMPLE + 1e-9) * SAMPLE
    assert np.abs(grid["sample"] - level(sampled)).max() < 5e-8    # measured 1.1e-8
    # fmpy reads needsCompletedIntegratorStep for FMI 2.0 and 3.0 only: it stays False for
    # FMI 1.0, which has no such flag and wants fmiCompletedIntegratorStep after every step
    assert "fmi1EventUpdate" in calls and "fmi1CompletedIntegratorStep" not in calls, \
        "fmpy now calls fmiCompletedIntegratorStep for FMI 1.0"

    events = fmpy.simulate_fmu(fmu, stop_time=5.0, output_interval=0.05,
                               relative_tolerance=1e-10, input=signal,
                               output=["x", "overflows"])
    jumps = np.flatnonzero(np.diff(events["overflows"]))
    at = events["time"][jumps]
    assert np.array_equal(at, events["time"][jumps + 1])
    assert np.abs(at - overflows).max() < 5e-8                      # measured 8.8e-9
    assert np.abs(events["x"][jumps] - HIGH).max() < 1e-12          # the root: 4.4e-16
    assert events["x"][jumps + 1].tolist() == [DRAIN] * 2


def fmi1_callbacks(messages):
    """FMI 1.0 callbacks whose logger appends (status, message) to MESSAGES; the message
    formatted (fmpy's logger proxy: ctypes cannot pass variadic arguments)."""
    callbacks = fmi1CallbackFunctions()
    callbacks.logger = fmi1CallbackLoggerTYPE(
        lambda component, name, status, category, text: messages.append((status, text.decode())))
    callbacks.allocateMemory = fmi1CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi1CallbackFreeMemoryTYPE(fmpy.free)
    callbacks.stepFinished = None
    from fmpy.logging import addLoggerProxy
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks


def test_tank1_by_hand(fmus):
    fmu, unzipped = fmus["Tank1"]
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    log = []
    callbacks = fmi1_callbacks(log)

    def make(guid=md.guid):
        return FMU1Model(guid=guid, modelIdentifier="Tank1", unzipDirectory=unzipped)

    with pytest.raises(Exception, match="Failed to instantiate model"):
        make("{00000000-0000-0000-0000-000000000000}").instantiate(functions=callbacks)
    assert log[-1][0] == 3 and log[-1][1].startswith("fmiInstantiateModel: wrong GUID {0000")
    model = make()
    # unlike FMU1Slave's (see test_other_fmi_kinds.fmi1_statuses), FMU1Model's functions
    # return fmiStatus as an int: only the two version strings are char pointers
    chars = {n for n, f in model._functions.items() if f.restype is ctypes.c_char_p}
    assert chars == {"fmi1GetVersion", "fmi1GetModelTypesPlatform"}
    model.instantiate(functions=callbacks)
    assert (model.getVersion(), model.getTypesPlatform()) == ("1.0", "standard32")

    def refused(call, *args):
        with pytest.raises(FMICallException, match="status 3"):
            call(*args)
        return log[-1][1]

    one = (ctypes.c_double * 1)()
    assert refused(model.eventUpdate) == "fmiEventUpdate: not allowed before fmiInitialize"
    assert "not allowed before" in refused(model.getDerivatives, one, 1)
    assert "der(x) is calculated" in refused(model.setReal, [vr["der(x)"]], [1.0])
    assert "no Real has value reference 8" in refused(model.getReal, [vr["overflows"]])
    assert "overflows is an output" in refused(model.setInteger, [vr["overflows"]], [1])
    assert "must be finite" in refused(model.setReal, [vr["q_in"]], [math.nan])
    assert "no Booleans" in refused(model.getBoolean, [0])
    refs = (ctypes.c_uint * 1)()
    model.getStateValueReferences(refs, 1)
    model.getNominalContinuousStates(one, 1)
    assert (refs[0], one[0]) == (vr["x"], 1.0)
    model.setReal([vr["drain_to"]], [2.0])
    assert "drain_to < high" in refused(model.initialize)
    model.setReal([vr["drain_to"], vr["x"], vr["period"]], [DRAIN, 1.0, 0.5])
    model.setTime(1.0)
    # fmiInitialize gives the first time event
    assert model.initialize() == (True, False, False, False, True, 1.5)
    assert model.getReal([vr["sample"]]) == [1.0]
    assert "cannot be set after fmiInitialize" in refused(model.setReal, [vr["c"]], [2.0])
    assert "not 2" in refused(model.getContinuousStates, (ctypes.c_double * 2)(), 2)
    model.setReal([vr["q_in"]], [3.0])                # an input: any time
    model.getDerivatives(one, 1)
    assert one[0] == 3.0 - 1.0
    assert model.completedIntegratorStep() is False   # no step events
    # a time event: x sampled, the next one announced
    model.setTime(1.5)
    model.setContinuousStates((ctypes.c_double * 1)(1.25), 1)
    assert model.eventUpdate() == (True, False, False, False, True, 2.0)
    assert model.getReal([vr["sample"], vr["x"]]) == [1.25, 1.25]
    # a state event: x rose to high
    model.setTime(1.7)
    model.setContinuousStates((ctypes.c_double * 1)(HIGH), 1)
    model.getEventIndicators(one, 1)
    assert one[0] == 0.0
    assert model.eventUpdate() == (True, False, True, False, True, 2.0)
    assert (model.getReal([vr["x"]]), model.getInteger([vr["overflows"]])) == ([DRAIN], [1])
    model.terminate()
    assert "not allowed after fmiTerminate" in refused(model.eventUpdate)
    assert "terminated" in refused(model.setTime, 2.0)
    model.freeInstance()
    assert all(status == 3 for status, _ in log)
