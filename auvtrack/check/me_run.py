"""``MeRun``: one Model Exchange instance (FMI 2.0's calls; FMI 1.0 and 3.0 through
``auvtrack.check.other_versions``) driven from t = 0 to the default
experiment's stop time as a host drives it (fmpy's CVode, events), for the Model Exchange
checks of ``auvtrack check`` (``auvtrack.check.probe_me``)."""
from __future__ import annotations

import math
from ctypes import c_double

import numpy as np
from fmpy.fmi1 import FMICallException

from auvtrack.check.fmu_instance import WARNING, Call, Instance, Probe, ProbeFailure, ensure_ok

EVENT_ITERATIONS = 100     # fmi2NewDiscreteStates calls of one event, at most
EVENTS_PER_POINT = 1000    # events between two output points, at most
STATES, DERIVATIVES, INDICATORS = "continuous states", "derivatives", "event indicators"


class _NoInput:
    """Inputs stay at their start values (fmpy's CVodeSolver applies inputs through this)."""

    def apply(self, *args, **kwargs) -> None:
        pass


class MeRun:
    """One instance, initialized, driven as FMI 2.0 (3.2.3) describes a Model Exchange host:
    the event iteration (fmi2NewDiscreteStates until no new discrete states are needed),
    continuous-time mode, fmpy's CVode integrating to each output point or time event (its
    root finding locating the state events), fmi2SetTime and fmi2CompletedIntegratorStep
    after each step, event mode after a time, state or step event. A failed call or a
    non-finite value (also one CVode asked for) is a ``ProbeFailure`` with the time."""

    def __init__(self, p: Probe, inst: Instance, context: str = ""):
        self.inst, self.exp, self.context = inst, p.me, context
        self.outputs = p.outputs
        self.reals = [n for n in p.outputs if inst.variables[n].type == "Real"]
        self.keys = [*p.outputs, STATES, DERIVATIVES, INDICATORS]
        self.nx, self.nz = inst.sizes
        self.derivatives = [d.variable.name for d in p.md.derivatives]
        self.states = [getattr(d.variable.derivative, "name", d.variable.name)
                       for d in p.md.derivatives]
        if len(self.derivatives) != self.nx:   # FMI 3.0 arrays: by index
            self.derivatives = self.states = [f"state {i + 1}" for i in range(self.nx)]
        self.t, self.k, self.next_event = 0.0, 0, math.inf
        self.t_fmu = 0.0   # the time CVode last set
        self.close = 1e-9 * self.exp.interval
        self.events = {"state": 0, "time": 0, "step": 0}
        self.problem: str | None = None   # the first failure inside CVode's callbacks
        self.problem_kind: str | None = None   # its kind, when not a failed call
        self.solver = None
        self._event_iteration("initialization: ")
        if inst.terminated_at is None:
            self._ok(inst.call("enterContinuousTimeMode"))
            self.solver = self._cvode()
        self.rows = [self.row()]

    # ---- the calls ----------------------------------------------------------------------

    def _ok(self, call: Call, what: str = "") -> Call:
        return ensure_ok(call, f"{self.context}t = {self.t:g} s: {what}")

    def _read(self, function: str, n: int) -> tuple:
        if n == 0:
            return ()
        values = (c_double * n)()
        self._ok(self.inst.call(function, values, n))
        return tuple(values)

    def _callback(self, function: str, names=None):
        """A CVode callback calling ``function``: the first failure, or non-finite value
        (when ``names`` is given), is kept for after the solver's step."""
        def call(pointer, n):
            done = self.inst.call(function, pointer, n)
            if self.problem is None and done.failed:
                self.problem = f"t = {self.t_fmu:g} s (in CVode's step): {done}"
                self.problem_kind = "status" if done.invalid else None
            elif self.problem is None and names is not None and n:
                values = np.ctypeslib.as_array(pointer, (n,))
                bad = [names[i] if i < len(names) else str(i)
                       for i in np.flatnonzero(~np.isfinite(values))]
                if bad:
                    self.problem_kind = "non-finite"
                    self.problem = (f"t = {self.t_fmu:g} s (in CVode's step): "
                                    f"{self.inst.name_of(function)} gave non-finite values: "
                                    f"{', '.join(bad)}")
        return call

    def _set_time(self, t: float) -> None:
        self.t_fmu = t
        done = self.inst.call("setTime", t)
        if self.problem is None and done.failed:
            self.problem = f"t = {t:g} s (in CVode's step): {done}"
            self.problem_kind = "status" if done.invalid else None

    def _raise_problem(self) -> None:
        if self.problem is not None:
            raise ProbeFailure(self.context + self.problem, self.problem_kind)

    def _cvode(self):
        from fmpy.sundials import CVodeSolver
        indicators = [f"indicator {i + 1}" for i in range(self.nz)]
        solver = CVodeSolver(
            nx=self.nx, nz=self.nz, get_x=self._callback("getContinuousStates"),
            set_x=self._callback("setContinuousStates"),
            get_dx=self._callback("getDerivatives", self.derivatives),
            get_z=self._callback("getEventIndicators", indicators),
            get_nominals=self._callback("getNominalsOfContinuousStates", self.states),
            set_time=self._set_time, input=_NoInput(), startTime=self.t,
            maxStep=self.exp.stop / 50, relativeTolerance=self.exp.rtol)
        self._raise_problem()
        return solver

    def _event_iteration(self, where: str) -> None:
        """fmi2NewDiscreteStates until no new discrete states are needed; the next time event."""
        for _ in range(EVENT_ITERATIONS):
            self._ok(self.inst.call("newDiscreteStates"), where)
            needed, terminate, _, _, defined, next_time = self.inst.result
            if terminate:
                self.inst.terminated_at = self.t
                return
            if not needed:
                self.next_event = next_time if defined else math.inf
                if self.next_event < self.t - self.close:
                    raise ProbeFailure(f"{self.context}t = {self.t:g} s: {where}"
                                       f"fmi2NewDiscreteStates gave nextEventTime = "
                                       f"{next_time:g} s, before the current time")
                return
        raise ProbeFailure(f"{self.context}t = {self.t:g} s: {where}newDiscreteStatesNeeded is "
                           f"still true after {EVENT_ITERATIONS} calls of fmi2NewDiscreteStates",
                           "events")

    # ---- the run ------------------------------------------------------------------------

    def row(self) -> dict:
        """The outputs, states, derivatives and event indicators now (all finite)."""
        try:
            values = self.inst.get(self.outputs)
        except FMICallException as e:
            raise ProbeFailure(f"{self.context}t = {self.t:g} s: {e}") from None
        values.update({STATES: self._read("getContinuousStates", self.nx),
                       DERIVATIVES: self._read("getDerivatives", self.nx),
                       INDICATORS: self._read("getEventIndicators", self.nz)})
        bad = [n for n in self.reals if not math.isfinite(values[n])]
        bad += [what for what in (STATES, DERIVATIVES, INDICATORS)
                if not all(map(math.isfinite, values[what]))]
        if bad:
            raise ProbeFailure(f"{self.context}t = {self.t:g} s: non-finite {', '.join(bad)}",
                               "non-finite")
        return {**values, "time": self.t}

    def advance(self, k_end: int) -> list[dict]:
        """Up to output point ``k_end`` (or until the FMU asks to terminate): the new rows."""
        start = len(self.rows)
        while self.k < k_end and self.inst.terminated_at is None:
            self._to(self.exp.time(self.k + 1))
            if self.inst.terminated_at is None:
                self.k += 1
                self.rows.append(self.row())
        return self.rows[start:]

    def _to(self, target: float) -> None:
        events = 0
        while target - self.t > self.close and self.inst.terminated_at is None:
            goal = self.next_event if self.next_event < target - self.close else target
            try:
                state_event, _, t = self.solver.step(self.t, goal)
            except RuntimeError as e:
                self._raise_problem()
                raise ProbeFailure(f"{self.context}t = {self.t:g} s: {e}") from None
            self._raise_problem()
            self.t = goal if abs(goal - t) <= self.close else t
            self._ok(self.inst.call("setTime", self.t))
            step_event, terminate = self._ok(self.inst.call("completedIntegratorStep")) \
                and self.inst.result
            if terminate:
                self.inst.terminated_at = self.t
                return
            time_event = self.next_event - self.t <= self.close
            if not (state_event or time_event or step_event):
                continue
            for kind, happened in (("state", state_event), ("time", time_event),
                                   ("step", step_event)):
                self.events[kind] += bool(happened)
            events += 1
            if events > EVENTS_PER_POINT:
                raise ProbeFailure(f"{self.context}t = {self.t:g} s: more than "
                                   f"{EVENTS_PER_POINT} events before t = {target:g} s",
                                   "events")
            self._ok(self.inst.call("enterEventMode"))
            self._event_iteration(f"the event at t = {self.t:g} s: ")
            if self.inst.terminated_at is None:
                self._ok(self.inst.call("enterContinuousTimeMode"))
                self.restart()

    def restart(self) -> None:
        """CVode started again from the FMU's states now (after an event or a new state)."""
        self.solver.reset(self.t)
        self._raise_problem()

    def mark(self) -> tuple:
        return self.t, self.k, self.next_event, len(self.rows)

    def restore(self, mark: tuple) -> None:
        """Back to ``mark`` (after the FMU's state of then is set again)."""
        self.t, self.k, self.next_event, n = mark
        del self.rows[n:]
        self.inst.terminated_at = None
        self.restart()

    def described(self) -> str:
        events = ", ".join(f"{n} {kind}" for kind, n in self.events.items() if n) or "none"
        return (f"t = 0 to {self.t:g} s ({len(self.rows)} output points, every "
                f"{self.exp.interval:g} s; CVode rtol {self.exp.rtol:g}; events: {events})")

    def stopped(self, prefix: str = "; ") -> str:
        at = self.inst.terminated_at
        return "" if at is None else f"{prefix}the FMU asked to terminate at t = {at:g} s"
