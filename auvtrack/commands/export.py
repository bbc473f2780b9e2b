"""``auvtrack export DIR``: our FMUs, the .ssp files and a README, for another FMI tool.

An export that does not finish (interrupted, a full disk) is never taken for a finished one:
into a new or empty DIR it is written into a hidden folder beside it (``.DIR.part-PID``),
renamed to DIR when complete and removed otherwise; into a non-empty DIR (``--force``) each
file is written under a temporary name and renamed, and README.md, removed first, is
written last (no README.md: the export is not finished).
"""
from __future__ import annotations

import os
import shutil
import zipfile
from contextlib import contextmanager
from pathlib import Path

from auvtrack.commands.argtypes import path_arg
from auvtrack import scenario
from auvtrack.commands.build import add_kind
from auvtrack.errors import EXIT_OK, BuildError
from auvtrack.paths import write_whole

NAME = "export"
README = "README.md"


class ExportError(BuildError):
    """The export cannot be written; the message says why (exit status 1)."""


def add_parser(sub):
    e = sub.add_parser(NAME, help="copy the FMUs and the .ssp files, with a README, for "
                       "another FMI tool",
                       description="Build (if needed) and copy our FMUs (DIR/fmus/*.fmu), "
                       "the paper scenario's .ssp files (DIR/paper.ssp, DIR/paper_ekf.ssp) "
                       "and DIR/README.md: how to load them in FMPy, OSP libcosim, "
                       "Ecos, OMSimulator or a C host, and what the FMUs need. The FMUs are "
                       "self-contained unless --tool-coupled.")
    e.add_argument("dir", type=path_arg, metavar="DIR", help="folder to write (new or empty)")
    e.add_argument("--build-dir", type=path_arg,
                   help="build folder (default: the per-user cache, as `auvtrack build` "
                   "prints; built when out of date)")
    e.add_argument("--force", action="store_true",
                   help="write into DIR even when it is not empty (our files are replaced)")
    add_kind(e)
    return e


def execute(args) -> int:
    from auvtrack.build import build

    dest = Path(args.dir)
    if dest.exists() and not dest.is_dir():
        raise ExportError(f"{dest}: exists and is not a folder")
    if dest.is_dir() and any(dest.iterdir()) and not args.force:
        raise ExportError(f"{dest}: folder is not empty (use --force to write into it)")
    if args.build_dir is not None and dest.resolve() == Path(args.build_dir).resolve():
        raise ExportError(f"{dest}: is the build folder; export elsewhere")
    built = build(args.build_dir, tool_coupled=args.tool_coupled).parent
    fmus = sorted((built / "fmus").glob("*.fmu"))
    try:
        with _writing(dest) as folder:
            (folder / "fmus").mkdir(parents=True, exist_ok=True)
            for fmu in fmus:
                write_whole(folder / "fmus" / fmu.name, lambda partial: shutil.copy2(fmu, partial))
            for variant in scenario.VARIANTS:
                write_whole(folder / f"{variant}.ssp",
                         lambda partial: shutil.copy2(built / f"{variant}.ssp", partial))
            write_whole(folder / README, lambda partial: partial.write_text(readme(fmus)))
    except OSError as e:
        raise ExportError(f"cannot write {dest}: {e.strerror or e}") from None
    print(f"exported {len(fmus)} FMUs, {len(scenario.VARIANTS)} .ssp files and {README} "
          f"to {dest}")
    for fmu in fmus:
        print(f"  fmus/{fmu.name:20s} {megabytes(fmu)}")
    return EXIT_OK


@contextmanager
def _writing(dest: Path):
    """The folder to write the export into (see the module's docstring)."""
    if dest.is_dir() and any(dest.iterdir()):
        (dest / README).unlink(missing_ok=True)
        yield dest
        return
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.parent / f".{dest.name}.part-{os.getpid()}"
    try:
        shutil.rmtree(part, ignore_errors=True)   # a killed export's, of a process of this pid
        part.mkdir()                              # the mode the umask gives, as DIR's
        yield part
        if dest.is_dir():
            dest.rmdir()
        part.rename(dest)
    except BaseException:
        shutil.rmtree(part, ignore_errors=True)
        raise


def megabytes(path: Path) -> str:
    return f"{path.stat().st_size / 1e6:6.2f} MB"


def _environment(fmu: Path) -> dict:
    """The FMU's Python, as it records it (resources/auvtrack_python.cfg)."""
    from fmus.python_config import FILE, parse
    with zipfile.ZipFile(fmu) as zf:
        name = f"resources/{FILE}"
        return parse(zf.read(name).decode("utf-8")) if name in zf.namelist() else {}


