"""One FMU instance (an ``fmpy.fmi2.FMU2Slave``), its life cycle and its log.

FMI 2.0 rules for failures are kept: after ``fmi2Error`` the instance is only
freed; after ``fmi2Fatal`` no function of that FMU is called again (not even
``fmi2FreeInstance``; pythonfmu 0.7.0 double-frees Python objects if one
does), so such instances are deliberately left allocated. A failure names the FMI
function and the time the FMU was at (``Slave.time``: the start time until its first
step, then the end of its last step).
"""

from __future__ import annotations

import logging
import os
from collections import deque

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from master.errors import MasterError
from master.fmi.adapter import call_name
from master.fmi.callbacks import absorbed, callbacks_for
from master.fmi.fmicall import buffer_of, exchange_call
from master.fmi import exitguard
from master.fmi.handlers import reassert
from master.fmi.model import FmuModel
from master.fmi.versions import adapted

_LOG = logging.getLogger("master.fmu")
STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
# the start-up calls after which the stop signals' handlers are set again (master.fmi.handlers)
_START = frozenset({"fmi2SetupExperiment", "fmi2EnterInitializationMode",
                    "fmi2ExitInitializationMode"})
_ABANDONED: list[object] = []  # instances after fmi2Fatal, and their logs: kept alive, never freed


class FmuLog:
    """The FMI callbacks of one run: keep each instance's last messages for error reports
    and forward them to the ``master.fmu`` Python logger (OK at DEBUG, others at INFO)."""

    def __init__(self, keep: int = 20):
        self._keep = keep
        self._messages: dict[str, deque[tuple[int, str]]] = {}
        self.callbacks = callbacks_for(self)

    def add(self, instance_name: bytes | None, status: int, message: bytes | None) -> None:
        if absorbed():  # a worker's messages, delivered during a probe (master.fmi.callbacks)
            return
        name = instance_name.decode("utf-8", "replace") if instance_name else "?"
        text = message.decode("utf-8", "replace") if message else ""
        self._messages.setdefault(name, deque(maxlen=self._keep)).append((status, text))
        # failures are quoted in the MasterError; nothing reaches stderr unless logging is set up
        _LOG.log(logging.DEBUG if status == 0 else logging.INFO, "%s: %s", name, text)

    def last(self, instance_name: str) -> str | None:
        """The instance's last message of the highest status it logged recently."""
        messages = self._messages.get(instance_name)
        if not messages:
            return None
        worst = max(s for s, _ in messages)
        return next(t for s, t in reversed(messages) if s == worst)


