"""FMU instances in worker processes, stepped in parallel with the master's own.

FMUs in one process step one after the other: pythonfmu FMUs even share one Python
interpreter and its lock. An FMU in a worker process of its own steps while the master
steps the others (Jacobi), so a macro step costs about the slowest of the two sides
instead of their sum. A worker also contains its FMU's crashes: the run stops with an
error naming the component instead of the master dying.

``RemoteFmu`` stands in for ``fmpy.fmi2.FMU2Slave`` (the methods the master calls) and
talks to one worker (``serve``), which holds the real FMU2Slave:

* The exchange of every macro step goes through shared memory (a memfd both map), without
  pickling: the master writes the connected inputs into the worker's buffers and marks
  them pending (``exchange``'s set function), posts ``(t, h)`` (``post``), steps its own
  FMUs, then waits (``join``). The worker sets the pending inputs, calls fmi2DoStep, gets
  every bound output group into its buffers and signals back (from C where it can,
  ``master.workers.native``: the same calls without the interpreter between them); the
  master reads the outputs straight from those buffers. Both sides wait on POSIX process-shared
  semaphores in that memory (``sem_post``/``sem_trywait``/``sem_timedwait`` through
  ctypes; they also order the memory accesses), spinning first, for as long as spinning
  recently paid (``_Semaphore.wait``): a hand-over then costs well under a microsecond,
  and no system call, when each side has a core of its own, and a busy machine is not
  made busier.
* When the hand-over does not pay (the machine is busy: the worker's step no longer
  overlaps the master's work but waits for a core), the FMU moves into the master's
  process (``localize``: its state serialized in the worker and set in a new instance
  here; ``master.workers.handover`` decides), and the run goes on serially, with the same
  results. Only for FMUs that can serialize their state, and only when ``fallback``.
* Every other call (instantiation, initialization, single gets and sets, FMU states,
  terminate, free) is a request over a socket pair: method name and arguments pickled,
  answered with the result or the FMI status, plus the FMU's log messages since the last
  answer.

The worker is ``python -m master.workers.remote SPEC``, started with ``subprocess`` (a fresh
interpreter that does not import the master's main module, unlike multiprocessing's
spawn), as soon as the master knows it is wanted; it imports fmpy meanwhile and loads and
instantiates the FMU ``load`` names while the master instantiates the others. It
ignores Ctrl-C, SIGTERM and SIGHUP (the master handles them and stops the worker) and
ends when the master's process does (checked whenever it blocks, at least every
``_POLL_S``). Before each FMU call the worker notes which one it makes (stage and group
in the shared control words), so a worker that dies or hangs is reported with the FMI
function it was in. ``timeout``: seconds the master waits for any one call (None: no
limit); past it the worker is killed and the call named. A wait interrupted (Ctrl-C, a
signal) leaves the worker out of step: it is killed, never waited for again.
"""

from __future__ import annotations

import ctypes
import mmap
import os
import pickle
import signal
import socket
import subprocess
import sys
import logging
import tempfile
import time
from collections import deque
from ctypes import c_double, c_int32, c_int8, c_long, c_ubyte
from multiprocessing.connection import Connection
from pathlib import Path

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2True

from master.errors import MasterError
from master.workers import children
from master.fmi.callbacks import callbacks_for
from master.fmi.fmicall import (CTYPE, WARNING, WIDE as WIDE_TYPES, buffer_of, exchange_call,
                                raw_function, value_references)

_LOG = logging.getLogger("master")
_ERROR = 3  # fmi2Error

# Shared memory: a header, then the value buffers of the bound groups.
_TIME = 0            # c_double[2]: t, h of the posted step
_CONTROL = 16        # c_int32[4]: command, status, failed stage, failed group
_PENDING = 32        # c_int8[_MAX_SETS]: set group g has new values
_MAX_SETS = 96
_GO = 128            # sem_t: the master posted a step or a request
_BEGUN = 160         # c_int32: the worker has read the request sent last (its time limit runs)
_DONE = 192          # sem_t: the worker finished a step
_DATA = 256
STEP, REQUEST = 1, 2
_STAGE_SET, _STAGE_STEP, _STAGE_GET, _STAGE_REQUEST = 1, 2, 3, 4
# a request's FMI function (the worker's own requests: the calls they make), for messages
_FMI_NAME = {"load": "fmi2Instantiate", "instantiated": "fmi2Instantiate",
             "getFMUstate": "fmi2GetFMUstate", "setFMUstate": "fmi2SetFMUstate",
             "freeFMUstate": "fmi2FreeFMUstate", "serialize": "fmi2SerializeFMUstate"}

