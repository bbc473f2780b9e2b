"""The running system: FMU instances plus the exchange of connected values.

``Execution`` owns the slaves and a flat list ``values`` holding every
exchanged value (see ``master.run.wiring``). Its primitives are what algorithms
compose: ``read`` (get FMUs' connectors), ``write`` (set connected inputs),
``step`` (advance one FMU), ``get``/``set`` of single variables (for
initialization and events) and FMU state save/restore (for rollback). The hot
path uses preallocated ctypes buffers and fmpy's ``fmi2*`` calls directly.
"""

from __future__ import annotations

from operator import itemgetter

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated, fmi2True

from master.errors import MasterError
from master.fmi.callbacks import absorbing
from master.fmi.fmicall import WARNING as _WARNING
from master.fmi.fmicall import raw_function, value_references, values_of
from master.run import native_exchange
from master.run.native_exchange import FAILED_GET, FAILED_STEP
from master.run.parameters import StartValue
from master.run.slave import FmuLog, Slave
from master.run.wiring import Wiring, WriteGroup, access_type

DISCARD = 2
CLEANUP_S = 5.0  # seconds a worker may take per call while cleaning up after a failure


class StepDiscarded(Exception):
    """A component returned fmi2Discard from fmi2DoStep; ``error`` describes it."""

    def __init__(self, error: MasterError, index: int):
        super().__init__(str(error))
        self.error, self.index = error, index


FMI2_ENDED = ("its fmi2DoStep returned fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) "
              "is true")


class SimulationEnded(Exception):
    """Component ``name`` asked to end the simulation at communication point ``k``, time
    ``time``: the start of the step it discarded, or (``exchanged``) the step's end, which
    every FMU reached, its values exchanged (the run's last row); ``how``: in its
    standard's words (FMI 2.0: fmi2Discard, then fmi2Terminated true)."""

    def __init__(self, name: str, time: float, k: int, how: str = FMI2_ENDED,
                 exchanged: bool = False):
        super().__init__(f"component '{name}' ended the simulation at t={time!r} ({how})")
        self.name, self.time, self.k, self.exchanged = name, time, k, exchanged


def _staged_values(buffer):
    """A write group's ``sources`` that gives the values in ``buffer`` (converted before)."""
    return lambda _values: buffer[:]


def _no_set(*_args) -> int:
    """In place of an fmi2Set call that must not be made (``Execution.settle``): fmi2OK."""
    return 0


def _convert(c, v):
    if c is None:
        return v
    if type(c) is tuple:
        return c[0] * v + c[1]
    return c.get(v, v)


