"""The store (fmus/store.py, fmi2_shim.c): in Step mode our binary answers fmi2Get* of
inputs and outputs and fmi2Set* of inputs from C arrays without entering Python, and
everything else still reaches the slave, which sees the same values.

The FMUs run in this process (fmpy through ``auvtrack.check.fmu_probe.Instance``), so the tests
find the Python slave behind an instance and watch which calls reach it.
"""
from __future__ import annotations

import gc
import math
import signal
import sys

import pytest
from test_fmi_compliance import INSTANCES, new, started, stimulus, unzipped  # noqa: F401 (fixture)

from auvtrack.check.fmu_probe import ERROR, OK
from fmus.build import model_role
from fmus.contract import REAL, ROLES

WITH_INPUTS = [m for m in INSTANCES if ROLES[model_role(m)].inputs]


def slave_of(name: str):
    """The live Python slave pythonfmu made for the instance called ``name``."""
    found = [o for o in gc.get_objects()
             if getattr(type(o), "_slots", None) is not None
             and getattr(o, "instance_name", None) == name]
    assert len(found) == 1, f"{len(found)} slaves named {name!r}"
    return found[0]


class Watch:
    """Replace the slave's get/set methods by ones that note each call and go on."""

    METHODS = ("get_real", "set_real", "get_integer", "set_integer", "get_boolean",
               "set_boolean")

    def __init__(self, slave):
        self.calls: list[str] = []
        for method in self.METHODS:
            setattr(slave, method, self._noting(method, getattr(slave, method)))

    def _noting(self, method, original):
        def noted(*args):
            self.calls.append(method)
            return original(*args)
        return noted


def moved(value):
    """A different value of the same type."""
    return (not value) if isinstance(value, bool) else value + 7


@pytest.mark.parametrize("model", WITH_INPUTS)
def test_step_mode_inputs_and_outputs_bypass_python(unzipped, model):
    name = f"store-{model}"
    inst = started(unzipped, model, name)
    slave = slave_of(name)
    assert slave._values.store.ready == 1
    watch = Watch(slave)
    role = ROLES[model_role(model)]
    inputs = {n: moved(v) for n, v in stimulus(model, 0.0).items()}
    for n, value in inputs.items():
        assert inst.set(n, value).status == OK
    assert inst.call("doStep", 0.0, 0.1).status == OK
    got = inst.get([v.name for v in (*role.inputs, *role.outputs)])
    assert watch.calls == []                       # nothing went through Python ...
    for n, value in inputs.items():                # ... and the slave saw the values
        assert getattr(slave, n) == value == got[n]
    for var in role.outputs:
        assert got[var.name] == getattr(slave, var.name)


@pytest.mark.parametrize("model", WITH_INPUTS)
def test_everything_else_reaches_the_slave(unzipped, model):
    name = f"store-other-{model}"
    inst = started(unzipped, model, name)
    slave = slave_of(name)
    watch = Watch(slave)
    role = ROLES[model_role(model)]
    real_input = next(v.name for v in role.inputs if v.type == REAL)
    parameter = next(p.name for p in slave.parameters if p.type == REAL)
    # a get that also names a parameter goes to the slave whole
    assert inst.get([real_input, parameter])
    assert "get_real" in watch.calls
    # a non-finite input is refused by the slave, naming the variable
    call = inst.set(real_input, math.nan)
    assert call.status == ERROR and real_input in str(call)
    assert watch.calls[-1] == "set_real"
    assert slave._values.store.ready == 0          # the error state: all calls to Python
    watch.calls.clear()
    inst.get([real_input])
    assert watch.calls == ["get_real"]


def test_reset_gives_the_new_slave_its_own_store(unzipped):
    model = WITH_INPUTS[0]
    name = f"store-reset-{model}"
    inst = started(unzipped, model, name)
    before = slave_of(name)
    assert inst.call("reset").status == OK
    del before
    gc.collect()
    inputs = {n: moved(v) for n, v in stimulus(model, 0.0).items()}
    assert inst.initialize(0.0, stimulus(model, 0.0)).status == OK
    after = slave_of(name)
    watch = Watch(after)
    assert after._values.store.ready == 1
    for n, value in inputs.items():
        assert inst.set(n, value).status == OK
    assert watch.calls == []
    assert inst.get(list(inputs)) == {n: getattr(after, n) for n in inputs} == inputs


def test_outside_step_mode_calls_reach_the_slave(unzipped):
    model = WITH_INPUTS[0]
    name = f"store-modes-{model}"
    inst = new(unzipped, model, name)
    slave = slave_of(name)
    watch = Watch(slave)
    real_input = next(v.name for v in ROLES[model_role(model)].inputs if v.type == REAL)
    assert inst.set(real_input, 1.5).status == OK          # instantiated
    assert inst.call("setupExperiment", None, 0.0).status == OK
    assert inst.call("enterInitializationMode").status == OK
    assert inst.get([real_input]) == {real_input: 1.5}     # initialization
    assert watch.calls == ["set_real", "get_real"]
    assert inst.call("exitInitializationMode").status == OK
    assert inst.call("terminate").status == OK
    watch.calls.clear()
    assert inst.get([real_input]) == {real_input: 1.5}     # terminated
    assert watch.calls == ["get_real"]