_KEPT_MESSAGES = 1000  # log messages a worker holds between two requests
_SPIN = 200          # at most this many non-blocking tries before blocking (50-120 us)
_SOON_S = 100e-6     # a blocking wait that ended sooner: spinning would have caught it
_SPIN_S = 100e-6     # the C loop's (master.workers.native) longest spin before blocking
_BUSY = 224          # c_double: seconds the worker spent in its steps (its clock)
_LOOP = 232          # c_int32: the loop that made the worker's last step (_LOOPS)
_LOOPS = {1: "C", 2: "Python"}
_clock = time.perf_counter
_POLL_S = 0.05       # blocking waits check that the other side is alive this often

# the FMU2Slave methods a worker answers as requests (besides its own requests)
_METHODS = frozenset({
    "setupExperiment", "enterInitializationMode", "exitInitializationMode", "terminate",
    "reset", "freeInstance", "doStep", "getReal", "getInteger", "getBoolean", "getString",
    "setReal", "setInteger", "setBoolean", "setString", "getBooleanStatus", "getRealStatus",
    "getBinary", "setBinary",  # an FMI 3.0 FMU's (master.fmi.adapter)
})
_BEFORE_INITIALIZATION = frozenset({"setupExperiment", "setReal", "setInteger", "setBoolean",
                                    "setString", "setBinary"})
_REQUESTED_KINDS = ("String", "Binary")  # exchanged by requests, not in shared memory


def usable_cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def available() -> str | None:
    """None when worker processes can run here, else why not."""
    if _LIBC is None or not hasattr(_LIBC, "sem_timedwait"):
        return "worker processes need POSIX process-shared semaphores (Linux)"
    return None


def _libc():
    # the process's own symbols (the C library's, and libpthread's where glibc < 2.34 keeps
    # the semaphores there): no ``ctypes.util.find_library``, which runs ``ldconfig -p``
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        for name in ("sem_init", "sem_post", "sem_trywait", "sem_timedwait"):
            getattr(libc, name).argtypes = [ctypes.c_void_p] + (
                [ctypes.c_int, ctypes.c_uint] if name == "sem_init" else
                [ctypes.c_void_p] if name == "sem_timedwait" else [])
            getattr(libc, name).restype = ctypes.c_int
        return libc
    except (OSError, AttributeError):  # pragma: no cover - no POSIX semaphores
        return None


_LIBC = _libc()


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", c_long), ("tv_nsec", c_long)]


class _Semaphore:
    """A POSIX semaphore in shared memory (``sem_init`` with pshared), both processes
    using the same bytes; posting and waiting order the memory accesses around them."""

    def __init__(self, memory, offset: int, create: bool):
        self._address = ctypes.c_void_p(ctypes.addressof(c_ubyte.from_buffer(memory, offset)))
        if create and _LIBC.sem_init(self._address, 1, 0) != 0:
            raise OSError(ctypes.get_errno(), "sem_init failed")
        self._trywait, self._post = _LIBC.sem_trywait, _LIBC.sem_post
        self._timespec = _Timespec()
        self._budget = _SPIN

    def release(self) -> None:
        self._post(self._address)

    def address(self) -> int:
        """The ``sem_t``'s address (for ``master.workers.native``)."""
        return self._address.value

    def wait(self, spin: bool, alive) -> bool:
        """Acquire: when ``spin``, first up to ``_SPIN`` non-blocking tries, as many as
        recent waits showed worth it (all of them after a wait that spinning caught, half
        as many after one it did not, twice as many after a blocking wait that ended
        within ``_SOON_S``); then blocking waits of ``_POLL_S``. False as soon as
        ``alive()`` is False.

        On a busy machine the other side is often waiting for a core, not working:
        spinning for it then only takes the core it waits for (a fixed 20000 tries made
        the paper run 3-15 times slower than one process alone, docs/performance.md)."""
        trywait, address = self._trywait, self._address
        budget = self._budget if spin else 0
        for _ in range(budget):
            if not trywait(address):
                self._budget = _SPIN
                return True
        began = _clock()
        ts = self._timespec
        while True:
            deadline = time.time() + _POLL_S
            ts.tv_sec = int(deadline)
            ts.tv_nsec = int((deadline - ts.tv_sec) * 1e9)
            if not _LIBC.sem_timedwait(address, ctypes.byref(ts)):
                if spin:
                    soon = _clock() - began < _SOON_S
                    self._budget = min(_SPIN, 2 * budget + 8) if soon else budget // 2
                return True
            if not alive():
                return False


class _Shared:
    """The views of one worker's shared memory (both sides build the same)."""

    def __init__(self, memory, create: bool):
        self.memory = memory
        self.time = (c_double * 2).from_buffer(memory, _TIME)
        self.control = (c_int32 * 4).from_buffer(memory, _CONTROL)
        self.pending = (c_int8 * _MAX_SETS).from_buffer(memory, _PENDING)
        self.busy = c_double.from_buffer(memory, _BUSY)
        self.loop = c_int32.from_buffer(memory, _LOOP)
        self.begun = c_int32.from_buffer(memory, _BEGUN)
        self.go = _Semaphore(memory, _GO, create)
        self.done = _Semaphore(memory, _DONE, create)


