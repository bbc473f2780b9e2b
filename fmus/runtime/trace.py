"""What an instance of a (tool-coupled) FMU really uses: ``trace_host.c`` runs it in a
process with no Python of its own and an empty environment, steps it, uses its FMU state,
and dumps the interpreter's ``sys.modules`` (with each module's file) and the files mapped
(``/proc/self/maps``)."""
from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

from fmus.compiler import FmuBuildError, find_cc, run_tool

HOST = Path(__file__).resolve().with_name("trace_host.c")
STEPS = 100        # steps of 0.1 s: every code path of the slaves has run by then


def host_digest() -> str:
    """The digest of the trace host's source (a wheel's prebuilt host is used when it
    matches, ``fmus.build``)."""
    return hashlib.sha256(HOST.read_bytes()).hexdigest()


def compile_host(dest: Path) -> Path:
    """The trace host, compiled into ``dest``."""
    exe = dest / "trace_host"
    proc = run_tool([*find_cc(), "-std=c99", "-O1", "-o", str(exe), str(HOST), "-ldl"])
    if proc.returncode != 0:
        raise FmuBuildError(f"compiling {HOST.name} failed: {proc.stderr.strip()}")
    return exe


def trace(fmu: Path, host: Path, work: Path) -> dict:
    """The trace of ``fmu`` (unzipped into ``work``): {"modules": {name: file or None},
    "maps": [file, ...]}."""
    folder = work / fmu.stem
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    out = work / f"{fmu.stem}.trace.json"
    proc = run_tool([str(host), str(folder), str(out), str(STEPS)], env={}, cwd="/",
                    timeout=300)
    if proc.returncode != 0:
        raise FmuBuildError(f"tracing {fmu.name} failed (exit {proc.returncode}): "
                            f"{(proc.stderr.strip().splitlines() or ['no output'])[-1]}")
    return json.loads(out.read_text())