def _version(package: str) -> str:
    from importlib import metadata
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def readme(fmus: list[Path]) -> str:
    python = [f for f in fmus if "runtime" in _environment(f) or "home" in _environment(f)]
    env = _environment(python[0]) if python else {}
    names = ", ".join(f"`{f.name}`" for f in fmus)
    needs = _self_contained(fmus, env) if "runtime" in env else _tool_coupled(env)
    return f"""# auvtrack FMUs and SSP files

Exported by `auvtrack export`. FMI 2.0 co-simulation FMUs (pythonfmu 0.7.0 with our FMI
binary) and SSP 1.0 archives of the AUV target-tracking scenario; the interfaces are in
the project's `docs/interface.md`. `VehicleME.fmu` is the Vehicle as an FMI 2.0 Model
Exchange FMU (in C, no Python; the host integrates it with its own solver, e.g.
`fmpy.simulate_fmu` with CVode), with the Vehicle's interface but `internal_step`.

| file | what |
|---|---|
| `fmus/` | {names} |
| `paper.ssp` | the paper scenario: Target, Vehicle, Sonar, Estimator (UKF), Controller; 0..1440 s at 0.1 s |
| `paper_ekf.ssp` | the same with the EKF (`EkfEstimator.fmu`) as the Estimator |

The macro step (0.1 s) is in the SSD's `DefaultExperiment` as an OSP
`FixedStepAlgorithm baseStepSize` annotation; the initial conditions are in
`initial_conditions.ssv`, bound to the Vehicle.

## What the FMUs need at run time

{needs}
## FMPy

GUI: `python -m fmpy.gui`, then File > Open an FMU (`fmus/Target.fmu` runs alone; the
others have inputs). Script:

```python
import fmpy
result = fmpy.simulate_fmu("fmus/Target.fmu", stop_time=100, output_interval=0.1)
print(result["x"][-1])
```

`fmpy.ssp.simulation.simulate_ssp("paper.ssp", stop_time=60, step_size=0.1)` runs the
system, but differently from OSP libcosim or auvtrack's master: it applies none of the SSD's
parameter bindings (pass them as `parameter_set`, names `Component.variable`; the names of
`initial_conditions.ssv` as `fmpy.ssp.ssd.read_ssv` reads them, `x0` ..., are bare and
ignored without a word), it does no
initialization (every connector starts at 0.0, so the first ping sees the AUV and the
target at (0, 0)), and its row at time t holds the values after the step from t.

## OSP libcosim

```python
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
ex = CosimExecution.from_ssp_file("paper.ssp")        # the step size from the SSD
obs = CosimObserver.create_last_value(); ex.add_observer(obs)
ex.step(14400)                                        # libcosim ignores stopTime
i = ex.slave_index_from_instance_name("Vehicle")
print(obs.last_real_values(i, [v.reference for v in ex.slave_variables(i) if v.name == b"x"]))
del ex                                                # free the FMUs before Python ends
```

Without the `del`, libcosim terminates the FMUs only as Python shuts down, and each of the
five logs `fmi2Terminate: the host's Python has shut down` (status fatal; the script still
exits 0).

Results agree with auvtrack's master step for step (auvtrack's `run --engine libcosim`
does this in a child process and writes results.csv). libcosim has no observation of the
state after initialization: its first values are those after the first step.

## Ecos

`ecos simulate --path paper.ssp --stepSize 0.1 --stopTime 1440 --parameterSet
initial_conditions` (PyPI `ecospy`; its program is `ecospy/binaries/ecos` in site-packages
and needs Debian's `libtbb12`) writes `paper.csv` into the working folder. Ecos applies one
parameter set, the one named: `initial_conditions` is the Vehicle's start (the inline sets,
named `paper`, hold the FMUs' defaults). Its Reals are printed with six decimals: over the
1440 s run the positions, angles and speeds agree with auvtrack's master to within 1e-6 (m,
rad, m/s), the Controller's thrust F to 3.3e-5 N and torque T to 3.0e-6 N m (made from those
with large gains). Ecos steps while its summed clock plus the step is at most the stop
time, so `--stopTime 60` ends at 59.9 s (`60.05` gives the row at 60); its `--startTime`
sets the FMUs up at that time but steps them from 0: leave it at 0.

## OMSimulator (unverified)

`OMSimulator paper.ssp --stopTime=1440` or, in its Python API, `oms_importFile("paper.ssp")`,
then `oms_instantiate`, `oms_initialize`, `oms_simulate`. We have not run OMSimulator on
these files; its handling of the OSP step-size annotation and of Boolean/Integer
connectors is untested.

## A C host

`dlopen("binaries/linux64/<modelIdentifier>.so")` of the extracted FMU, then the FMI 2.0
co-simulation calls: `fmi2Instantiate` (with the `resources` URI of the extraction folder),
`fmi2SetupExperiment`, `fmi2EnterInitializationMode`, `fmi2ExitInitializationMode`,
`fmi2DoStep`..., `fmi2Terminate`, `fmi2FreeInstance`, `dlclose`. No `LD_PRELOAD` or
environment variable is needed (our binary loads libpython itself); the host may exit
normally, returning from `main`. The project's C host, `auvtrack/check/hosts/fmi2_host.c`, does
exactly this.
"""