# Bytes of shared memory per worker (pages are only allocated when used): room for
# 131000 values; groups beyond it are requests.
_SIZE = 1 << 20


def _shared_file(size: int) -> int:
    """A file descriptor of ``size`` zero bytes in memory, to map in both processes."""
    if hasattr(os, "memfd_create"):
        fd = os.memfd_create("master-fmu-worker")
    else:  # pragma: no cover - not Linux
        handle = tempfile.TemporaryFile()
        fd = os.dup(handle.fileno())
        handle.close()
    os.ftruncate(fd, size)
    return fd


class RemoteFmu:
    """An FMU2Slave in a worker process (see the module docstring).

    ``sink`` receives the FMU's log messages (``add(instance, status, message)``, bytes as
    fmpy's callback gives them). ``spin``: whether waits spin before blocking (only
    sensible when the master and its workers each have a core). ``fallback``: the FMU may
    move into the master's process when the hand-over does not pay (``localize``)."""

    def __init__(self, instanceName: str, sink=None, spin: bool = True, label: str = "",
                 fallback: bool = False, timeout: float | None = None):
        """Start the worker process; it imports what it needs meanwhile and loads the FMU
        that ``load`` names. ``label`` (e.g. the run's folder) goes into the worker's
        command line, to tell workers apart in ``ps``."""
        self.name = instanceName
        self.sink = sink
        self._spin = spin
        self.timeout = timeout
        self.when = lambda: ""  # the FMU's time and phase, for messages (the Slave's ``when``)
        self._method, self._group = "load", None  # the request last sent (for messages)
        self.failed = None  # the FMI function of a failed requested get/set (pending sets first)
        self.fallback = fallback
        if fallback:
            from master.workers.handover import Usage

            self._usage = Usage()  # the others' CPU use from now to the instantiation
        self._size = _SIZE
        fd = _shared_file(self._size)
        self._memory = mmap.mmap(fd, self._size)
        self._shared = _Shared(self._memory, create=True)
        self._used = _DATA
        ours, theirs = socket.socketpair()
        spec = {"instanceName": instanceName, "label": label, "spin": self._spin,
                "memory": fd, "size": self._size, "conn": theirs.fileno()}
        package_root = str(Path(__file__).resolve().parent.parent)
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (package_root, env.get("PYTHONPATH")) if p)
        try:
            # a session of its own: signals to the master's process group (Ctrl-C, kill
            # -TERM -PGID, timeout) reach the master only, which stops the worker
            self._process = subprocess.Popen(
                [sys.executable, "-m", "master.workers.remote", repr(spec)], env=env,
                pass_fds=(fd, theirs.fileno()), stdin=subprocess.DEVNULL,
                start_new_session=True)
        except OSError as e:
            ours.close()
            raise MasterError(f"component '{instanceName}': cannot start a worker process "
                              f"({sys.executable}): {e}") from None
        finally:
            os.close(fd)
            theirs.close()
        self._conn = Connection(ours.detach())
        self._sets = 0
        self._labels: dict[tuple[int, int], str] = {}  # (stage, group) -> FMI function
        self._in_flight = False
        self._fresh = False  # the output buffers hold the values after the last step
        self._broken = False  # a request was interrupted: the connection is out of step
        self._loading = False  # a load was sent; its answer is not read yet
        self._loaded = None
        self._closed = False
        self._local: _Worker | None = None  # the FMU, moved into this process (localize)
        self._stepped = False  # the posted step already ended (localize waited for it)
        self._replay: list[tuple[str, tuple]] | None = []  # calls until initialization
        self._made: list[tuple[str, tuple]] | None = None  # ... once it began: for localize
        self._binds: list[tuple] = []
        self._watch = None  # a master.workers.handover.Watch while the FMU may still move here
        self._types = CTYPE  # the buffers' ctypes (WIDE_TYPES for an adapted FMU)

    def load(self, *, guid: str, unzipDirectory: str, modelIdentifier: str,
             serializable: bool = False, adapted: dict | None = None) -> None:
        """Let the worker load and instantiate the FMU (FMU2Slave's arguments) while the
        master goes on; ``wait_loaded`` reports the outcome. ``serializable``: the FMU
        can get, set and serialize its state (a condition of ``fallback``). ``adapted``:
        an FMU of another FMI version or interface, behind an adapter in the worker
        (``master.fmi.adapter``: ``display``, ``implementation``, ``solver``); its Integers
        are exchanged in 64-bit buffers, and it never moves (no ``fallback``)."""
        if self._loaded is None and not self._loading:
            self._fmu = {"guid": guid, "unzipDirectory": unzipDirectory,
                         "modelIdentifier": modelIdentifier}
            if adapted is not None:
                self._fmu["adapted"] = adapted
                self._types, serializable = WIDE_TYPES, False
            self.fallback = self.fallback and serializable
            if self.fallback:
                from master.workers.handover import Watch

                self._watch = Watch(lambda: self._shared.busy.value)
            try:
                self._send("load", (self._fmu,))
            except BaseException:  # as in _request: its answer would be read as another's
                self._broken = True
                raise
            self._loading = True

    # --- requests over the socket pair ---------------------------------------------------------

    def _finish_load(self) -> None:
        """Read the answer to ``load`` if it is still due."""
        if self._loading:
            self._loading = False
            self._loaded = self._answer(self._receive("load"))

    def _send(self, method: str, args: tuple) -> None:
        if self._broken:
            raise MasterError(f"component '{self.name}': its worker process no longer answers")
        self._fresh = False
        self._method, self._group = method, (args[0] if method == "get" else None)
        self._shared.control[2] = _STAGE_REQUEST  # until the worker says which call it is in
        self._shared.begun.value = 0
        try:
            self._conn.send((method, args))
            self._shared.control[0] = REQUEST
            self._shared.go.release()
        except OSError:
            self._broken = True
            raise self._gone() from None

    def _receive(self, method: str):
        """The worker's answer to ``method``, waited for at most ``timeout`` from when the
        worker read the request (the first, ``load``, waits for the worker's start-up)."""
        deadline = None
        try:
            while not self._conn.poll(_POLL_S):
                if not self._alive():
                    break
                if deadline is None and self.timeout is not None and self._shared.begun.value:
                    deadline = time.monotonic() + self.timeout
                if deadline is not None and time.monotonic() > deadline:
                    raise self._hung()
            return self._conn.recv()
        except (EOFError, OSError):
            self._broken = True
            raise self._gone() from None
        except BaseException:
            self._broken = True
            raise

    def _request(self, method: str, *args):
        """Ask the worker to run ``method``; its result, or FMICallException / MasterError."""
        if self._local is not None:
            return self._answer(self._local.answer(method, args))
        self._finish_load()  # its answer comes first
        if self._replay is not None:  # until initialization: what localize repeats
            if method in _BEFORE_INITIALIZATION:
                self._replay.append((method, args))
            elif method == "enterInitializationMode":
                self._replay.append((method, args))
                self._replay.append(("exitInitializationMode", ()))
                self._replay, self._made = None, self._replay
        if self._in_flight and not self._broken:
            self.join()  # a posted step ends first (its failure is the step's, not ours)
        try:
            self._send(method, args)
            reply = self._receive(method)
        except BaseException:
            # an interrupt (or a failure) anywhere from sending to the answer read leaves
            # the connection out of step: no later request may wait for an answer
            self._broken = True
            raise
        return self._answer(reply)

    def _answer(self, reply):
        kind, payload, logs = reply
        self._deliver(logs)
        if kind == "fmi":
            function, status = payload
            raise FMICallException(function=function, status=status)
        if kind == "error":
            raise MasterError(f"component '{self.name}': {payload}")
        return payload

    def _deliver(self, logs) -> None:
        for instance, status, message in logs:
            self.sink.add(instance, status, message)

    def stepping(self) -> str | None:
        """Which loop made the worker's last step: "C" (``master.workers.native``),
        "Python", or None (no step yet, or the FMU moved into this process)."""
        return None if self._local is not None else _LOOPS.get(self._shared.loop.value)

    def _alive(self) -> bool:
        return self._local is not None or children.running(self._process)

    def _call(self) -> tuple[str, str]:
        """(the FMI function the worker was in, when) from its control words: a step's
        sets and doStep at t, its gets at t + h; a request at the FMU's time."""
        command, _, stage, group = self._shared.control
        if stage == _STAGE_REQUEST:
            method = self._method
            label = _FMI_NAME.get(method) or (self._labels.get((_STAGE_GET, self._group))
                                              if method == "get" else None)
            return label or "fmi2" + method[0].upper() + method[1:], self.when()
        t, h = self._shared.time
        label = "fmi2DoStep" if stage == _STAGE_STEP else self._labels.get((stage, group),
                                                                          "fmi2DoStep")
        if command == REQUEST:  # the inputs set before a request
            return label, self.when()
        return label, f"at t={t + h if stage == _STAGE_GET else t!r}"

    def _gone(self) -> MasterError:
        """The error of a worker that ended (crashed, was killed) inside an FMU call."""
        code = children.wait(self._process, 1.0, group=True)
        how = f"exit code {code}" if code is not None and code >= 0 else (
            f"signal {-code}: {_signal_name(-code)}" if code is not None else "no exit code")
        function, when = self._call()
        return MasterError(f"component '{self.name}': its worker process ended ({how}) during "
                           f"{function} {when}".rstrip())

    def _hung(self) -> MasterError:
        """Kill the worker whose call took longer than ``timeout``; the error naming it."""
        self._broken = True
        function, when = self._call()
        self.kill()
        return MasterError(f"component '{self.name}': {function} did not return within "
                           f"{self.timeout:g} s {when} (--fmu-timeout; its worker process "
                           "was killed)")

    def __getattr__(self, method: str):
        if method not in _METHODS:
            raise AttributeError(method)
        return lambda *args: self._request(method, *args)

    def wait_loaded(self) -> None:
        """Wait until the worker has loaded the FMU (after ``load``); an Exception with the
        reason if not."""
        self._finish_load()
        if self._loaded is not True:
            raise Exception(self._loaded or "the FMU was not loaded")

    def crowded(self) -> bool:
        """With ``fallback``, before the FMU is instantiated: True when other processes
        kept more than ``master.workers.handover.BUSY_CORES`` cores busy since the worker started
        (no core is to spare for it); the worker is then stopped, whatever it is doing (it
        holds nothing yet), and the caller instantiates the FMU in its own process."""
        if not self.fallback or self._loaded is not None or self._closed:
            return False
        from master.workers.handover import BUSY_CORES

        others = self._usage.others(self._process.pid)
        if others is None or others <= BUSY_CORES:
            return False
        self._loading, self._closed, self.fallback, self._watch = False, True, False, None
        children.kill(self._process, group=True)
        self._conn.close()
        _LOG.info("component '%s' runs in the master's process: other processes kept %.1f "
                  "cores busy", self.name, others)
        return True

    def instantiate(self, callbacks=None, loggingOn: bool = True) -> None:
        """The worker instantiated the FMU when it started (logging on, its own callbacks,
        whose messages come to ``sink``); this reports how that went."""
        self.wait_loaded()
        self._request("instantiated")

    def getFMUstate(self) -> int:
        """A handle of an FMU state held by the worker."""
        return self._request("getFMUstate")

    def setFMUstate(self, state: int) -> None:
        self._request("setFMUstate", state)

    def freeFMUstate(self, state: int) -> None:
        self._request("freeFMUstate", state)

    def termination(self) -> str | None:
        """How an adapted FMU asked to end the run (its adapter's ``ended_by``)."""
        return self._request("termination")

    def step_failure(self) -> tuple[str | None, str | None]:
        """What the worker knows of the last failure, then forgets: (the adapted FMU's
        own function that failed, as fmpy names it; the message of a step that raised,
        e.g. CVode's failure), each None when unknown, or when the worker is gone."""
        if self._broken or not self._alive():
            return None, None
        try:
            return self._request("step failure")
        except (MasterError, FMICallException):
            return None, None

    def fetch_logs(self) -> None:
        """Deliver the log messages the worker holds (after a failed step)."""
        if not self._broken and self._alive():
            self._request("logs")

    def freeLibrary(self) -> None:
        self.close()

    # --- the exchange through shared memory ---------------------------------------------

    def exchange(self, direction: str, kind: str, vrs):
        """(function, component, n, buffer) for ``function(component, vrs, n, buffer)``
        as ``master.run.execution`` calls fmpy's fmi2Get/Set ``kind`` of ``vrs``; the buffer
        lies in shared memory. Strings, and groups beyond the shared memory, are requests
        instead."""
        n = len(vrs)
        label = f"fmi2{direction}{kind}"
        room = direction == "Get" or self._sets < _MAX_SETS
        types = self._types
        if kind in _REQUESTED_KINDS or self._used + 8 * n > self._size or not room:
            return (self._requested(direction, kind, list(vrs), n), None, n,
                    buffer_of(kind, n, types=types))
        offset = self._used
        self._used += 8 * n
        buffer = buffer_of(kind, n, self._memory, offset, types)
        group = self._request("bind", direction, kind, list(vrs), offset)
        self._binds.append((direction, kind, list(vrs), offset))
        if direction == "Get":
            self._labels[(_STAGE_GET, group)] = label
            return self._get_function(group), None, n, buffer
        self._sets += 1
        self._labels[(_STAGE_SET, group)] = label
        return self._set_function(group), None, n, buffer

    def _set_function(self, group: int):
        pending = self._shared.pending

        def put(component, vrs, n, buffer):
            pending[group] = 1  # the worker sets them before its next call
            self._fresh = False
            return 0
        return put

    def _get_function(self, group: int):
        def get(component, vrs, n, buffer):
            if self._fresh:
                return 0
            return self._request("get", group)
        return get

    def _requested(self, direction: str, kind: str, vrs: list, n: int):
        """Get/set function for a group without shared buffers: one request per call."""
        def call(component, _vrs, _n, buffer):
            try:
                if direction == "Get":
                    buffer[:] = self._request(f"get{kind}", vrs)
                else:
                    values = buffer[:]
                    if kind == "String":
                        values = [v.decode("utf-8") if v is not None else v for v in values]
                    self._request(f"set{kind}", vrs, values)
                return 0
            except FMICallException as e:
                self.failed = e.function if isinstance(e.function, str) else None
                return e.status
        return call

    def post(self, t: float, h: float) -> None:
        """Start fmi2DoStep(t, h) in the worker (after its pending sets); once the FMU is
        local, ``join`` runs it."""
        shared = self._shared
        shared.time[0] = t
        shared.time[1] = h
        shared.control[0] = STEP
        self._in_flight = True
        if self._local is None:
            shared.go.release()

    def join(self) -> tuple[int, str]:
        """Wait for the posted step: (worst status, the FMI function that had it)."""
        self._in_flight = False
        if self._stepped:  # localize waited for it
            self._stepped = False
            return self._outcome()
        if self._local is not None:
            self._local.step()
            return self._outcome()
        began = time.perf_counter()
        self._wait_step()
        outcome = self._outcome()
        if self._watch is not None and self._watch.joined(time.perf_counter() - began):
            self._watch = None
            if outcome[0] <= WARNING:
                self.localize()
        return outcome

    def _wait_step(self) -> None:
        """Wait for the worker's step (at most ``timeout``); MasterError if it died or took
        too long."""
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        alive = self._alive if deadline is None else (
            lambda: self._alive() and time.monotonic() <= deadline)
        try:
            done = self._shared.done.wait(self._spin, alive)
        except BaseException:  # interrupted: the worker is left inside its step
            self._broken = True
            raise
        if not done:
            self._broken = True
            raise self._gone() if not self._alive() else self._hung()

    def _outcome(self) -> tuple[int, str]:
        control = self._shared.control
        status = control[1]
        if status <= WARNING:
            self._fresh = True
            return status, "fmi2DoStep"
        return status, self._labels.get((control[2], control[3]), "fmi2DoStep")

    # --- falling back to the master's process ---------------------------------------------

    def localize(self) -> bool:
        """Move the FMU into the master's process: a step already posted ends in the
        worker; then a new instance here, made as the worker's was (experiment set-up,
        the values set before initialization, initialization), gets the worker's FMU
        state (serialized there) and the same buffers, and the worker frees its
        instance and ends. False (the worker goes on) when any of it fails."""
        if self._local is not None or self._broken or not self._alive() or self._made is None:
            return False
        posted = self._in_flight
        if posted:  # the step posted runs to its end in the worker; join gives its outcome
            self._wait_step()
            self._in_flight, self._stepped = False, True
        try:
            moved = self._take_over(self._made, self._request("serialize"))
        except Exception:  # noqa: BLE001 - the worker goes on as before
            self._watch, moved = None, False
        finally:
            self._in_flight = posted
        if not moved:
            return False
        _LOG.info("component '%s' moved into the master's process: the hand-over with its "
                  "worker did not pay (a busy machine)", self.name)
        return True

    def _take_over(self, made: list, state: bytes) -> bool:
        """A new instance of the FMU here, ``made`` by those calls, given the FMU state
        ``state`` (serialized) and the worker's buffers, takes the worker's place; the
        worker frees its instance and ends. False (the worker goes on) if it fails."""
        local = _Worker(self._memory, self.name)
        cwd = os.getcwd()
        try:
            try:
                loaded = local.load(self._fmu)
            finally:  # fmpy stays in the FMU's binaries folder when the library fails to load
                os.chdir(cwd)
            if loaded is not True or local.instantiated is not None:
                raise MasterError("cannot load the FMU here")
            for method, args in made:
                local.handle(method, args)
            local.restore(state)
            for bind in self._binds:
                local.bind(*bind)
        except Exception:  # noqa: BLE001 - the worker goes on as before
            local.discard()
            self._watch = None
            return False
        try:
            self._request("freeInstance")
        except Exception:  # noqa: BLE001 - the worker's instance is no longer used
            pass
        self.close()
        self._local, self._closed, self._watch = local, False, None
        self.fallback = False
        return True

    # --- end ------------------------------------------------------------------------------

    def close(self) -> None:
        """Stop the worker (it frees nothing more: free the instance before); never raises;
        again: nothing. A localized FMU: nothing (its instance was freed before)."""
        if self._closed:
            return
        self._closed = True
        if self._local is not None:
            return
        process = self._process
        if self._alive() and not self._broken:
            try:
                if self._in_flight:
                    self._in_flight = False
                    self._shared.done.wait(0, lambda: False)
                self._conn.send(("exit", ()))
                self._shared.control[0] = REQUEST
                self._shared.go.release()
                children.wait(process, 2.0, group=True)
            except Exception:  # noqa: BLE001
                pass
        children.kill(process, group=True)
        self._conn.close()

    def kill(self) -> None:
        """Stop the worker now, whatever it is doing (never raises; again: nothing)."""
        if self._closed:
            return
        self._closed = True
        if self._local is not None:
            return
        children.kill(self._process, group=True)
        self._conn.close()


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return "unknown"


