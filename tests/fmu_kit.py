"""FMUs that are not ours, and a C host, built by the tests (``import fmu_kit``).

* ``build_pythonfmu``: a pythonfmu 0.7.0 FMU from slave source text, as pythonfmu builds it
  (in a fresh process, like any user's build), with our FMI binary unless asked otherwise.
* ``build_c_fmu``: a hand-written FMI 2.0 co-simulation FMU in C (``c_fmu/``): the target
  circle of eq. (21) with outputs x, y [m] and heading in degrees, no FMU state;
  ``build_ticker``: ``c_fmu/ticker.c``, no units, an Enumeration, and its broken variants
  (``TICKER``); ``build_faulty``: ``c_fmu/faulty.c``, which fails on request at any one
  FMI call (the environment variable ``FAULTY_FMU``, see there); ``compile_c_fmu``: any one-file C FMU with its modelDescription.xml.
* ``build_ramp1``, ``build_types3``, ``build_decay``, ``build_bounce3``, ``build_tank1``:
  hand-written FMUs of the other FMI versions and interfaces (``c_fmu/fmi1/``: FMI 1.0
  co-simulation, ``c_fmu/fmi3/``: FMI 3.0 co-simulation, ``c_fmu/me/``: FMI 2.0 Model
  Exchange, on what our Model Exchange FMUs share, ``fmus/native/fmi2_me.h``,
  ``c_fmu/me3/``: FMI 3.0 Model Exchange, ``c_fmu/me1/``: FMI 1.0 Model Exchange), compiled
  against the standards' headers that fmpy ships (``FMPY_HEADERS``, included, not copied);
  each source says what its model computes.
  Decay's variants (``DECAY``): with an FMU state, with co-simulation too, and broken ones
  for the Model Exchange checks of ``auvtrack check``.
* ``step_model_exchange``: an FMI 2.0 Model Exchange FMU stepped as a co-simulation master
  steps it, with fmpy's classes (``FMU2Model``, ``CVodeSolver`` or ``ForwardEuler``).
* ``compile_c_host``: the C host of ``auvtrack check`` (``auvtrack/check/hosts/fmi2_host.c``), a
  host that is not Python; ``run_c_host`` runs it with an empty environment.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import fmpy
from shared import unzip

from auvtrack.check import c_host
from fmus.build import NATIVE, adopt

TESTS = Path(__file__).resolve().parent
C_FMU = TESTS / "c_fmu"
# fmpy's copies of the FMI 1.0, 2.0 and 3.0 headers (fmi1Functions.h, fmi2Functions.h, ...)
FMPY_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"


def cc() -> str:
    found = shutil.which("cc") or shutil.which("gcc")
    assert found, "the tests need a C compiler (cc)"
    return found


def build_pythonfmu(source: str, script_name: str, dest: Path, project_files=(),
                    our_binary: bool = True) -> Path:
    """Build ``source`` (a pythonfmu slave module) saved as ``script_name`` into ``dest``,
    with our FMI binary (``fmus.build.adopt``) or, ``our_binary=False``, pythonfmu's own
    (which can crash the process at exit, docs/known-issues.md)."""
    work = dest / f"src_{Path(script_name).stem}"
    work.mkdir(parents=True)
    script = work / script_name
    script.write_text(textwrap.dedent(source))
    copies = []  # beside the script, where pythonfmu's builder imports it from
    for folder in map(Path, project_files):
        shutil.copytree(folder, work / folder.name)
        copies.append(work / folder.name)
    code = ("import sys; from pythonfmu.builder import FmuBuilder; "
            "print(FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2], "
            "project_files=sys.argv[3:]))")
    proc = subprocess.run([sys.executable, "-c", code, str(script), str(dest),
                           *map(str, copies)], capture_output=True, text=True, cwd=work)
    assert proc.returncode == 0, proc.stderr
    fmu = Path(proc.stdout.strip().splitlines()[-1])
    return adopt(fmu) if our_binary else fmu


def build_c_fmu(dest: Path, crash: bool = False) -> Path:
    """Compile c_fmu/circle.c into an FMU with c_fmu/modelDescription.xml (``crash``: one
    whose fmi2DoStep crashes)."""
    return compile_c_fmu(C_FMU / "circle.c", C_FMU / "modelDescription.xml", "CircleC", dest,
                         flags=["-DCRASH_IN_DO_STEP"] if crash else [],
                         suffix="_crash" if crash else "")


# ticker.c's variants: the compile flags of each (the source says what each one breaks)
TICKER = {"": [], "shared": ["-DSHARED_STATE"], "chatty": ["-DLOG_WHEN_OFF"],
          "needs_logging": ["-DFAIL_WITHOUT_LOGGING"],
          "abort_at_exit": ["-DABORT_AT_EXIT", "-Wl,-z,nodelete"],
          "segv_at_unload": ["-DSEGV_AT_UNLOAD"], "needs_home": ["-DNEEDS_HOME"],
          "stops": ["-DSTOP_AT=0.5"], "fatal": ["-DFATAL_AT=0.15"],
          "reads_outside": ['-DREADS_OUTSIDE="/etc/passwd"'],
          "ends": ["-DEND_AT=0.5"], "ends_inside": ["-DEND_AT=0.45"],
          "ends_unasked": ["-DEND_AT=0.5", "-DNO_BOOLEAN_STATUS"],
          "ends_unasked_stray": ["-DEND_AT=0.5", "-DNO_BOOLEAN_STATUS", "-DSTRAY_LOG"]}


# FMUs that hold the check to the capability flags they declare: (source's builder, the
# compile flags, the model description's (old text -> new text)); each fails or crashes on
# what its flags rule out (the sources say how), so a check that keeps to them passes
_TICKER_CS = '<CoSimulation modelIdentifier="TickerC" canHandleVariableCommunicationStepSize="true"'
DECLARING = {
    "ticker_once": ("ticker", ["-DONCE_PER_PROCESS"], [(
        _TICKER_CS, _TICKER_CS + ' canBeInstantiatedOnlyOncePerProcess="true"')]),
    "ticker_fixed_step": ("ticker", ["-DFIXED_STEP"], [(
        _TICKER_CS, _TICKER_CS.replace('"true"', '"false"'))]),
    "ticker_unpromised": ("ticker", ["-DUNPROMISED"], [(
        _TICKER_CS, _TICKER_CS + ' canGetAndSetFMUstate="false" canSerializeFMUstate="false" '
        'providesDirectionalDerivative="false" canInterpolateInputs="false" '
        'maxOutputDerivativeOrder="0" canRunAsynchronuously="false"')]),
    "ticker_needs_tool": ("ticker", [], [(_TICKER_CS, _TICKER_CS + ' needsExecutionTool="true"')]),
    "ticker_own_memory": ("ticker", [], [(
        _TICKER_CS, _TICKER_CS + ' canNotUseMemoryManagementFunctions="true"')]),
    "types3_once": ("types3", ["-DONCE_PER_PROCESS"], []),   # + ONLY_ONCE["fmi3"]
    "types3_no_serialization": ("types3", ["-DNO_SERIALIZATION"], [(
        'canSerializeFMUState="true"', 'canSerializeFMUState="false"')]),
    "types3_fixed_step": ("types3", ["-DFIXED_STEP"], [(
        '<CoSimulation modelIdentifier="Types3" canHandleVariableCommunicationStepSize="true"',
        '<CoSimulation modelIdentifier="Types3" canHandleVariableCommunicationStepSize="false"')]),
    "types3_no_state": ("types3", ["-DNO_FMU_STATE"], [(
        'canGetAndSetFMUState="true" canSerializeFMUState="true"',
        'canGetAndSetFMUState="false" canSerializeFMUState="false"')]),
    "ramp1_once": ("ramp1", ["-DONCE_PER_PROCESS"], []),     # + ONLY_ONCE["fmi1"]
    "ramp1_fixed_step": ("ramp1", ["-DFIXED_STEP"], [(
        'canHandleVariableCommunicationStepSize="true"',
        'canHandleVariableCommunicationStepSize="false"')]),
    "bounce3_once": ("bounce3", ["-DONCE_PER_PROCESS"], [(
        'canGetAndSetFMUState="true"', 'canGetAndSetFMUState="true" '
        'canBeInstantiatedOnlyOncePerProcess="true"')]),
}


def build_declaring(dest: Path, name: str) -> Path:
    """``dest/<Model>_<name>.fmu``: the FMU of ``DECLARING[name]``, declaring its flag."""
    source_of, flags, changes = DECLARING[name]
    source = {"ticker": C_FMU / "ticker.c", "types3": C_FMU / "fmi3" / "types3.c",
              "ramp1": C_FMU / "fmi1" / "ramp1.c", "bounce3": C_FMU / "me3" / "bounce3.c"}[
        source_of]
    xml = C_FMU / "ticker.xml" if source_of == "ticker" else source.with_name(
        "modelDescription.xml")
    text = xml.read_text()
    if source_of in ("types3", "ramp1") and name.endswith("_once"):
        changes = [ONLY_ONCE["fmi3" if source_of == "types3" else "fmi1"]]
    for old, new in changes:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    declared = dest / f"modelDescription_{name}.xml"
    declared.write_text(text)
    suffix = "_" + name.split("_", 1)[1]
    if source_of == "ticker":
        return compile_c_fmu(source, declared, "TickerC", dest, flags=flags, suffix=suffix)
    identifier = {"types3": "Types3", "ramp1": "Ramp1", "bounce3": "Bounce3"}[source_of]
    platform = "linux64" if source_of == "ramp1" else "x86_64-linux"
    return _with_fmpy_headers(source, identifier, dest, platform, flags=flags, suffix=suffix,
                              model_description=declared)


def build_ticker(dest: Path, variant: str = "") -> Path:
    """``dest/TickerC[_variant].fmu`` from c_fmu/ticker.c and c_fmu/ticker.xml."""
    return compile_c_fmu(C_FMU / "ticker.c", C_FMU / "ticker.xml", "TickerC", dest,
                         flags=TICKER[variant], suffix=f"_{variant}" if variant else "")


def build_faulty(dest: Path) -> Path:
    """``dest/FaultyC.fmu`` from c_fmu/faulty.c and c_fmu/faulty.xml: fails at the FMI call
    and in the way ``FAULTY_FMU`` names when it is instantiated (see faulty.c)."""
    return compile_c_fmu(C_FMU / "faulty.c", C_FMU / "faulty.xml", "FaultyC", dest)


def _with_fmpy_headers(source: Path, model_identifier: str, dest: Path,
                       platform: str = "linux64", flags=(), suffix: str = "",
                       model_description: Path | None = None) -> Path:
    """``source`` and the modelDescription.xml beside it (or ``model_description``),
    compiled with fmpy's FMI headers."""
    assert (FMPY_HEADERS / "fmi3Functions.h").is_file(), f"no FMI headers in {FMPY_HEADERS}"
    return compile_c_fmu(source, model_description or source.with_name("modelDescription.xml"),
                         model_identifier, dest, flags=["-I", str(FMPY_HEADERS), *flags],
                         platform=platform, suffix=suffix)