class Slave:
    """An FMU instance named after its component; ``remote``: in a worker process of its
    own (``master.workers.remote``; ``spin``: its waits spin first)."""

    def __init__(self, name: str, model: FmuModel, log: FmuLog, remote: bool = False,
                 spin: bool = True, worker=None):
        self.name = name
        self.model = model
        self.log = log
        self.remote = remote or worker is not None
        self.spin = spin
        self.fmu = worker  # fmpy's FMU2Slave, or a master.workers.remote.RemoteFmu (``worker``)
        if worker is not None:
            worker.sink = log
        self.solver = None  # a Model Exchange FMU's master.fmi.me.Solver (None: the default)
        self.state = "new"  # new, instantiated, initializing, initialized, terminated
        self.status = "ok"  # ok, or the worst failure seen: discard, error, fatal
        self.time = 0.0  # the FMU's time [s]: the start time, then where its last step ended
        self._guarded = False  # loaded in this process: its exit() an error (exitguard)

    def start(self) -> None:
        """A remote slave's worker process (started here unless given) starts loading the
        FMU; the others: nothing."""
        if not self.remote:
            return
        if self.fmu is None:
            from master.workers.remote import RemoteFmu

            self.fmu = RemoteFmu(self.name, self.log, spin=self.spin,
                                 label=str(self.model.unzipdir))
        md, model = self.model.description, self.model
        cs = md.coSimulation
        adapter = {"display": model.display, "implementation": model.interface,
                   "solver": self.solver} if model.adapted else None
        self.fmu.when = self.when
        self.fmu.load(guid=md.guid, unzipDirectory=str(model.unzipdir),
                      modelIdentifier=model.model_identifier, adapted=adapter,
                      serializable=bool(cs and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate))

    def instantiate(self, start_time: float, stop_time: float) -> None:
        """Load the binary, instantiate (logging on) and set up the experiment."""
        md = self.model.description
        self.time = start_time
        try:
            if self.remote and self.fmu is not None and self.fmu.crowded():
                self.fmu, self.remote = None, False  # no core to spare: in this process
            if self.remote:
                self.start()
                self.fmu.wait_loaded()
            else:
                cwd = os.getcwd()
                try:
                    if self.model.adapted:
                        self.fmu = adapted(self.model, self.name, self.log, self.solver)
                    else:
                        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(self.model.unzipdir),
                                             modelIdentifier=self.model.model_identifier,
                                             instanceName=self.name)
                finally:  # fmpy stays in the FMU's binaries folder when the library fails to load
                    os.chdir(cwd)
                    reassert()  # its library's constructors may have set handlers of their own
                exitguard.arm()   # an exit() of the FMU's is now an error (master.fmi.exitguard)
                self._guarded = True
        except MasterError:
            self.close()
            raise
        except Exception as e:
            self.close()
            raise MasterError(f"component '{self.name}': cannot load {self.model.display}: {e}") from None
        try:
            self.fmu.instantiate(callbacks=self.log.callbacks, loggingOn=True)
        except Exception:
            self.fmu.freeLibrary()
            self.fmu = None
            self._unguard()
            raise self.failure("fmi2Instantiate", None, self.when()) from None
        finally:
            if not self.remote:
                reassert()
        self.state = "instantiated"
        self.call("fmi2SetupExperiment", self.fmu.setupExperiment, None, start_time, stop_time,
                  when=self.when())

    def when(self) -> str:
        """When a call is made, for messages: the FMU's time and, before its first step,
        the phase, e.g. ``at t=0.0 (during initialization)``."""
        phase = {"new": " (before initialization)", "instantiated": " (before initialization)",
                 "initializing": " (during initialization)"}.get(self.state, "")
        return f"at t={self.time!r}{phase}"

    def termination(self) -> str | None:
        """How an adapted FMU asked to end the run, in its standard's words (None: an FMI
        2.0 co-simulation FMU, whose way is fmi2Terminated)."""
        if not self.model.adapted or self.fmu is None:
            return None
        return self.fmu.termination() if self.remote else self.fmu.ended_by

    def call(self, function: str, method, *args, when: str = ""):
        """Call an fmpy method; an FMI failure becomes a MasterError quoting the FMU's log."""
        try:
            return method(*args)
        except FMICallException as e:
            raise self.failure(function, e.status, when, e.function) from None
        finally:
            if function in _START and not self.remote:
                reassert()

    def exchange(self, direction: str, kind: str, vrs):
        """(function, component, n, buffer) to call fmi2``direction````kind`` (Get or Set
        of Real, ...) of ``vrs`` as ``function(component, vrs, n, buffer)`` every step."""
        if self.remote or self.model.adapted:
            return self.fmu.exchange(direction, kind, vrs)
        function, component, n = exchange_call(self.fmu, f"fmi2{direction}{kind}", len(vrs))
        return function, component, n, buffer_of(kind, len(vrs))

    def failure(self, function: str, status: int | None, when: str,
                failed: str | None = None) -> MasterError:
        """Note a failed FMI call and describe it for the user: ``function`` as FMI 2.0
        names it; ``failed``: the function that failed, as fmpy names it, if known (an
        adapted FMU's message names its own standard's function, ``call_name``)."""
        raised = None  # a worker's step that raised: its message (a local one propagates)
        if self.remote and self.fmu is not None:
            told, raised = self.fmu.step_failure()
            failed = failed or told
            if getattr(self.fmu, "failed", None) and not self.model.adapted:
                function, self.fmu.failed = self.fmu.failed, None  # e.g. a pending set's
        if self.model.adapted:
            if not self.remote and self.fmu is not None:
                failed = failed or getattr(self.fmu, "failed_call", None)
                self.fmu.failed_call = None
            function = call_name(self.model, function, failed)
        if self.remote and self.fmu is not None:
            try:
                self.fmu.fetch_logs()
            except MasterError:
                pass
        if raised is not None:
            return MasterError(raised)
        label = STATUS[status] if status is not None and 0 <= status < len(STATUS) else (
            "NULL instance" if function.endswith("Instantiate") else "failure")
        if label in ("discard", "error", "fatal") and STATUS.index(label) > STATUS.index(self.status):
            self.status = label
        message = self.log.last(self.name)
        text = f"component '{self.name}': {function} failed ({label})"
        text += f" {when}" if when else ""
        return MasterError(text + (f": {message}" if message else ""))

    def close(self, corrupted: bool = False) -> MasterError | None:
        """Terminate (if initialized and healthy) and free the instance; never raises an
        FMU's failure: returns the failure of fmi2Terminate or fmi2FreeInstance, if any (a
        worker that crashes, hangs past its time limit or no longer answers included). A
        KeyboardInterrupt (a signal) in one of them is raised after the rest is done.

        ``corrupted`` (another instance of the same FMU reported fmi2Fatal) or a
        fatal status of its own (fmi2Terminate's included) leaves the instance
        allocated, as FMI 2.0 asks: no further call, not even fmi2FreeInstance.
        """
        if self.fmu is None:
            return None
        failure = interrupted = None
        if not corrupted and self.status != "fatal":
            if self.state == "initialized" and self.status in ("ok", "discard"):
                try:
                    self.call("fmi2Terminate", self.fmu.terminate, when=self.when())
                    self.state = "terminated"
                except MasterError as e:
                    failure = e
                except KeyboardInterrupt as e:
                    interrupted = e
                except Exception:  # noqa: BLE001 - a bug of fmpy's: the instance is freed anyway
                    pass
            if self.status != "fatal":
                try:
                    self.call("fmi2FreeInstance", self.fmu.freeInstance, when=self.when())
                except MasterError as e:
                    failure = failure or e
                except KeyboardInterrupt as e:
                    interrupted = interrupted or e
                except Exception:  # noqa: BLE001
                    pass
        fmu, self.fmu = self.fmu, None
        if self.remote:  # its process ends with it (fatal: it frees nothing more)
            fmu.close()
        elif corrupted or self.status == "fatal":
            _ABANDONED.append((fmu, self.log))
        self._unguard()
        if interrupted is not None:
            raise interrupted
        return failure

    def _unguard(self) -> None:
        """The FMU's calls are over: its exit() no longer guarded (``exitguard``)."""
        if self._guarded:
            self._guarded = False
            exitguard.disarm()

    def kill(self) -> None:
        """Stop a remote slave's worker process now, whatever it is doing (never raises)."""
        if self.fmu is not None and self.remote:
            fmu, self.fmu = self.fmu, None
            fmu.kill()