# --- the worker ---------------------------------------------------------------------------

class _LogBuffer:
    """The worker's log sink: messages kept until the next answer carries them; the last
    ``_KEPT_MESSAGES`` when an FMU logs more between two requests (e.g. every step)."""

    def __init__(self):
        self.messages: deque[tuple[bytes, int, bytes]] = deque(maxlen=_KEPT_MESSAGES)

    def add(self, instance_name, status, message) -> None:
        self.messages.append((instance_name, status, message))

    def take(self) -> list:
        messages = list(self.messages)
        self.messages.clear()
        return messages


class _Worker:
    """One FMU2Slave and the groups bound to its shared memory."""

    def __init__(self, memory, instance_name: str):
        self.shared = _Shared(memory, create=False)
        self.memory = memory
        self.instance_name = instance_name
        self.log = _LogBuffer()
        self.step_error: str | None = None  # what a step that raised said (an adapter's)
        self.callbacks = callbacks_for(self.log)
        self.sets: list[tuple] = []
        self.set_functions: list[str] = []  # the FMI function of each set group
        self.gets: list[tuple] = []
        self.states: dict[int, object] = {}
        self.fmu = None
        self.instantiated: tuple | None = None
        self.types = CTYPE  # the buffers' ctypes (WIDE_TYPES for an adapter)
        self._native = None  # master.workers.native's loop for the groups bound so far
        self._native_groups = None

    def load(self, fmu: dict):
        """Load and instantiate the FMU (FMU2Slave's arguments, or an adapter's): True, or
        why not."""
        try:
            self.fmu = self._adapted(**fmu) if "adapted" in fmu else FMU2Slave(
                instanceName=self.instance_name, **fmu)
        except Exception as e:  # noqa: BLE001 - reported to the master
            return str(e) or type(e).__name__
        try:
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        except Exception:  # noqa: BLE001
            self.instantiated = ("fmi2Instantiate", 3)
            return True
        self.do_step = raw_function(self.fmu, "fmi2DoStep")
        self.component = self.fmu.component
        return True

    def _adapted(self, *, unzipDirectory: str, adapted: dict, **_):
        """The adapter (``master.fmi.adapter``) of the FMU extracted in ``unzipDirectory``."""
        from master.fmi.versions import adapted as adapter_of
        from master.fmi.model import read_extracted

        self.types = WIDE_TYPES
        folder = Path(unzipDirectory)
        model = read_extracted(folder, adapted["display"], folder, adapted["implementation"])
        return adapter_of(model, self.instance_name, self.log, adapted.get("solver"))

    def bind(self, direction: str, kind: str, vrs: list, offset: int) -> int:
        buffer = buffer_of(kind, len(vrs), self.memory, offset, self.types)
        if self.types is WIDE_TYPES:  # an adapter: its own get/set through the buffer
            function, component, n, _ = self.fmu.exchange(direction, kind, vrs, buffer)
        else:
            function, component, n = exchange_call(self.fmu, f"fmi2{direction}{kind}",
                                                   len(vrs))
        group = (function, component, value_references(vrs), n, buffer)
        if direction == "Set":
            self.set_functions.append(f"fmi2Set{kind}")
        groups = self.gets if direction == "Get" else self.sets
        groups.append(group)
        return len(groups) - 1

    def native_steps(self, lib, spin: bool, parent: int):
        """``master.workers.native``'s C loop over this FMU's steps (``lib``: its library),
        for the groups bound so far; None: step in Python (no library, an adapter's
        functions, fmpy's call logging)."""
        if (lib is None or self.fmu is None or self.types is WIDE_TYPES
                or self.instantiated is not None):
            return None
        groups = (len(self.sets), len(self.gets))
        if self._native_groups != groups:
            from master.workers import native

            self._native_groups = groups
            self._native = native.stepper(lib, self.shared, self.do_step, self.component,
                                          self.sets, self.gets, spin=spin, parent=parent,
                                          spin_s=_SPIN_S, soon_s=_SOON_S, poll_s=_POLL_S)
        return self._native

    def apply_pending(self) -> tuple[int, int]:
        """Set the pending input groups: (worst status, group of a failure or -1)."""
        pending, control = self.shared.pending, self.shared.control
        for g, (function, component, vrs, n, buffer) in enumerate(self.sets):
            if pending[g]:
                pending[g] = 0
                control[2], control[3] = _STAGE_SET, g
                status = function(component, vrs, n, buffer)
                if status > WARNING:
                    return status, g
        return 0, -1

    def step(self) -> None:
        control = self.shared.control
        status, group = self.apply_pending()
        stage = _STAGE_SET
        if status <= WARNING:
            t, h = self.shared.time
            stage, group = _STAGE_STEP, 0
            control[2], control[3] = stage, group
            try:
                status = self.do_step(self.component, t, h, fmi2True)
            except Exception as e:  # noqa: BLE001 - an adapter's (e.g. CVode's) failure
                self.step_error = str(e) if isinstance(e, MasterError) else (
                    f"fmi2DoStep failed in the worker: {type(e).__name__}: {e}")
                status = _ERROR
            if status <= WARNING:
                worst = status
                for g, (function, component, vrs, n, buffer) in enumerate(self.gets):
                    control[2], control[3] = _STAGE_GET, g
                    status = function(component, vrs, n, buffer)
                    if status > WARNING:
                        stage, group = _STAGE_GET, g
                        break
                else:
                    status = worst
        control[1], control[2], control[3] = status, stage, group

    def answer(self, method: str, args: tuple):
        """The reply to one request: (kind, payload, log messages)."""
        try:
            result = self.handle(method, args)
            kind = "ok"
        except FMICallException as e:
            kind, result = "fmi", (e.function if isinstance(e.function, str) else method, e.status)
        except _Failed as e:
            kind, result = "fmi", e.args
        except Exception as e:  # noqa: BLE001 - a bug or bad request: reported, not fatal
            kind, result = "error", f"{method} failed in the worker: {type(e).__name__}: {e}"
        return kind, result, self.log.take()

    def handle(self, method: str, args: tuple):
        if method == "load":
            return self.load(*args)
        if method == "instantiated":
            if self.instantiated is not None:
                raise _Failed(*self.instantiated)
            return None
        if method == "logs":
            return None
        if method == "termination":  # how an adapted FMU asked to end the run
            return getattr(self.fmu, "ended_by", None)
        if method == "step failure":  # what the last failure was, then forgotten
            told = (getattr(self.fmu, "failed_call", None), self.step_error)
            self.step_error = None
            if told[0] is not None:
                self.fmu.failed_call = None
            return told
        status, group = self.apply_pending()
        if status > WARNING:
            raise _Failed(self.set_functions[group], status)
        self.shared.control[2] = _STAGE_REQUEST
        if method == "bind":
            return self.bind(*args)
        if method == "get":
            function, component, vrs, n, buffer = self.gets[args[0]]
            return function(component, vrs, n, buffer)
        if method == "getFMUstate":
            handle = len(self.states) + 1
            while handle in self.states:
                handle += 1
            self.states[handle] = self.fmu.getFMUstate()
            return handle
        if method == "setFMUstate":
            return self.fmu.setFMUstate(self.states[args[0]])
        if method == "freeFMUstate":
            return self.fmu.freeFMUstate(self.states.pop(args[0]))
        if method == "serialize":
            state = self.fmu.getFMUstate()
            try:
                return self.fmu.serializeFMUstate(state)
            finally:
                self.fmu.freeFMUstate(state)
        if method in _METHODS:
            return getattr(self.fmu, method)(*args)
        raise ValueError(f"unknown request {method!r}")

    def restore(self, serialized: bytes) -> None:
        """Set the FMU state ``serialized`` (by another instance of the same FMU)."""
        state = self.fmu.deSerializeFMUstate(serialized)
        try:
            self.fmu.setFMUstate(state)
        finally:
            self.fmu.freeFMUstate(state)

    def discard(self) -> None:
        """Free the instance, if there is one (never raises)."""
        if self.fmu is not None and self.instantiated is None:
            try:
                self.fmu.freeInstance()
            except Exception:  # noqa: BLE001
                pass