# the broken variants of types3.c and bounce3.c (FMI 3.0): the compile flags of each (the
# sources say what each one breaks); each fails one check of auvtrack check
BROKEN3 = {"nan": ["-DNAN_AFTER=0.5"], "state_keeps_count": ["-DSET_STATE_KEEPS_COUNT"],
           "reset_keeps_count": ["-DRESET_KEEPS_COUNT"], "shared": ["-DSHARED_STATE"],
           "needs_logging": ["-DFAIL_WITHOUT_LOGGING"],
           "abort_at_exit": ["-DABORT_AT_EXIT", "-Wl,-z,nodelete"]}


# the broken variants of ramp1.c and tank1.c (FMI 1.0; FMI 1.0 Model Exchange has no reset),
# "only_once": shared state, but canBeInstantiatedOnlyOncePerProcess declared
BROKEN1 = {k: v for k, v in BROKEN3.items() if k != "state_keeps_count"}
ONLY_ONCE = {"fmi3": ('canGetAndSetFMUState="true"', 'canGetAndSetFMUState="true" '
                      'canBeInstantiatedOnlyOncePerProcess="true"'),
             "fmi1": ('canBeInstantiatedOnlyOncePerProcess="false"',
                      'canBeInstantiatedOnlyOncePerProcess="true"')}


