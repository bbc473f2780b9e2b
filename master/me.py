"""FMI 2.0 Model Exchange FMUs as co-simulation components: the master integrates each.

Over a communication step from t to t + h, with the inputs u set at t and held:

    x' = f(x, u, t),   x(t) as the FMU holds it,

by fmpy's ``CVodeSolver`` (SUNDIALS CVODE, BDF with Newton iteration; relative tolerance
``rtol``, absolute ``rtol`` times each state's nominal; steps of at most ``max_step``,
default the communication step; root finding on the event indicators) or fmpy's
``ForwardEuler`` (x_{j+1} = x_j + dt f(x_j, t_j) with dt = ``max_step``, default the
communication step; a state event is seen at the end of the Euler step in which an event
indicator changed sign). After each integrator step: ``fmi2CompletedIntegratorStep``.
Events, each handled in event mode (``fmi2NewDiscreteStates`` until no new iteration is
needed) and followed by a solver reset (CVodeReInit) at the event time: a state event
(a root found), a time event (the FMU's nextEventTime: the integration stops exactly
there), a step event (enterEventMode requested by completedIntegratorStep), and a change
of a discrete input (set in event mode, as FMI 2.0 asks). Inputs changed at t: the
solver is reset at t (the right-hand side jumps there). ``terminateSimulation`` from the
FMU ends the run as FMI 2.0's fmi2Terminated does. FMU state (rollback): the FMU's
state with the next event time; after a restore the solver is reset.

``Solver``: the method and tolerances of a component, from the SSD annotation
(``<master:Solver method="cvode" relativeTolerance="1e-8" maxStep="0.01"/>``) or the
command line (``--solver COMP=cvode:rtol=1e-8,max-step=0.01``), the latter winning.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model

from master.adapter import Adapter
from master.errors import MasterError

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
    """An FMI 2.0 Model Exchange instance behind ``FMU2Slave``'s calls, integrated by the
    master (see the module docstring)."""

    def __init__(self, model, name: str, log, solver: Solver | None = None):
        md = model.description
        super().__init__(name, FMU2Model(guid=md.guid, unzipDirectory=str(model.unzipdir),
                                         modelIdentifier=model.model_identifier,
                                         instanceName=name))
        self._md = md
        self.solver = solver or Solver()
        self._discrete_inputs = {v.valueReference for v in md.modelVariables
                                 if v.causality == "input" and v.variability != "continuous"}
        self._integrator = None
        self._mode = "instantiated"  # initialization, continuous, (event: inside calls)
        self._next_event = float("inf")
        self._reset_needed = False
        self.terminated = False

    def instantiate(self, callbacks=None, loggingOn=True):
        self._slave.instantiate(callbacks=callbacks, loggingOn=loggingOn)

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
        super().setupExperiment(tolerance, startTime, stopTime)
        self._slave.setupExperiment(tolerance, startTime, stopTime)

    def enterInitializationMode(self):
        self._slave.enterInitializationMode()
        self._mode = "initialization"

    def exitInitializationMode(self):
        self._slave.exitInitializationMode()  # now in event mode
        self._event_iteration()
        self._slave.enterContinuousTimeMode()
        self._mode = "continuous"
        self._reset_needed = True

    def get(self, family, vrs):
        return getattr(self._slave, f"get{family}")(vrs)

    def set(self, family, vrs, values):
        model = self._slave
        if self._mode == "continuous" and self._discrete_inputs.intersection(vrs):
            model.enterEventMode()
            getattr(model, f"set{family}")(vrs, values)
            self._event_iteration()
            model.enterContinuousTimeMode()
        else:
            getattr(model, f"set{family}")(vrs, values)
        self._reset_needed = True

    def _event_iteration(self) -> None:
        """fmi2NewDiscreteStates until done; the next time event (inf: none)."""
        while True:
            needed, terminate, _, _, defined, next_time = self._slave.newDiscreteStates()
            if terminate:
                self.terminated = True
            if not needed:
                self._next_event = next_time if defined else float("inf")
                return

    def _make_integrator(self, t: float, h: float):
        from fmpy.simulation import ForwardEuler, Input  # imported only when needed
        from fmpy.sundials import CVodeSolver

        md, model = self._md, self._slave
        max_step = self.solver.max_step or h
        common = dict(nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators,
                      get_x=model.getContinuousStates, set_x=model.setContinuousStates,
                      get_dx=model.getDerivatives, get_z=model.getEventIndicators,
                      input=Input(model, md, None))
        if self.solver.method == "cvode":
            self._euler_step = None
            return CVodeSolver(get_nominals=model.getNominalsOfContinuousStates,
                               set_time=model.setTime, startTime=t, maxStep=max_step,
                               relativeTolerance=self.solver.rtol, **common)
        self._euler_step = max_step
        return ForwardEuler(**common)

    def fmi2DoStep(self, _c, t, h, _new_step):
        """Integrate from t to t + h (events on the way); the status."""
        try:
            self._advance(t, t + h, h)
        except FMICallException as e:
            return e.status
        return 2 if self.terminated else 0

    def _advance(self, t: float, end: float, h: float) -> None:
        model = self._slave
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
            state_event, _, time = solver.step(time, goal)
            model.setTime(time)
            step_event, terminate = model.completedIntegratorStep()
            if terminate:
                self.terminated = True
            if state_event or step_event or self._next_event - time <= close:
                model.enterEventMode()
                self._event_iteration()
                model.enterContinuousTimeMode()
                solver.reset(time)
        model.setTime(end)

    def getBooleanStatus(self, _kind):
        return self.terminated

    def getFMUstate(self):
        return self._slave.getFMUstate(), self._next_event, self.terminated

    def setFMUstate(self, state):
        self._slave.setFMUstate(state[0])
        self._next_event, self.terminated = state[1], state[2]
        self._reset_needed = True

    def freeFMUstate(self, state):
        self._slave.freeFMUstate(state[0])

    def restarted(self):
        self._integrator, self._mode, self._next_event = None, "instantiated", float("inf")
        self.terminated = False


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