class _Failed(Exception):
    """An FMI failure found by the worker itself: (function, status)."""


def serve(spec: dict) -> None:
    """A worker process's main loop (``python -m master.workers.remote SPEC``, started by
    ``RemoteFmu``)."""
    # a signal to the whole job (systemd's control group, Slurm) reaches this process too:
    # the master handles it and stops us
    for stop in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(stop, signal.SIG_IGN)
    parent = os.getppid()
    memory = mmap.mmap(spec["memory"], spec["size"])
    conn = Connection(spec["conn"])
    worker = _Worker(memory, spec["instanceName"])
    shared = worker.shared
    control, spin = shared.control, spec["spin"]

    def alive() -> bool:
        return os.getppid() == parent

    # the C loop over the steps (compiled now if need be: before any request is timed)
    from master.workers import native

    lib = native.library()
    busy, clock = shared.busy, time.perf_counter
    while shared.go.wait(spin, alive):
        if control[0] == STEP:
            steps = worker.native_steps(lib, spin, parent)
            shared.loop.value = 2 if steps is None else 1
            if steps is None:
                began = clock()
                worker.step()
                busy.value += clock() - began
                shared.done.release()
                continue
            if not steps():  # every step until a request comes
                break
        try:
            method, args = conn.recv()
        except (EOFError, OSError):
            break
        shared.begun.value = 1
        if method == "exit":
            break
        try:
            conn.send(worker.answer(method, args))
        except (OSError, pickle.PicklingError):
            break


if __name__ == "__main__":
    import ast

    serve(ast.literal_eval(sys.argv[1]))
