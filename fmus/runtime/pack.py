"""Make a built FMU self-contained: add the runtime's core and the parts of the packages
the FMU imports as ``resources/python/``, name them in ``resources/auvtrack_python.cfg``
by ``@fmu/`` paths (relative to the unzipped FMU, resolved by its binary), state the
runtime and its glibc floor in ``resources/auvtrack_runtime.txt``, declare
``needsExecutionTool="false"`` and leave out pythonfmu's win64 binary (no Windows runtime
is carried)."""
from __future__ import annotations

import re
import zipfile
from pathlib import Path

from fmus import python_config
from fmus.runtime import archive, elf
from fmus.runtime.layout import DYNLOAD, FOLDER, LIBPYTHON, SITE, VERSION, ZIP, Runtime

RUNTIME_FILE = "auvtrack_runtime.txt"


def _floor(versions) -> str:
    return max(versions, key=lambda v: tuple(map(int, v.split("."))))


def configuration(runtime: Runtime, packages: list[str], glibc: str, guid: str) -> dict:
    """The FMU's Python configuration (``fmus/python_config.py``'s keys)."""
    home = f"@fmu/resources/{FOLDER}"
    return {"version": VERSION, "libpython": f"{home}/lib/{LIBPYTHON}", "home": home,
            "executable": f"{home}/bin/python{VERSION}",
            "path": [f"{home}/lib/{ZIP}", f"{home}/{DYNLOAD}"],
            "site": [f"{home}/{SITE}"] if packages else [],
            "preload": [f"{home}/libs/{so}" for so in runtime.preload],
            "package": [f"{top} {runtime.packages[top]}" for top in packages],
            "runtime": runtime.digest, "glibc": glibc, "guid": guid}


def describe(runtime: Runtime, packages: list[str], glibc: str) -> str:
    """resources/auvtrack_runtime.txt: what the FMU carries, for people."""
    carried = ", ".join(f"{top} {runtime.packages[top]}" for top in packages) or "none"
    return (f"# the Python runtime this FMU carries in resources/{FOLDER}/ (self-contained)\n"
            f"runtime={runtime.digest}\npython={VERSION}\nglibc={glibc}\n"
            f"packages={carried}\nplatform=linux64\n")


def pack(fmu: Path, runtime: Runtime, packages: list[str], binaries: list[Path]) -> Path:
    """Rewrite ``fmu`` self-contained, carrying the runtime parts of ``packages``;
    ``binaries`` are its FMI binaries (for the glibc floor)."""
    packages = sorted(p for p in packages if p in runtime.packages)
    floors = [runtime.glibc["core"], *(runtime.glibc[p] for p in packages)]
    if binaries:
        floors.append(elf.glibc_floor(binaries)[0])
    glibc = _floor(floors)
    cfg = f"resources/{python_config.FILE}"
    with zipfile.ZipFile(fmu) as zf:
        entries = [(info, zf.read(info)) for info in zf.infolist()
                   if not info.filename.startswith("binaries/win64/") and info.filename != cfg]
    partial = fmu.with_suffix(".fmu.part")
    with archive.Writer(partial) as out:
        for info, data in entries:
            if info.filename == "modelDescription.xml":
                guid = python_config.model_guid(data)
                data = re.sub(rb'needsExecutionTool="true"', b'needsExecutionTool="false"',
                              data)
            if not info.is_dir():
                out.add(info.filename, data, info.external_attr >> 16)
        out.add(cfg, python_config.render(configuration(runtime, packages, glibc,
                                                        guid)).encode())
        out.add(f"resources/{RUNTIME_FILE}", describe(runtime, packages, glibc).encode())
        for part in ("core", *packages):
            out.copy(runtime.archive(part))
    partial.replace(fmu)
    return fmu
