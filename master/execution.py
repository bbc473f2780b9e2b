"""The running system: FMU instances plus the exchange of connected values.

``Execution`` owns the slaves and a flat list ``values`` holding every
exchanged value (see ``master.wiring``). Its primitives are what an algorithm
composes: ``read`` (get every FMU's connectors), ``write`` (set every
connected input), ``do_step`` (advance every FMU) and ``propagate`` (repeat
read/write until the connected values settle, for initialization). The hot
path uses preallocated ctypes buffers and fmpy's ``fmi2*`` calls directly.
"""

from __future__ import annotations

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2String, fmi2True, fmi2ValueReference

from master.errors import MasterError
from master.parameters import StartValue
from master.slave import FmuLog, Slave
from master.wiring import Wiring, access_type

_CTYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean, "String": fmi2String}


def _same(a, b) -> bool:
    return a == b or (a != a and b != b)  # NaN counts as unchanged


class Execution:
    """Slaves, in SSD component order, and their data exchange."""

    def __init__(self, slaves: list[Slave], wiring: Wiring):
        self.slaves = slaves
        self.wiring = wiring
        self.values: list = [None] * wiring.slot_count
        self.time: float | None = None  # communication point, None during initialization
        self._reads: list[tuple] = []
        self._writes: list[tuple] = []
        self._steps: list[tuple] = []

    @classmethod
    def create(cls, names: list[str], models: list, wiring: Wiring) -> "Execution":
        log = FmuLog()
        return cls([Slave(n, m, log) for n, m in zip(names, models)], wiring)

    # --- life cycle -------------------------------------------------------------

    def instantiate(self, start_time: float, stop_time: float) -> None:
        """Instantiate and set up every slave, then bind the exchange buffers."""
        for s in self.slaves:
            s.instantiate(start_time, stop_time)
        for g in self.wiring.reads:
            s = self.slaves[g.index]
            get = getattr(s.fmu, f"fmi2Get{g.type}")
            self._reads.append((get, s.fmu.component, _vrs(g.vrs), len(g.vrs),
                                (_CTYPE[g.type] * len(g.vrs))(), g.first, g.first + len(g.vrs), s, g.type))
        for g in self.wiring.writes:
            s = self.slaves[g.index]
            put = getattr(s.fmu, f"fmi2Set{g.type}")
            self._writes.append((put, s.fmu.component, _vrs(g.vrs), len(g.vrs),
                                 (_CTYPE[g.type] * len(g.vrs))(), g.sources, g.transforms,
                                 g.first, g.first + len(g.vrs), s, g.type))
        self._steps = [(s.fmu.fmi2DoStep, s.fmu.component, s) for s in self.slaves]

    def set_start_values(self, values: list[StartValue]) -> None:
        """Set parameter/start values (before initialization), in order."""
        for v in values:
            s = self.slaves[v.index]
            t = access_type(v.variable.type)
            s.call(f"fmi2Set{t}", getattr(s.fmu, f"set{t}"), [v.variable.valueReference], [v.value],
                   when=f"setting '{v.variable.name}'")

    def enter_initialization(self) -> None:
        for s in self.slaves:
            s.call("fmi2EnterInitializationMode", s.fmu.enterInitializationMode)
            s.state = "initializing"

    def exit_initialization(self) -> None:
        for s in self.slaves:
            s.call("fmi2ExitInitializationMode", s.fmu.exitInitializationMode)
            s.state = "initialized"

    def close(self) -> None:
        """Terminate and free every instance (never raises)."""
        fatal = {id(s.model) for s in self.slaves if s.status == "fatal"}
        for s in reversed(self.slaves):
            s.close(corrupted=id(s.model) in fatal)

    # --- exchange (hot path) ------------------------------------------------------

    def read(self) -> None:
        """Get every FMU's connector values into their slots (one call per FMU and type)."""
        values = self.values
        try:
            for get, c, vrs, n, buf, first, end, slave, kind in self._reads:
                get(c, vrs, n, buf)
                values[first:end] = buf
        except FMICallException as e:
            raise slave.failure(f"fmi2Get{kind}", e.status, self._when()) from None

    def write(self) -> None:
        """Copy each connection's source slot to its input slot and set every input."""
        values = self.values
        try:
            for put, c, vrs, n, buf, sources, transforms, first, end, slave, kind in self._writes:
                if transforms is None:
                    new = [values[i] for i in sources]
                else:
                    new = [f * values[i] + o for i, (f, o) in zip(sources, transforms)]
                values[first:end] = new
                buf[:] = new
                put(c, vrs, n, buf)
        except FMICallException as e:
            raise slave.failure(f"fmi2Set{kind}", e.status, self._when()) from None

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep(t, h)`` on every FMU, in component order."""
        try:
            for step, c, slave in self._steps:
                step(c, t, h, fmi2True)
        except FMICallException as e:
            raise slave.failure("fmi2DoStep", e.status, f"at t={t!r} (step size {h!r})") from None

    def propagate(self, max_rounds: int = 50) -> int:
        """Read and write until no connected input changes; return the rounds used."""
        slots = [slot for _, slot in self.wiring.links]
        values = self.values
        for rounds in range(1, max_rounds + 1):
            self.read()
            before = [values[i] for i in slots]
            self.write()
            if all(_same(a, values[i]) for a, i in zip(before, slots)):
                return rounds
        changing = [label for (label, i), a in zip(self.wiring.links, before) if not _same(a, values[i])]
        raise MasterError(f"initialization: connected values did not settle after {max_rounds} "
                          f"rounds; still changing: {', '.join(changing)}")

    def _when(self) -> str:
        return "during initialization" if self.time is None else f"at t={self.time!r}"


def _vrs(vrs: tuple[int, ...]):
    return (fmi2ValueReference * len(vrs))(*vrs)
