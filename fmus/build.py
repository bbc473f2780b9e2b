"""Build our FMUs with pythonfmu: ``python -m fmus.build DEST_DIR [--tool-coupled]``.

Each FMU carries its code under a package named after a digest of that code and the FMU's
model (``<pkg>`` = ``auvtrack_<digest>_<model>``), so that FMUs of different builds, other
pythonfmu FMUs, and our FMUs loaded one after another (each from its own, possibly since
deleted, extraction folder) can share one process: Python caches modules by name for the
whole process::

    resources/auvtrack_<script>_<digest>.py the slave script (slavemodule.txt names it)
    resources/auvtrack_python.cfg           the Python it runs in (fmus/python_config.py)
    resources/<pkg>/__init__.py             fmus/bundle_init.py: site-packages
    resources/<pkg>/components/             the components package
    resources/<pkg>/fmus/                   the shared FMI glue (GLUE) and the adapters
    resources/<pkg>/pythonfmu/              pythonfmu's Python side
    binaries/linux64/<model>.so             our FMI binary (fmus/native/fmi2_entry.c)
    binaries/linux64/auvtrack_python.so     its Python side (fmus/native/fmi2_python.c)
    binaries/linux64/auvtrack_fmu_worker    the worker process for hosts that run another
                                            Python (fmus/native/fmi2_worker.c)

Self-contained (the default, ``fmus/runtime``): each pythonfmu FMU then also carries
``resources/python/`` (the build's Python runtime, relocatable, the parts it uses) and
``resources/auvtrack_runtime.txt``, its configuration names them by ``@fmu/`` paths,
``needsExecutionTool="false"`` and no win64 binary. ``--tool-coupled``: as above only.

Beside them, ``VehicleME.fmu``: the Vehicle as an FMI 2.0 Model Exchange FMU in C
(``fmus/vehicle_me.py``, ``fmus/native/vehicle_me.c``), no Python in it.

The ``from components...``, ``from fmus...`` and ``from pythonfmu...`` lines of the bundled
files are rewritten to the bundle package. The FMUs declare canGetAndSetFMUstate and
canSerializeFMUstate. The linux64 binary is ours (docs/design.md, "Our FMI binary"): the
one a wheel carries (``PREBUILT``, compiled when the wheel was built) when it matches these
sources and this Python, else compiled here with the system C compiler against this
Python's headers; pythonfmu's binary is not shipped for linux64 (its win64 one is left as
pythonfmu made it in tool-coupled FMUs). The FMU's Python is written into its resources at build time. VehicleME's
binary is likewise the wheel's when it matches its sources, else compiled here.

Run it in a fresh process (as ``auvtrack build`` does): pythonfmu imports each slave module
while building.
"""
from __future__ import annotations

import atexit
import functools
import hashlib
import re
import shutil
import signal
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from fmus.runtime import archive, bytecode
from fmus.compiler import NATIVE, FmuBuildError, compile_native, find_cc
from fmus.runtime import trace
from fmus.runtime.cache import entry as cache_entry

HERE = Path(__file__).resolve().parent
COMPONENTS = HERE.parent / "components"

# FMU model name -> slave script in this folder
SLAVES = {
    "Target": "auvtrack_target.py",
    "Vehicle": "auvtrack_vehicle.py",
    "Sonar": "auvtrack_sonar.py",
    "Estimator": "auvtrack_estimator.py",
    "Controller": "auvtrack_controller.py",
    "EkfEstimator": "auvtrack_ekf.py",
}


def model_role(model: str) -> str:
    """The contract role (``fmus.contract.ROLES`` key) an FMU model of ours plays."""
    import importlib
    module = importlib.import_module(f"fmus.{Path(SLAVES[model]).stem}")
    return getattr(module, model).role