def _tool_coupled(env: dict) -> str:
    site = "; ".join(f"`{p}`" for p in env.get("site", [])) or "(unknown)"
    return f"""These FMUs are tool-coupled (`auvtrack export --tool-coupled`,
`needsExecutionTool="true"`): each co-simulation FMU runs the Python of the machine that
built it inside the host process. These were built with:

* Python {env.get("version", "?")} at `{env.get("home", "?")}`, loaded from
  `{env.get("libpython", "?")}` in a host that is not Python; a Python host must run
  Python {env.get("version", "?")} too (the FMUs then run in its interpreter);
* the packages numpy ({_version("numpy")}) and filterpy ({_version("filterpy")}, which
  requires scipy {_version("scipy")}; only the estimators, and only the EKF imports scipy):
  the FMUs add {site} to
  `sys.path`, so the same virtual environment at the same path needs no setting;
  otherwise the host's Python must have them;
* Linux x86-64 (`binaries/linux64`, our binary). `binaries/win64` holds pythonfmu
  0.7.0's own binary, as pythonfmu ships it, never run by this project: on Windows it
  embeds the Python it finds there, which must have numpy and filterpy (and scipy);
  `resources/auvtrack_python.cfg` and our binary's messages play no part there.

Each FMU records this in `resources/auvtrack_python.cfg`. Where that Python lives
elsewhere, write the same file for it (`python -m fmus.python_config > my-python.cfg`, run
with that Python) and set `AUVTRACK_FMU_PYTHON=/path/to/my-python.cfg` for the host; what
is missing is said by `fmi2Instantiate`, as one error message. Or rebuild from the source
checkout there (`make build`, or `pip install -e . && auvtrack build`; Python 3.10+ with a
shared libpython, its headers and a C compiler). Hosts may exit normally (a
Python script ends or calls `sys.exit`, a C host returns from `main`): free the instances
and unload the FMUs as usual, or leave them to the process's end. A Python host whose
FMUs run in its own interpreter should free them before it shuts down: an FMI call made
while the interpreter shuts down (e.g. by the destructor of a libcosimpy `CosimExecution`
never deleted) returns fmi2Fatal with one logged error, "the host's Python has shut down",
and runs no Python.

"""


def _self_contained(fmus: list[Path], env: dict) -> str:
    sizes = "\n".join(f"| `{f.name}` | {megabytes(f).strip()} | {_carried(f)} |" for f in fmus)
    return f"""These FMUs are self-contained (`needsExecutionTool="false"`): each co-simulation
FMU carries the Python {env.get("version", "?")} runtime it needs in
`resources/python/` (libpython, the standard-library modules it imports, their
extension modules and non-glibc libraries, and the packages it imports), named in
`resources/auvtrack_python.cfg` relative to the unzipped FMU. No Python needs to be
installed and nothing outside the unzipped FMU is read, besides glibc and the system's
`/proc`, `/sys`, `/etc/localtime` (glibc's time zone) and `/etc/ld.so.cache`.

* Linux x86-64 (`binaries/linux64`) with glibc {env.get("glibc", "?")} or newer
  (checked by `fmi2Instantiate`); there is no Windows binary (no Windows runtime is
  carried): a Windows host finds no `binaries/win64` and cannot load them;
* FMUs of these files share one interpreter in a process (runtime
  `{env.get("runtime", "?")}`); an FMU of another build with a different runtime in
  the same process runs in a worker process of its own (a small program in
  `binaries/linux64/` that the FMU starts), as does every instance in a host that already
  runs another Python version (e.g. FMPy under Python 3.12 or 3.13);
  `AUVTRACK_FMU_ISOLATE=never` refuses those instead, with one error naming both sides;
* in a Python host of the same major.minor (e.g. FMPy under Python
  {env.get("version", "?")}) the FMUs run in the host's interpreter and use the
  host's numpy, scipy and filterpy where it has them if they are the versions the FMUs
  carry, else in a worker process;
* a host may unzip the FMUs with any tool as any user (every file is stored readable by
  all), move the folder, and remove it once the FMU is unloaded, then load another.

`resources/auvtrack_runtime.txt` states the runtime, the glibc floor and the packages.

| FMU | size | packages carried |
|---|---|---|
{sizes}

Hosts may exit normally (a Python script ends or calls `sys.exit`, a C host returns from
`main`): free the instances and unload the FMUs as usual, or leave them to the process's
end. A Python host whose FMUs run in its own interpreter should free them before it
shuts down: an FMI call made while the interpreter shuts down (e.g. by the destructor of a
libcosimpy `CosimExecution` never deleted) returns fmi2Fatal with one logged error, "the
host's Python has shut down", and runs no Python.
"""


def _carried(fmu: Path) -> str:
    packages = _environment(fmu).get("package", [])
    return ", ".join(packages) if packages else ("no Python" if "home" not in
                                                 _environment(fmu) else "none")
