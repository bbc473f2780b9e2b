"""Model Exchange FMUs (FMI 1.0, 2.0, 3.0) as co-simulation components: the master
integrates each.

Over a communication step from t to t + h, with the inputs u set at t and held:

    x' = f(x, u, t),   x(t) as the FMU holds it,

by fmpy's ``CVodeSolver`` (SUNDIALS CVODE, BDF with Newton iteration; relative tolerance
``rtol``, absolute ``rtol`` times each state's nominal; steps of at most ``max_step``,
default the communication step; root finding on the event indicators) or fmpy's
``ForwardEuler`` (x_{j+1} = x_j + dt f(x_j, t_j) with dt = ``max_step``, default the
communication step; a state event is seen at the end of the Euler step in which an event
indicator changed sign). After each integrator step: completedIntegratorStep (promising
no earlier FMU state only when the FMU cannot get one). Events, each handled in event
mode (event iterations -- fmi2NewDiscreteStates, fmi3UpdateDiscreteStates, FMI 1.0's
fmiEventUpdate -- until no more is needed) and followed by a solver reset (CVodeReInit)
at the event time: a state event (a root found), a time event (the FMU's next event
time: the integration stops exactly there), a step event (requested by
completedIntegratorStep), and a change of a discrete input (set in event mode, as FMI
2.0 and 3.0 ask). Inputs changed at t: the solver is reset at t (the right-hand side
jumps there). ``terminateSimulation`` from the FMU ends the run as FMI 2.0's
fmi2Terminated does. FMU state (rollback, FMI 2.0 and 3.0): the FMU's state with the
next event time; after a restore the solver is reset. The calls of each version:
``master.fmi.me_calls``.

``Solver``: the method and tolerances of a component, from the SSD annotation
(``<master:Solver method="cvode" relativeTolerance="1e-8" maxStep="0.01"/>``) or the
command line (``--solver COMP=cvode:rtol=1e-8,max-step=0.01``), the latter winning.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from fmpy.fmi1 import FMICallException

from master.errors import MasterError
from master.fmi.adapter import Adapter
from master.fmi.me_calls import calls_for

METHODS = ("cvode", "euler")


@dataclass(frozen=True)
class Solver:
    """How a Model Exchange component is integrated (see the module docstring)."""

    method: str = "cvode"
    rtol: float = 1e-6
    max_step: float | None = None  # None: the communication step


_KEYS = {"rtol": "rtol", "relativeTolerance": "rtol", "max-step": "max_step",
         "maxStep": "max_step"}


def solver_from(method: str | None, options: dict[str, str], where: str,
                base: Solver = Solver()) -> Solver:
    """``base`` with ``method`` and ``options`` (``rtol``/``relativeTolerance``,
    ``max-step``/``maxStep``) applied; a bad one is a one-line error naming ``where``."""
    if method is not None and method not in METHODS:
        raise MasterError(f"{where}: unknown solver {method!r} (supported: {', '.join(METHODS)})")
    values = {}
    for key, text in options.items():
        field = _KEYS.get(key)
        if field is None:
            raise MasterError(f"{where}: unknown solver option {key!r} (supported: rtol, "
                              "max-step)")
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not value > 0 or value == float("inf"):
            raise MasterError(f"{where}: solver option {key} must be a positive number "
                              f"(got {text!r})")
        values[field] = value
    return replace(base, **({"method": method} if method else {}), **values)


def parse_solver(spec: str, base: Solver = Solver()) -> tuple[str, Solver]:
    """``COMP=METHOD[:key=value,...]`` (the ``--solver`` option) -> (COMP, Solver)."""
    name, sep, rest = spec.partition("=")
    where = f"--solver {spec!r}"
    if not sep or not name:
        raise MasterError(f"{where}: expected COMPONENT=METHOD[:rtol=...,max-step=...]")
    method, _, opts = rest.partition(":")
    options = {}
    for item in filter(None, opts.split(",")):
        key, eq, value = item.partition("=")
        if not eq:
            raise MasterError(f"{where}: expected key=value, got {item!r}")
        options[key.strip()] = value.strip()
    return name, solver_from(method.strip() or None, options, where, base)


class MeSlave(Adapter):
    """A Model Exchange instance (FMI 1.0, 2.0 or 3.0: ``master.fmi.me_calls``) behind
    ``FMU2Slave``'s calls, integrated by the master (see the module docstring)."""

    def __init__(self, model, name: str, log, solver: Solver | None = None):
        calls = calls_for(model, name, log, can_roll_back=model.can_get_state)
        super().__init__(name, calls.fmu)
        self._calls = calls
        self.get = calls.get
        self.solver = solver or Solver()
        self._discrete_inputs = {v.valueReference for v in model.description.modelVariables
                                 if v.causality == "input" and v.variability != "continuous"}
        self._integrator = None
        self._mode = "instantiated"  # initialization, continuous, (event: inside calls)
        self._next_event = float("inf")
        self._reset_needed = False
        self.terminated = False

    def instantiate(self, callbacks=None, loggingOn=True):
        self._calls.instantiate(callbacks, loggingOn)

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
        super().setupExperiment(tolerance, startTime, stopTime)
        self._calls.setup(tolerance, startTime, stopTime)

    def enterInitializationMode(self):
        self._calls.enter_initialization()
        self._mode = "initialization"

    def exitInitializationMode(self):
        calls = self._calls
        calls.exit_initialization()  # now in event mode
        self._event_iteration()
        calls.enter_continuous_mode()
        self._mode = "continuous"
        self._reset_needed = True

    def set(self, family, vrs, values):
        calls = self._calls
        if self._mode == "continuous" and self._discrete_inputs.intersection(vrs):
            calls.enter_event_mode()
            calls.set(family, vrs, values)
            self._event_iteration()
            calls.enter_continuous_mode()
        else:
            calls.set(family, vrs, values)
        self._reset_needed = True

    def _event_iteration(self) -> None:
        """Event iterations until no more is needed; the next time event (inf: none)."""
        while True:
            needed, terminate, next_time = self._calls.update()
            if terminate:
                self._ended(self._calls.UPDATE)
            if not needed:
                self._next_event = next_time
                return

    def _make_integrator(self, t: float, h: float):
        from fmpy.simulation import ForwardEuler, Input  # imported only when needed

        calls = self._calls
        functions = calls.functions()
        get_nominals, set_time = functions.pop("get_nominals"), functions.pop("set_time")
        max_step = self.solver.max_step or h
        common = dict(nx=calls.nx, nz=calls.nz, input=Input(calls.fmu, None, None), **functions)
        if self.solver.method == "cvode":
            self._euler_step = None
            return _cvode_class()(get_nominals=get_nominals, set_time=set_time, startTime=t,
                                  maxStep=max_step, relativeTolerance=self.solver.rtol,
                                  **common)
        self._euler_step = max_step
        return ForwardEuler(**common)

    def _solver_step(self, solver, time: float, goal: float):
        """``solver.step(time, goal)``; an FMI failure in CVode's callbacks raised (see
        ``_cvode_class``), a CVode failure as a MasterError."""
        try:
            return solver.step(time, goal)
        except RuntimeError as e:  # fmpy's CVodeSolver: CVode's own error
            failure, solver.failure = getattr(solver, "failure", None), None
            if failure is not None:
                raise failure from None
            raise MasterError(f"component '{self.name}': CVode failed integrating from "
                              f"t={time!r} to {goal!r}: {e}") from None

    def fmi2DoStep(self, _c, t, h, _new_step):
        """Integrate from t to t + h (events on the way); the status."""
        try:
            self._advance(t, t + h, h)
        except FMICallException as e:
            self.failed_call = e.function
            return e.status
        return 2 if self.terminated else 0

    def _advance(self, t: float, end: float, h: float) -> None:
        calls, model = self._calls, self._calls.fmu
        if self._integrator is None:
            self._integrator = self._make_integrator(t, h)
        elif self._reset_needed:
            self._integrator.reset(t)
        self._reset_needed = False
        solver, close, time = self._integrator, 1e-9 * h, t
        while end - time > close and not self.terminated:  # closer: CVode refuses to step
            goal = end if self._next_event - end > -close else self._next_event
            if self._euler_step is not None:
                goal = min(goal, time + self._euler_step)
            model.setTime(time)  # ForwardEuler evaluates x' at the FMU's time
            state_event, _, time = self._solver_step(solver, time, goal)
            model.setTime(time)
            step_event, terminate = calls.completed_step()
            if terminate:
                self._ended(calls.COMPLETED)
            if state_event or step_event or self._next_event - time <= close:
                calls.enter_event_mode()
                self._event_iteration()
                calls.enter_continuous_mode()
                solver.reset(time)
        model.setTime(end)

    def _ended(self, function: str) -> None:
        self.terminated = True
        self.ended_by = f"its {function} returned terminateSimulation = true"

    def getBooleanStatus(self, _kind):
        return self.terminated

    def getFMUstate(self):
        return self._calls.get_state(), self._next_event, self.terminated

    def setFMUstate(self, state):
        self._calls.set_state(state[0])
        self._next_event, self.terminated = state[1], state[2]
        self._reset_needed = True

    def freeFMUstate(self, state):
        self._calls.free_state(state[0])

    def terminate(self):
        self._calls.terminate()

    def reset(self):
        self._calls.reset()
        self.restarted()

    def restarted(self):
        self._integrator, self._mode, self._next_event = None, "instantiated", float("inf")
        self.terminated = False