GLUE = ("__init__.py", "contract.py", "slave.py", "store.py", "units.py")
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
ENTRY, RUNTIME, HEADER = "fmi2_entry.c", "fmi2_python.c", "fmi2_binary.h"
RUNTIME_LIBRARY = "auvtrack_python.so"  # AUVTRACK_RUNTIME_LIBRARY in fmi2_binary.h
# the worker process (docs/design.md, "The worker process"): its host side, compiled into
# the FMI library with ENTRY, the program, and their protocol
WORKER_CLIENT, WORKER, WORKER_HEADER = ("fmi2_worker_client.c", "fmi2_worker.c",
                                        "fmi2_worker.h")
WORKER_EXECUTABLE = "auvtrack_fmu_worker"  # AUVTRACK_WORKER_EXECUTABLE in fmi2_worker.h
NATIVE_SOURCES = (ENTRY, RUNTIME, HEADER, WORKER_CLIENT, WORKER, WORKER_HEADER)
# VehicleME (fmus/vehicle_me.py): its C sources and its binary
ME_MODEL = "VehicleME"
ME_SOURCES = ("vehicle_me.c", "fmi2_me.h", "vehicle_me_layout.h", HEADER)
ME_LIBRARY = f"{ME_MODEL}.so"
# the packages whose imports are redirected into the digest package
BUNDLED = ("components", "fmus", "pythonfmu")
_IMPORT = re.compile(r"^(\s*)(from|import)\s+(%s)\b" % "|".join(BUNDLED), re.MULTILINE)