class Execution:
    """Slaves, in SSD component order, and their data exchange."""

    def __init__(self, slaves: list[Slave], wiring: Wiring):
        self.slaves = slaves
        self.wiring = wiring
        self.values: list = [None] * wiring.slot_count
        self.time: float | None = None  # communication point, None during initialization
        self._reads: list[list[tuple]] = [[] for _ in slaves]
        self._all_reads: list[tuple] = []
        self._writes: list[tuple] = []
        self._states: list = [None] * len(slaves)
        self._native = None  # master.run.native_exchange's step (``instantiate``)
        self._unfilled = False  # the slots lag behind its buffers (after ``exchange``)

    @classmethod
    def create(cls, names: list[str], models: list, wiring: Wiring,
               remote: frozenset[str] = frozenset(), spin: bool = True,
               workers: dict | None = None, solvers: dict | None = None) -> "Execution":
        """Slaves for ``names``; those in ``remote`` each in a worker process of its own
        (``master.workers.remote``), whose waits spin first when ``spin``; ``workers``: such
        processes already started (``RemoteFmu`` by name), which the slaves take over;
        ``solvers``: the Model Exchange components' ``master.fmi.me.Solver`` by name."""
        log, workers = FmuLog(), workers or {}
        slaves = [Slave(n, m, log, remote=n in remote, spin=spin, worker=workers.get(n))
                  for n, m in zip(names, models)]
        for s in slaves:
            s.solver = (solvers or {}).get(s.name)
        return cls(slaves, wiring)

    # --- life cycle -------------------------------------------------------------

    def instantiate(self, start_time: float, stop_time: float) -> None:
        """Instantiate and set up every slave, then bind the exchange buffers. Remote
        slaves' workers start first and load their FMUs while the others load here."""
        for s in self.slaves:
            s.start()
        for s in sorted(self.slaves, key=lambda s: s.remote):  # the remote ones load meanwhile
            s.instantiate(start_time, stop_time)
        for g, op in zip(self.wiring.reads, self.compile_reads(self.wiring.reads)):
            self._reads[g.index].append(op)
            self._all_reads.append(op)
        self._writes = self.compile_writes(self.wiring.writes)
        # for step_all_and_post: what the remote slaves' next step needs, and what of it
        # only the local slaves' outputs feed (read and converted while the remote slaves
        # still step)
        def remote(group) -> bool:
            return self.slaves[group.index].remote

        writes = list(zip(self.wiring.writes, self._writes))
        self._local_writes = [op for g, op in writes if not remote(g)]
        remote_outputs = {slot for g in self.wiring.reads if remote(g)
                          for slot in range(g.first, g.first + len(g.vrs))}
        early = [op for g, op in writes if remote(g) and remote_outputs.isdisjoint(g.sources)]
        # converted into buffers of their own (``write`` with no set), then written from
        # those into the remote slaves' buffers and set after the join
        self._early_writes = [(_no_set, c, vrs, n, type(buf)(), *rest)
                              for _put, c, vrs, n, buf, *rest in early]
        self._staged_writes = [(put, c, vrs, n, buf, _staged_values(staged[4]), None, slots,
                                slave, kind)
                               for (put, c, vrs, n, buf, _, _, slots, slave, kind), staged
                               in zip(early, self._early_writes)]
        self._joined_writes = [op for g, op in writes
                               if remote(g) and not remote_outputs.isdisjoint(g.sources)]
        feeds = {slot for g, _ in writes if remote(g) for slot in g.sources}
        reads = list(zip(self.wiring.reads, self._all_reads))
        first = [remote(g) or any(g.first <= slot < g.first + len(g.vrs) for slot in feeds)
                 for g, _ in reads]
        self._early_reads = [op for (g, op), f in zip(reads, first) if f and not remote(g)]
        self._joined_reads = [op for (g, op), f in zip(reads, first) if remote(g)]
        self._reads_after_post = [op for (_, op), f in zip(reads, first) if not f]
        self._local_slaves = [s for s in self.slaves if not s.remote]
        self._do_steps = [(i, raw_function(s.fmu, "fmi2DoStep"), s.fmu.component)
                          for i, s in enumerate(self.slaves) if not s.remote]
        self._local_step = {i: (do_step, c) for i, do_step, c in self._do_steps}
        self._posts = [s.fmu.post for s in self.slaves if s.remote]
        self._posted = False  # the remote slaves' next step is already running
        self._joins = [(i, s.fmu.join) for i, s in enumerate(self.slaves) if s.remote]
        self._native = self._native_exchange()

    def _native_exchange(self):
        """``master.run.native_exchange``'s step over this system, or None where it cannot
        be used (see there)."""
        if any(s.remote or s.model.adapted or s.solver is not None for s in self.slaves):
            return None
        lib = native_exchange.library()
        if lib is None:
            return None
        return native_exchange.bind(lib, self._do_steps, self._all_reads, self._writes,
                                    self.wiring.writes)

    @property
    def native(self) -> bool:
        """Whether ``exchange`` steps in C (``master.run.native_exchange``)."""
        return self._native is not None

    def compile_reads(self, groups) -> list[tuple]:
        """Bound get operations for ``groups`` (after ``instantiate``); slots past
        the exchange slots are added to ``values``."""
        ops = []
        for g in groups:
            s = self.slaves[g.index]
            end = g.first + len(g.vrs)
            if end > len(self.values):
                self.values.extend([None] * (end - len(self.values)))
            get, c, n, buf = s.exchange("Get", g.type, g.vrs)
            ops.append((get, c, value_references(g.vrs), n, buf, values_of(buf, g.type),
                        g.first, end, s, g.type))
        return ops

    def compile_writes(self, groups: tuple[WriteGroup, ...]) -> list[tuple]:
        """Bound set operations for ``groups`` (after ``instantiate``)."""
        ops = []
        for g in groups:
            s = self.slaves[g.index]
            put, c, n, buf = s.exchange("Set", g.type, g.vrs)
            ops.append((put, c, value_references(g.vrs), n, buf, _tuple_getter(g.sources),
                        g.converts, _slots(g.slots), s, g.type))
        return ops

    def set_start_values(self, values: list[StartValue]) -> None:
        """Set parameter/start values (before initialization), in order."""
        for v in values:
            s = self.slaves[v.index]
            self.set(v.index, v.variable, v.value, when=f"setting '{v.variable.name}' {s.when()}")

    def enter_initialization(self) -> None:
        for s in self.slaves:
            s.state = "initializing"
            s.call("fmi2EnterInitializationMode", s.fmu.enterInitializationMode, when=s.when())

    def exit_initialization(self) -> None:
        for s in self.slaves:
            s.call("fmi2ExitInitializationMode", s.fmu.exitInitializationMode, when=s.when())
            s.state = "initialized"

    def close(self, hurry: bool = False) -> MasterError | None:
        """Free saved states, terminate and free every instance; never raises an FMU's
        failure: returns the first failure of fmi2FreeFMUstate, fmi2Terminate or
        fmi2FreeInstance (each instance is still terminated and freed). Every worker
        process is stopped, also when this is interrupted. ``hurry`` (a clean-up after a
        failure or an interruption): each worker gets at most ``CLEANUP_S`` per call, then
        it is killed (a signal that came is no longer acted on while cleaning up)."""
        if hurry:
            for s in self.slaves:
                if s.remote and s.fmu is not None:
                    s.fmu.timeout = min(s.fmu.timeout or CLEANUP_S, CLEANUP_S)
        try:
            failure = self.free_states()
            fatal = {id(s.model) for s in self.slaves if s.status == "fatal"}
            for s in reversed(self.slaves):
                failure = s.close(corrupted=id(s.model) in fatal) or failure
            return failure
        finally:
            for s in self.slaves:
                s.kill()

    # --- exchange (hot path) ------------------------------------------------------

    def read(self, ops=None) -> None:
        """Get connector values into their slots (one call per FMU and type)."""
        if self._unfilled:
            self.fill()
        values = self.values
        try:
            for get, c, vrs, n, buf, of, first, end, slave, kind in (self._all_reads if ops is None
                                                                     else ops):
                status = get(c, vrs, n, buf)
                if status > _WARNING:
                    raise FMICallException(function=f"fmi2Get{kind}", status=status)
                values[first:end] = of()
        except FMICallException as e:
            raise slave.failure(f"fmi2Get{kind}", e.status, slave.when()) from None

    def read_ops(self, index: int) -> list[tuple]:
        """The read operations of component ``index`` (for ``read``)."""
        return self._reads[index]

    def write(self, ops=None) -> None:
        """Convert each link's source slot into its input slot and set the inputs."""
        if self._unfilled:
            self.fill()
        values = self.values
        try:
            for put, c, vrs, n, buf, sources, converts, slots, slave, kind in (
                    self._writes if ops is None else ops):
                new = sources(values)
                if converts is not None:
                    new = [_convert(f, v) for v, f in zip(new, converts)]
                if type(slots) is slice:
                    values[slots] = new
                else:
                    for j, v in zip(slots, new):
                        values[j] = v
                buf[:] = new
                status = put(c, vrs, n, buf)
                if status > _WARNING:
                    raise FMICallException(function=f"fmi2Set{kind}", status=status)
        except FMICallException as e:
            raise slave.failure(f"fmi2Set{kind}", e.status, slave.when()) from None

    def exchange(self, t: float, h: float) -> None:
        """``step_all(t, h)``, ``read()`` and ``write()``: in C where it can be (the slots
        of ``values`` are then filled only by ``fill``), else in Python."""
        native = self._native
        if native is None:
            self.step_all(t, h)
            self.read()
            self.write()
            return
        stage = native.function(native.plan, t, h)
        end = t + h
        if stage == 0:
            self._unfilled = True
            for s in self.slaves:
                s.time = end
            return
        at, status = native.failed()
        if stage == FAILED_STEP:
            self._step_failed(self._do_steps[at][0], status, t, h)
        for s in self.slaves:
            s.time = end
        *_, slave, kind = (self._all_reads if stage == FAILED_GET else self._writes)[at]
        verb = "Get" if stage == FAILED_GET else "Set"
        raise slave.failure(f"fmi2{verb}{kind}", status, slave.when())

    def fill(self, watched: bool = False) -> None:
        """Bring the slots of ``values`` up to date after ``exchange`` stepped in C (a
        no-op otherwise): before anything reads them; ``watched``: only the slots ``watch``
        named (an observer's), the others stay to be filled."""
        if self._unfilled:
            self._unfilled = watched
            self._native.fill(self.values, watched)

    def watch(self, slots) -> None:
        """The slots that ``fill(watched=True)`` must bring up to date (the recorded ones;
        None: all)."""
        if self._native is not None:
            self._native.watch(slots)

    def step(self, index: int, t: float, h: float) -> None:
        """``fmi2DoStep(t, h)`` on one FMU; a discard raises ``StepDiscarded``."""
        s = self.slaves[index]
        if s.remote:
            s.fmu.post(t, h)
            self._joined(index, *s.fmu.join(), t, h)
            return
        do_step, c = self._local_step[index]
        status = do_step(c, t, h, fmi2True)
        if status > _WARNING:
            self._step_failed(index, status, t, h)
        s.time = t + h

    def post_remote(self, t: float, h: float) -> None:
        """Start the remote slaves' ``fmi2DoStep(t, h)`` now (if not yet started), with the
        inputs set so far; the next call touching them must be ``step_all(t, h)``, which
        then only waits for them. (So the master's own work between two steps overlaps
        theirs.)"""
        if not self._posted:
            for post in self._posts:
                post(t, h)
            self._posted = bool(self._posts)

    def step_all(self, t: float, h: float, prepare: bool = False) -> None:
        """``step`` on every FMU: the remote ones start (unless ``post_remote`` started
        them), the others step in order, then the remote ones are waited for. ``prepare``:
        meanwhile, the remote slaves' next inputs that only local outputs feed are read and
        converted (``step_all_and_post``)."""
        if self._posted:
            self._posted = False
        else:
            for post in self._posts:
                post(t, h)
        self._step_rest(self._do_steps, self._joins, t, h, prepare)

    def step_all_and_post(self, t: float, h: float, t1: float, h1: float) -> None:
        """``step_all(t, h)``, then ``read`` and ``write``, the remote slaves' step (t1, h1)
        started (``post_remote``) as soon as their inputs are set (t1 = t + h). The same FMI
        calls with the same values, with less of the master's work between a remote
        slave's step and its next: while the remote slaves still step, the local slaves'
        outputs that feed them are got and converted (the values wait: a worker applies
        its last sets as its step begins, so their buffers may still be in use); after the
        join, the remote slaves' outputs are got, their inputs set, their next step
        started, then the other reads and sets follow. A failure while they step waits for
        them first: a failed step is reported before a failed get, as in a serial run."""
        self.step_all(t, h, prepare=True)
        self.read(self._joined_reads)
        self.write(self._staged_writes)
        self.write(self._joined_writes)
        self.post_remote(t1, h1)
        self.read(self._reads_after_post)
        self.write(self._local_writes)

    def _step_rest(self, local, joins, t: float, h: float, prepare: bool = False) -> None:
        """Step the ``local`` slaves in order, then wait for the remote ones (``joins``);
        ``prepare``: see ``step_all``."""
        for index, do_step, c in local:
            status = do_step(c, t, h, fmi2True)
            if status > _WARNING:
                self._step_failed(index, status, t, h)
        if prepare:
            self._prepare(joins, t, h)
        for index, join in joins:
            self._joined(index, *join(), t, h)
        end = t + h
        for s in self.slaves:
            s.time = end

    def _prepare(self, joins, t: float, h: float) -> None:
        """The local slaves (stepped to t + h) read for the remote ones, and the remote
        slaves' inputs they feed converted into buffers of their own (``step_all_and_post``),
        before ``joins``."""
        for s in self._local_slaves:
            s.time = t + h
        try:
            self.read(self._early_reads)
            self.write(self._early_writes)
        except MasterError:
            for index, join in joins:  # a remote step's failure first, as in serial
                self._joined(index, *join(), t, h)
            raise

    def finish_step_all(self, index: int, t: float, h: float) -> None:
        """The rest of a ``step_all(t, h)`` in which component ``index``'s step was
        discarded: the local slaves after it step, the remote ones not yet waited for are
        waited for (a discard among them raises ``StepDiscarded``)."""
        if self.slaves[index].remote:
            at = next(j for j, (i, _) in enumerate(self._joins) if i == index)
            self._step_rest((), self._joins[at + 1:], t, h)
        else:
            at = next(j for j, (i, *_) in enumerate(self._do_steps) if i == index)
            self._step_rest(self._do_steps[at + 1:], self._joins, t, h)

    def settle(self, ended: set[int]) -> None:
        """The exchange after a step that the components ``ended`` discarded and every other
        FMU completed: every output read, every input's slot given its source's converted
        value, and set on every FMU not in ``ended`` (after fmi2Discard FMI 2.0 lets the
        master get an FMU's values, not set them: the Reference FMUs' state masks allow
        fmi2GetReal, not fmi2SetReal, in StepFailed)."""
        self.read()
        skip = {id(self.slaves[i]) for i in ended}
        self.write([op if id(op[8]) not in skip else (_no_set, *op[1:]) for op in self._writes])

    def _joined(self, index: int, status: int, function: str, t: float, h: float) -> None:
        """Check a remote step's outcome (its pending sets, doStep, gets: after the step,
        the FMU is at t + h)."""
        s = self.slaves[index]
        if status <= _WARNING:
            s.time = t + h
            return
        if function == "fmi2DoStep":
            self._step_failed(index, status, t, h)
        s.time = t + h if function.startswith("fmi2Get") else t
        raise s.failure(function, status, s.when())

    def _step_failed(self, index: int, status: int, t: float, h: float):
        error = self.slaves[index].failure("fmi2DoStep", status,
                                           f"at t={t!r} (step size {h:.12g})")
        if status == DISCARD:
            raise StepDiscarded(error, index)
        raise error

    def terminated(self, index: int) -> bool:
        """Whether component ``index``, whose step was discarded, asks to end the
        simulation (``fmi2GetBooleanStatus(fmi2Terminated)``; False when it cannot say)."""
        return bool(self._status(index, "getBooleanStatus", fmi2Terminated))

    def last_successful_time(self, index: int) -> float | None:
        """Component ``index``'s ``fmi2GetRealStatus(fmi2LastSuccessfulTime)`` [s] after a
        discarded step (None when it cannot say)."""
        value = self._status(index, "getRealStatus", fmi2LastSuccessfulTime)
        return float(value) if isinstance(value, (int, float)) else None

    def _status(self, index: int, method: str, kind: int):
        """fmpy's ``method`` (an fmi2Get*Status call) of component ``index`` with ``kind``,
        None when it fails. The master asks this of its own accord, and an FMU may not
        implement the function (FMI 2.0 makes it optional) and say so in an error message:
        what the FMU logs during the call is absorbed (neither kept for error reports nor
        passed to the ``master.fmu`` logger nor printed, ``master.fmi.callbacks``); its
        earlier messages are delivered first."""
        s = self.slaves[index]
        try:
            if s.remote:
                s.fmu.fetch_logs()
            with absorbing():
                return getattr(s.fmu, method)(kind)
        except Exception:
            return None

    # --- single variables (initialization, events) -------------------------------

    def get(self, index: int, kind: str, vrs: list[int]) -> list:
        s = self.slaves[index]
        return s.call(f"fmi2Get{kind}", getattr(s.fmu, f"get{kind}"), vrs, when=s.when())

    def set(self, index: int, variable, value, when: str = "") -> None:
        s = self.slaves[index]
        t = access_type(variable.type)
        s.call(f"fmi2Set{t}", getattr(s.fmu, f"set{t}"), [variable.valueReference], [value],
               when=when or s.when())

    # --- FMU state (rollback) -------------------------------------------------------

    def save_states(self) -> None:
        """fmi2GetFMUstate of every FMU (the previous states are freed)."""
        failure = self.free_states()
        if failure is not None:
            raise failure
        for i, s in enumerate(self.slaves):
            self._states[i] = (s.call("fmi2GetFMUstate", s.fmu.getFMUstate, when=s.when()),
                               s.time)

    def restore_states(self) -> None:
        for s, (state, time) in zip(self.slaves, self._states):
            s.status = "ok" if s.status == "discard" else s.status
            s.call("fmi2SetFMUstate", s.fmu.setFMUstate, state, when=s.when())
            s.time = time

    def free_states(self) -> MasterError | None:
        """fmi2FreeFMUstate of every saved state; the first failure, if any (never raises
        an FMU's failure)."""
        failure = None
        for i, (s, saved) in enumerate(zip(self.slaves, self._states)):
            self._states[i] = None
            if saved is not None and s.fmu is not None and s.status != "fatal":
                try:
                    s.call("fmi2FreeFMUstate", s.fmu.freeFMUstate, saved[0], when=s.when())
                except MasterError as e:
                    failure = failure or e
                except Exception:  # noqa: BLE001
                    pass
        return failure


def _slots(slots: tuple[int, ...]):
    """``slots`` as a slice when they are consecutive (one slice assignment per write)."""
    if slots and list(slots) == list(range(slots[0], slots[0] + len(slots))):
        return slice(slots[0], slots[0] + len(slots))
    return slots


def _tuple_getter(slots: tuple[int, ...]):
    """values -> the sequence of ``values[i]`` for i in ``slots`` (one C call, no Python
    frame: a slice of consecutive slots, else a tuple)."""
    consecutive = _slots(slots)
    return itemgetter(consecutive) if type(consecutive) is slice else itemgetter(*slots)