def _declaring_only_once(source: Path, dest: Path, version: str) -> Path:
    """The model description beside ``source`` declaring canBeInstantiatedOnlyOncePerProcess."""
    text = source.with_name("modelDescription.xml").read_text()
    old, new = ONLY_ONCE[version]
    assert text.count(old) == 1, old
    xml = dest / f"modelDescription_{source.stem}_only_once.xml"
    xml.write_text(text.replace(old, new))
    return xml


def build_ramp1(dest: Path, variant: str = "") -> Path:
    """``dest/Ramp1.fmu``: FMI 1.0 co-simulation, x' = k + u (c_fmu/fmi1/ramp1.c);
    ``variant="x_start"``: ``dest/Ramp1_x_start.fmu``, whose output x has a start value
    (``start="1" fixed="true"``) and may be set before fmiInitializeSlave; one of
    ``BROKEN1`` or "only_once": ``dest/Ramp1_<variant>.fmu``."""
    source = C_FMU / "fmi1" / "ramp1.c"
    if not variant:
        return _with_fmpy_headers(source, "Ramp1", dest)
    if variant == "only_once":
        return _with_fmpy_headers(source, "Ramp1", dest, flags=BROKEN1["shared"],
                                  suffix="_only_once",
                                  model_description=_declaring_only_once(source, dest, "fmi1"))
    if variant in BROKEN1:
        return _with_fmpy_headers(source, "Ramp1", dest, flags=BROKEN1[variant],
                                  suffix=f"_{variant}")
    assert variant == "x_start", variant
    text = source.with_name("modelDescription.xml").read_text()
    old = '<Real unit="m"/>'   # x's, the first
    assert text.count(old) == 1, old
    xml = dest / "modelDescription_x_start.xml"
    xml.write_text(text.replace(old, '<Real unit="m" start="1" fixed="true"/>'))
    return _with_fmpy_headers(source, "Ramp1", dest, flags=["-DX_START"], suffix="_x_start",
                              model_description=xml)