def files_digest(files: list[tuple[str, Path]], salt: str = "") -> str:
    """SHA-256 (hex) over ``salt`` and each (name, file)'s name and bytes, in the given order."""
    digest = hashlib.sha256(salt.encode())
    for name, path in files:
        digest.update(name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _python_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def bundle_sources() -> list[tuple[str, Path]]:
    """(name in the bundle, source) of every file the FMUs bundle besides pythonfmu."""
    files = [(f"components/{p.relative_to(COMPONENTS).as_posix()}", p)
             for p in _python_files(COMPONENTS)]
    # the slave scripts too, so that one adapter can build on another's module
    files += [(f"fmus/{name}", HERE / name)
              for name in (*GLUE, "bundle_init.py", *SLAVES.values())]
    return files


def code_digest() -> str:
    """The first 12 hex digits of the digest of the bundled code and pythonfmu's version."""
    import pythonfmu
    files = [*bundle_sources(),
             *((f"native/{name}", NATIVE / name) for name in NATIVE_SOURCES)]
    return files_digest(files, f"pythonfmu {pythonfmu.__version__}\n")[:12]


def rewrite_imports(source: str, package: str) -> str:
    """Point ``from components/fmus/pythonfmu ...`` lines at ``package``."""
    def sub(m: re.Match) -> str:
        if m.group(2) == "import":  # "import components.x" would bind the wrong name
            raise FmuBuildError(f"bundled code must use 'from {m.group(3)} import ...' "
                                f"(found {m.group(0).strip()!r})")
        return f"{m.group(1)}from {package}.{m.group(3)}"
    return _IMPORT.sub(sub, source)


def _copy_rewritten(src: Path, dest: Path, package: str) -> None:
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(rewrite_imports(src.read_text(encoding="utf-8"), package), encoding="utf-8")


def stage_bundle(stage: Path, package: str) -> Path:
    """Write the bundle package ``package`` into ``stage``; returns its folder."""
    import pythonfmu
    root = stage / package
    for name, src in bundle_sources():
        target = root / ("__init__.py" if name == "fmus/bundle_init.py" else name)
        _copy_rewritten(src, target, package)
    vendored = root / "pythonfmu"  # its modules import each other relatively
    vendored.mkdir()
    for src in sorted(Path(pythonfmu.__file__).parent.glob("*.py")):
        shutil.copy2(src, vendored / src.name)
    return root


def _alias_pythonfmu(package: str) -> None:
    """In this (build) process, let ``package.pythonfmu`` be the installed pythonfmu: its
    builder checks the slave class against its own ``Fmi2Slave``."""
    import importlib

    import pythonfmu
    sys.modules[f"{package}.pythonfmu"] = pythonfmu
    for src in Path(pythonfmu.__file__).parent.glob("*.py"):
        if src.stem != "__init__":
            sys.modules[f"{package}.pythonfmu.{src.stem}"] = importlib.import_module(
                f"pythonfmu.{src.stem}")


def compile_binaries(dest: Path) -> tuple[Path, Path, Path]:
    """Compile our FMI binary for this Python: (the FMI library, its Python runtime, the
    worker program)."""
    cc = find_cc()
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").is_file():
        raise FmuBuildError(f"no Python.h in {include}: the FMU binary is compiled against "
                            "this Python's headers (Debian: apt-get install python3-dev)")
    version = f'-DAUVTRACK_PY_VERSION="{sys.version_info.major}.{sys.version_info.minor}"'
    entry = compile_native(cc, ENTRY, dest / "fmi2_entry.so",
                     [version, "-Wl,-z,defs", "-ldl", "-lpthread"], sources=[WORKER_CLIENT])
    runtime = compile_native(cc, RUNTIME, dest / RUNTIME_LIBRARY, [version, f"-I{include}"])
    worker = compile_native(cc, WORKER, dest / WORKER_EXECUTABLE, [], ["-ldl"],
                            executable=True)
    return entry, runtime, worker


def compile_me_binary(dest: Path) -> Path:
    """Compile VehicleME's binary (no Python in it): ``dest/VehicleME.so``."""
    return compile_native(find_cc(), ME_SOURCES[0], dest / ME_LIBRARY, ["-Wl,-z,defs"], ["-lm"])


def python_configuration(guid: str) -> str:
    """resources/auvtrack_python.cfg of an FMU: this Python, and the FMU's GUID."""
    from fmus import python_config
    config = python_config.current()
    if not config["libpython"]:
        raise FmuBuildError(f"{sys.base_prefix} has no shared libpython, which a host that "
                            "is not Python loads; build with a Python configured with "
                            "--enable-shared (pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared)")
    return python_config.render({**config, "guid": guid})


def install_binary(fmu: Path, entry: Path, runtime: Path, worker: Path) -> None:
    """Put our binary in the FMU (binaries/linux64/<id>.so, RUNTIME_LIBRARY and
    WORKER_EXECUTABLE in place of pythonfmu's), resources/auvtrack_python.cfg, and a
    checked-hash .pyc beside each Python file under resources/ (rewrites the archive)."""
    from fmus.python_config import FILE, model_guid
    with zipfile.ZipFile(fmu) as zf:
        entries = [(info, zf.read(info)) for info in zf.infolist()]
    guid = model_guid(next(data for info, data in entries
                           if info.filename == "modelDescription.xml"))
    partial = fmu.with_suffix(".fmu.part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for info, data in entries:
            name = info.filename
            if name.startswith("binaries/linux64/") and name.endswith(".so"):
                zf.write(entry, name)
                zf.write(runtime, f"binaries/linux64/{RUNTIME_LIBRARY}")
                zf.write(worker, f"binaries/linux64/{WORKER_EXECUTABLE}")  # mode kept
            elif info.is_dir():
                zf.writestr(info, data)
            else:
                kept = archive.member(name, info.date_time)
                kept.external_attr = archive.file_mode(info.external_attr >> 16) << 16
                zf.writestr(kept, data)
                if name.startswith("resources/") and name.endswith(".py"):
                    zf.writestr(archive.member(bytecode.cache_name(name), info.date_time),
                                bytecode.compiled(data, name[len("resources/"):]))
        zf.writestr(archive.member(f"resources/{FILE}"), python_configuration(guid))
    partial.replace(fmu)


PREBUILT = NATIVE / "prebuilt"   # compiled when a wheel is built (setup.py)


def native_digest() -> str:
    """The digest of the binary's sources and the Python it is compiled for."""
    return files_digest([(name, NATIVE / name) for name in NATIVE_SOURCES],
                        f"python {sys.version_info.major}.{sys.version_info.minor}\n")


def me_digest() -> str:
    """The digest of VehicleME's C sources."""
    return files_digest([(name, NATIVE / name) for name in ME_SOURCES])


ME_STAMP = f"{ME_MODEL}.digest"
TRACE_STAMP = "trace_host.digest"


def write_prebuilt(dest: Path) -> None:
    """Compile the binaries into ``dest`` (a wheel's fmus/native/prebuilt), each with its
    digest: ours for this Python (``digest``), VehicleME's (``VehicleME.digest``) and the
    trace host of self-contained builds (``trace_host.digest``)."""
    dest.mkdir(parents=True, exist_ok=True)
    compile_binaries(dest)
    (dest / "digest").write_text(native_digest() + "\n")
    compile_me_binary(dest)
    (dest / ME_STAMP).write_text(me_digest() + "\n")
    trace.compile_host(dest)
    (dest / TRACE_STAMP).write_text(trace.host_digest() + "\n")


def _prebuilt_or_compiled(stamp: str, digest: str, names: tuple[str, ...], compile_into,
                          cache: Path | None = None):
    """The wheel's binaries ``names`` when ``PREBUILT/stamp`` holds ``digest`` (they were
    compiled from these sources); else those ``cache`` keeps for ``digest`` and this
    compiler (compiled once, into a new folder renamed into place, ``fmus.runtime.cache``); else (no cache)
    ``compile_into(a new temporary folder)``."""
    stamp_file = PREBUILT / stamp
    if stamp_file.is_file() and stamp_file.read_text().strip() == digest:
        return tuple(PREBUILT / name for name in names)
    if cache is None:
        folder = Path(tempfile.mkdtemp(prefix="auvtrack_binary_"))
        atexit.register(shutil.rmtree, folder, True)
        return compile_into(folder)
    # compiled by one build at a time; what a killed build left is removed (runtime/cache.py)
    entry = cache_entry(cache, _compiler_key(digest),
                        lambda e: all((e / name).is_file() for name in names), compile_into)
    return tuple(entry / name for name in names)


def _compiler_key(digest: str) -> str:
    """``digest`` (the sources) with the compiler (its program's path, size and time, and
    the arguments ``$CC`` gives it) and this Python's headers: what a binary kept in a
    cache was compiled from."""
    command = find_cc()
    cc = Path(shutil.which(command[0])).resolve()
    stat = cc.stat()
    salt = (f"{digest}\n{cc}\n{stat.st_size}\n{stat.st_mtime_ns}\n{command[1:]}\n"
            f"{sysconfig.get_paths()['include']}")
    return hashlib.sha256(salt.encode()).hexdigest()[:24]


@functools.lru_cache(maxsize=None)
def _compiled(cache: Path | None = None) -> tuple[Path, Path, Path]:
    """Our binary for this Python: the wheel's, when it was compiled from these sources
    for this Python, else ``cache``'s, else compiled now (once per process)."""
    return _prebuilt_or_compiled("digest", native_digest(), ("fmi2_entry.so", RUNTIME_LIBRARY,
                                                              WORKER_EXECUTABLE),
                                 compile_binaries, cache)


@functools.lru_cache(maxsize=None)
def _trace_host(cache: Path | None = None) -> Path:
    """The trace host of self-contained builds: the wheel's when compiled from this
    source, else ``cache``'s, else compiled now."""
    [host] = _prebuilt_or_compiled(TRACE_STAMP, trace.host_digest(), ("trace_host",),
                                   lambda folder: (trace.compile_host(folder),), cache)
    return host


@functools.lru_cache(maxsize=None)
def _compiled_me(cache: Path | None = None) -> Path:
    """VehicleME's binary: the wheel's when compiled from these sources, else ``cache``'s,
    else compiled now."""
    [binary] = _prebuilt_or_compiled(ME_STAMP, me_digest(), (ME_LIBRARY,),
                                     lambda folder: (compile_me_binary(folder),), cache)
    return binary


def adopt(fmu: Path) -> Path:
    """Give any pythonfmu FMU (any ``Fmi2Slave``) our linux64 binary in place of
    pythonfmu's, configured for this Python (compiled once per process); returns ``fmu``."""
    install_binary(fmu, *_compiled())
    return fmu


def bundle_package(digest: str, model: str) -> str:
    """The package an FMU model bundles its code in: one per model and code digest, so two
    FMUs never share module objects (one FMU's extraction folder may be deleted while
    another of the same build is loaded later in the same process)."""
    return f"auvtrack_{digest}_{model.lower()}"


def build_fmus(dest: Path, self_contained: bool = True, runtime_dir: Path | None = None,
               runtime_cache: Path | None = None,
               binary_cache: Path | None = None) -> dict[str, Path]:
    """Build every FMU into ``dest`` (the pythonfmu ones, then VehicleME); returns model name
    -> .fmu path. Self-contained (``fmus.runtime``): each pythonfmu FMU carries the runtime
    laid out in ``runtime_dir`` (default ``dest/../runtime``; reused from ``runtime_cache``
    when it holds one of the same inputs); else tool-coupled: they run in this Python. The
    C binaries are compiled once for ``binary_cache`` (none: once per process)."""
    from pythonfmu.builder import FmuBuilder

    from fmus import vehicle_me  # imports pythonfmu: not at module level (setup.py)

    dest.mkdir(parents=True, exist_ok=True)
    digest = code_digest()
    built = {}
    with tempfile.TemporaryDirectory(prefix="auvtrack_stage_") as tmp:
        stage = Path(tmp)
        binaries = _compiled(binary_cache)
        for model, script in SLAVES.items():
            package = bundle_package(digest, model)
            bundle = stage_bundle(stage / model, package)
            _alias_pythonfmu(package)
            slave = stage / model / f"{Path(script).stem}_{digest}.py"
            _copy_rewritten(HERE / script, slave, package)
            fmu = FmuBuilder.build_FMU(slave, dest=dest / f"{model}.fmu",
                                       project_files=[bundle], **FMU_OPTIONS)
            install_binary(Path(fmu), *binaries)
            built[model] = Path(fmu)
    if self_contained:
        from fmus.runtime.bundle import make_self_contained
        make_self_contained(built, runtime_dir or dest.parent / "runtime", list(binaries),
                            _trace_host(binary_cache), runtime_cache)
    built[ME_MODEL] = vehicle_me.build_fmu(dest / f"{ME_MODEL}.fmu", _compiled_me(binary_cache))
    return built


def main(argv: list[str]) -> None:
    import argparse
    parser = argparse.ArgumentParser(prog="python -m fmus.build")
    parser.add_argument("dest", type=Path, metavar="DEST_DIR")
    parser.add_argument("--tool-coupled", action="store_true",
                        help="FMUs that run in this Python (no runtime inside)")
    parser.add_argument("--runtime", type=Path, help="where to lay out the runtime")
    parser.add_argument("--runtime-cache", type=Path, help="runtimes kept for later builds")
    parser.add_argument("--binary-cache", type=Path,
                        help="compiled C binaries kept for later builds")
    args = parser.parse_args(argv)
    for path in build_fmus(args.dest, not args.tool_coupled, args.runtime,
                           args.runtime_cache, args.binary_cache).values():
        print(path)


def _stop(signum, frame) -> None:
    """SIGINT or SIGTERM (``auvtrack build`` passes its interruption on): once, as
    KeyboardInterrupt, so that the temporary folders are removed; then both are ignored."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    raise KeyboardInterrupt


if __name__ == "__main__":
    for stop in (signal.SIGINT, signal.SIGTERM):
        signal.signal(stop, _stop)
    try:
        main(sys.argv[1:])
    except FmuBuildError as e:
        sys.exit(f"fmus.build: error: {e}")
    except KeyboardInterrupt:   # the parent says so
        sys.exit(130)