def test_do_step_calls_the_slave_directly(unzipped):
    model = WITH_INPUTS[0]
    name = f"store-step-{model}"
    inst = started(unzipped, model, name)
    slave = slave_of(name)
    callers = []
    step, do_step = slave.step, slave.do_step

    def noted(t, h):
        callers.append(sys._getframe(1).f_code.co_name)
        return step(t, h)

    def through_pythonfmu(t, h):
        callers.append("do_step")
        return do_step(t, h)
    slave.step, slave.do_step = noted, through_pythonfmu
    assert inst.call("doStep", 0.0, 0.1).status == OK
    assert callers == ["_direct_step"]                 # not through pythonfmu's do_step
    assert slave.time == pytest.approx(0.1)


def _real_outputs(model):
    return [v.name for v in ROLES[model_role(model)].outputs if v.type == REAL]


@pytest.mark.parametrize("how", ["raises", "not finite"])
def test_a_refused_direct_step_keeps_the_outputs_of_before(unzipped, how):
    # the binary holds the Real outputs across the direct step and puts them back
    model = "Vehicle"
    name = f"store-refused-{how}"
    inst = started(unzipped, model, name)
    slave = slave_of(name)
    reals = _real_outputs(model)
    assert inst.call("doStep", 0.0, 0.1).status == OK
    before = inst.get(reals)
    step = slave.step

    def bad_step(t, h):
        step(t, h)                                     # publishes new outputs, then:
        if how == "raises":
            raise ValueError("the component failed")
        slave._real[slave._real_out.start + 1] = math.nan
    slave.step = bad_step
    call = inst.call("doStep", 0.1, 0.1)
    assert call.status == ERROR
    assert ("the component failed" if how == "raises"
            else f"output {reals[1]} = nan is not finite") in str(call)
    assert slave.time == pytest.approx(0.1)            # the step is refused
    assert slave._values.store.ready == 0              # the error state
    assert inst.get(reals) == before


def test_a_direct_step_that_logs_is_finished_by_pythonfmu_once(unzipped):
    model = WITH_INPUTS[0]
    name = f"store-log-{model}"
    inst = started(unzipped, model, name)
    slave = slave_of(name)
    steps = []
    step = slave.step

    def logging_step(t, h):
        steps.append(t)
        slave.log(f"stepping at {t}")
        step(t, h)
    slave.step = logging_step
    call = inst.call("doStep", 0.0, 0.1)
    assert call.status == OK and "stepping at 0.0" in str(call)
    assert steps == [0.0] and slave.time == pytest.approx(0.1)   # stepped once


def test_a_failing_direct_step_reports_the_error(unzipped):
    model = WITH_INPUTS[0]
    name = f"store-fail-{model}"
    inst = started(unzipped, model, name)
    call = inst.call("doStep", 0.0, -0.1)
    assert call.status == ERROR and "step size" in str(call)
    assert inst.call("doStep", 0.0, 0.1).status == ERROR      # the error state holds


def _raise_keyboard_interrupt(t, h):
    raise KeyboardInterrupt


def _step_interrupted(inst) -> None:
    """doStep, which must hand a KeyboardInterrupt back to this thread, also in a host that
    ignores SIGINT (a background job, whose SIGTERM handler raised the interrupt): the binary
    raises it in the calling thread, whatever the host's SIGINT handler."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _step_raises_keyboard_interrupt(inst)
    finally:
        signal.signal(signal.SIGINT, previous)


def _step_raises_keyboard_interrupt(inst) -> None:
    with pytest.raises(KeyboardInterrupt):
        inst.call("doStep", 0.0, 0.1)
        for _ in range(10 ** 6):  # the interrupt is raised at the next check of this thread
            pass


def test_ctrl_c_in_a_direct_step_reaches_the_host(unzipped):
    model = WITH_INPUTS[0]
    name = f"store-interrupt-{model}"
    inst = started(unzipped, model, name)
    slave = slave_of(name)
    slave.step = _raise_keyboard_interrupt
    _step_interrupted(inst)
    assert "interrupted" in slave._error
    assert inst.call("doStep", 0.0, 0.1).status == ERROR     # the step is lost


def test_ctrl_c_outside_the_slaves_own_handling_reaches_the_host(unzipped):
    # a Ctrl-C can arrive while Python enters or leaves the slave's direct step, outside the
    # slave's try: our binary fails the step and hands the interrupt back all the same
    model = WITH_INPUTS[0]
    name = f"store-interrupt-outside-{model}"
    inst = started(unzipped, model, name)
    slave_of(name)._values.set_step(_raise_keyboard_interrupt)
    _step_interrupted(inst)
    assert inst.messages[-1][1] == "fmi2DoStep interrupted (KeyboardInterrupt)"