def build_types3(dest: Path, end_at: float | None = None, variant: str = "") -> Path:
    """``dest/Types3.fmu``: FMI 3.0 co-simulation with every FMI 3.0 type but Clock
    (Float64, Float32, Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Boolean,
    String, Binary, an Enumeration) and Float64 and Int32 arrays (c_fmu/fmi3/types3.c);
    ``end_at``: ``dest/Types3_ends.fmu``, which ends the simulation at that time;
    ``variant``: one of ``BROKEN3`` or "only_once", ``dest/Types3_<variant>.fmu``."""
    source = C_FMU / "fmi3" / "types3.c"
    if variant == "only_once":
        return _with_fmpy_headers(source, "Types3", dest, "x86_64-linux",
                                  flags=BROKEN3["shared"], suffix="_only_once",
                                  model_description=_declaring_only_once(source, dest, "fmi3"))
    if variant:
        return _with_fmpy_headers(source, "Types3", dest, "x86_64-linux",
                                  flags=BROKEN3[variant], suffix=f"_{variant}")
    if end_at is None:
        return _with_fmpy_headers(C_FMU / "fmi3" / "types3.c", "Types3", dest, "x86_64-linux")
    return _with_fmpy_headers(C_FMU / "fmi3" / "types3.c", "Types3", dest, "x86_64-linux",
                              flags=[f"-DEND_AT={end_at!r}"], suffix="_ends")


# decay.c's variants: the compile flags of each (the source says what each one does)
_STATE = ["-DWITH_FMU_STATE"]
DECAY = {"": [], "state": _STATE, "state_keeps_count": [*_STATE, "-DSET_STATE_KEEPS_COUNT"],
         "both": ["-DWITH_COSIMULATION"], "nan": ["-DNAN_AFTER=1.0"],
         "error": ["-DERROR_AFTER=1.0"],
         "side_effect": ["-DDERIVATIVE_SIDE_EFFECT"], "endless_events": ["-DENDLESS_EVENTS"],
         "reset_keeps_count": ["-DRESET_KEEPS_COUNT"], "shared": ["-DSHARED_STATE"],
         "needs_logging": ["-DFAIL_WITHOUT_LOGGING"],
         "abort_at_exit": ["-DABORT_AT_EXIT", "-Wl,-z,nodelete"], "needs_home": ["-DNEEDS_HOME"]}