_CVODE = []


def _cvode_class():
    """fmpy's ``CVodeSolver`` whose right-hand side and root functions, called by CVODE
    from C, stop the integration on an FMI failure (return -1: CVODE gives up with
    CV_RHSFUNC_FAIL or CV_RTFUNC_FAIL) and keep the failure in ``failure`` (fmpy's own
    return 0 whatever happened: the exception was printed and ignored, and CVODE went on
    with what the buffers held)."""
    if not _CVODE:
        from fmpy.sundials import CVodeSolver

        class KeptFailureCVode(CVodeSolver):
            failure = None

            def f(self, t, y, ydot, user_data):
                try:
                    return super().f(t, y, ydot, user_data)
                except FMICallException as e:
                    self.failure = e
                    return -1

            def g(self, t, y, gout, user_data):
                try:
                    return super().g(t, y, gout, user_data)
                except FMICallException as e:
                    self.failure = e
                    return -1
        _CVODE.append(KeptFailureCVode)
    return _CVODE[0]


def solvers_for(components, models, given=()) -> dict[str, Solver]:
    """The solver of each Model Exchange component: its SSD annotation, then ``given``
    (``--solver`` specs, which win); a spec for another component is an error."""
    found = {}
    for c, m in zip(components, models):
        if m.interface == "ModelExchange":
            attrs = dict(c.solver or ())
            found[c.name] = solver_from(attrs.pop("method", None), attrs,
                                        f"component '{c.name}': Solver annotation")
    for spec in given:
        name, _ = parse_solver(spec)
        if name not in found:
            names = ", ".join(found) or "none"
            raise MasterError(f"--solver {spec!r}: component '{name}' is not a Model Exchange "
                              f"FMU (those here: {names})")
        found[name] = parse_solver(spec, found[name])[1]
    return found