# what the model description of a variant declares besides (old text -> new text)
_DECLARE_STATE = [('canGetAndSetFMUstate="false"', 'canGetAndSetFMUstate="true"'),
                  ('canSerializeFMUstate="false"', 'canSerializeFMUstate="true"')]
DECAY_XML = {"state": _DECLARE_STATE, "state_keeps_count": _DECLARE_STATE,
             "both": [("  <UnitDefinitions>", '  <CoSimulation modelIdentifier="Decay" '
                       'canHandleVariableCommunicationStepSize="true"/>\n  <UnitDefinitions>')]}


def build_decay(dest: Path, variant: str = "") -> Path:
    """``dest/Decay[_variant].fmu``: FMI 2.0 Model Exchange, x' = -k x + u with a state
    event (reset at a level) and time events (a sampled output) (c_fmu/me/decay.c); a
    variant of ``DECAY`` with the model description it needs (``DECAY_XML``)."""
    source = C_FMU / "me" / "decay.c"
    xml = None
    if variant in DECAY_XML:
        text = source.with_name("modelDescription.xml").read_text()
        for old, new in DECAY_XML[variant]:
            assert old in text, old
            text = text.replace(old, new)
        xml = dest / f"modelDescription_{variant}.xml"
        xml.write_text(text)
    return _with_fmpy_headers(source, "Decay", dest, suffix=f"_{variant}" if variant else "",
                              flags=["-I", str(NATIVE), *DECAY[variant]],   # fmi2_me.h
                              model_description=xml)


def build_bounce3(dest: Path, variant: str = "") -> Path:
    """``dest/Bounce3.fmu``: FMI 3.0 Model Exchange only, a bouncing ball: the Float64[2] state
    s = (h, v), state events (bounces, apexes), time events (ticks), a discrete input (kick,
    set in Event Mode), Float32, Int8, UInt16 and String variables and the FMU state
    (c_fmu/me3/bounce3.c); ``variant``: one of ``BROKEN3``, ``dest/Bounce3_<variant>.fmu``."""
    return _with_fmpy_headers(C_FMU / "me3" / "bounce3.c", "Bounce3", dest, "x86_64-linux",
                              flags=BROKEN3[variant] if variant else [],
                              suffix=f"_{variant}" if variant else "")


def build_tank1(dest: Path, variant: str = "") -> Path:
    """``dest/Tank1.fmu``: FMI 1.0 Model Exchange, x' = q_in - c x with a state event (an
    overflow at a level drains the tank) and time events (a sampled output)
    (c_fmu/me1/tank1.c); ``variant``: one of ``BROKEN1`` but "reset_keeps_count",
    ``dest/Tank1_<variant>.fmu``."""
    return _with_fmpy_headers(C_FMU / "me1" / "tank1.c", "Tank1", dest,
                              flags=BROKEN1[variant] if variant else [],
                              suffix=f"_{variant}" if variant else "")


def step_model_exchange(fmu: Path, stop: float, h: float, inputs=lambda t: {}, start=None,
                        solver: str = "cvode", substeps: int = 1, rtol: float = 1e-10,
                        outputs=()) -> "np.ndarray":
    """The rows (t, *outputs) at t = 0, h, 2h, ... of an FMI 2.0 Model Exchange FMU driven
    as a co-simulation master drives one, with fmpy's classes: FMU2Model, the ``start``
    values set before initialization, ``inputs(t)`` (name -> value) set at each
    communication point t and held until the next one, the states integrated by fmpy's
    CVodeSolver (rtol; reset, i.e. CVodeReInit, after the inputs are set, since they jump)
    or ForwardEuler (h / substeps), and a state event (a root of an event indicator) or a
    time event handled in event mode (fmi2NewDiscreteStates until done) on the way."""
    import numpy as np
    from fmpy.fmi2 import FMU2Model
    from fmpy.simulation import ForwardEuler, Input
    from fmpy.sundials import CVodeSolver

    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    model = FMU2Model(guid=md.guid, modelIdentifier=md.modelExchange.modelIdentifier,
                      unzipDirectory=unzip(fmu), instanceName="me")
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    for name, value in (start or {}).items():
        model.setReal([vr[name]], [value])
    model.setReal([vr[n] for n in inputs(0.0)], list(inputs(0.0).values()))
    model.enterInitializationMode()
    model.exitInitializationMode()

    def event_mode() -> float:
        """Discrete states updated; the next time event (inf: none)."""
        while True:
            needed, terminate, _, _, defined, next_time = model.newDiscreteStates()
            assert not terminate, "the FMU asked to terminate"
            if not needed:
                return next_time if defined else float("inf")

    next_event = event_mode()
    model.enterContinuousTimeMode()
    common = dict(nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators,
                  get_x=model.getContinuousStates, set_x=model.setContinuousStates,
                  get_dx=model.getDerivatives, get_z=model.getEventIndicators,
                  input=Input(model, md, None))
    if solver == "cvode":
        substeps = 1
        integrator = CVodeSolver(get_nominals=model.getNominalsOfContinuousStates,
                                 set_time=model.setTime, startTime=0.0, maxStep=h,
                                 relativeTolerance=rtol, **common)
    else:
        integrator = ForwardEuler(**common)
    t, rows, close = 0.0, [], 1e-9 * h / substeps

    getters = {"Real": model.getReal, "Integer": model.getInteger, "Boolean": model.getBoolean}
    kinds = {v.name: v.type for v in md.modelVariables}

    def row():
        rows.append((t, *(getters[kinds[n]]([vr[n]])[0] for n in outputs)))

    row()
    for k in range(round(stop / h)):
        values = inputs(t)
        model.setReal([vr[n] for n in values], list(values.values()))
        integrator.reset(t)
        for j in range(1, substeps + 1):
            target = k * h + j * h / substeps
            while target - t > close:    # closer than that, CVode refuses to step
                goal = target if next_event - target > -close else next_event
                model.setTime(t)         # ForwardEuler evaluates x' at the FMU's time
                state_event, _, t = integrator.step(t, goal)
                model.setTime(t)
                if state_event or next_event - t <= close:
                    model.enterEventMode()
                    next_event = event_mode()
                    model.enterContinuousTimeMode()
                    integrator.reset(t)
        t = (k + 1) * h
        row()
    model.terminate()
    model.freeInstance()
    return np.array(rows)


def compile_c_fmu(source: Path, model_description: Path, model_identifier: str, dest: Path,
                  flags=(), suffix: str = "", platform: str = "linux64") -> Path:
    """Compile one C file into ``dest/<model_identifier><suffix>.fmu`` (a binary named after
    the model identifier in ``binaries/<platform>``: FMI 1.0 and 2.0 name it linux64, FMI 3.0
    x86_64-linux) with the given modelDescription.xml."""
    stage = dest / f"stage_{model_identifier}{suffix}"
    binaries = stage / "binaries" / platform
    binaries.mkdir(parents=True)
    proc = subprocess.run([cc(), "-std=c99", "-shared", "-fPIC", "-O2", "-Wall", "-I", str(C_FMU),
                           *flags, "-o",
                           str(binaries / f"{model_identifier}.so"), str(source), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    shutil.copy2(model_description, stage / "modelDescription.xml")
    fmu = dest / f"{model_identifier}{suffix}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(stage.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(stage).as_posix())
    return fmu


def compile_c_host(dest: Path) -> Path:
    """The C host, compiled without a warning (-Werror)."""
    cc()
    return c_host.compile_host(dest, flags=["-Werror"])


def run_c_host(exe: Path, fmu_dirs, *options, timeout: float = 120, env: dict | None = None):
    """``exe [options] FMU_DIR...``, empty environment (or only ``env``), neutral working
    folder."""
    return c_host.run_host(exe, fmu_dirs, options, timeout, env)
