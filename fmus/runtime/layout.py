"""Lay out the build's CPython runtime, relocatable, once per build (``<build>/runtime/``),
from what the FMUs need (``collect.Needs``)::

    python/lib/libpython3.X.so.1.0         stripped, no RUNPATH, the build's prefix scrubbed
    python/lib/python3X.zip                the pure stdlib modules needed, as unchecked-hash
                                           .pyc (a zip's mtimes cannot be trusted)
    python/lib/python3.X/lib-dynload/      the extension modules needed (RUNPATH ../../../libs)
    python/libs/                           the non-glibc libraries they link, by SONAME
    python/site-packages/<top>[.libs]/     each distribution's needed files, .pyc beside
    MANIFEST                               sha256 and path of every file under python/
    parts/<part>.zip                       python/ deflated once, as resources/python/...:
                                           core.zip and one per top-level package
    runtime.json                           digest (of MANIFEST), glibc floor of each part,
                                           package versions, the libraries to preload

A cache folder (``cache``) keeps each runtime under the digest of its inputs (the files
used, their sizes and times, this code): a later build with the same Python and packages
links the tree instead of building it again; one build at a time lays it out there
(``fmus.runtime.cache``). The layout is deterministic, so the same
inputs give the same runtime digest.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import sysconfig
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path

from fmus.runtime import bytecode
from fmus.runtime import archive, elf, relocate
from fmus.runtime.cache import entry as cache_entry
from fmus.runtime.collect import STDLIB, Needs

VERSION = f"{sys.version_info.major}.{sys.version_info.minor}"
ZIP = f"python{VERSION.replace('.', '')}.zip"
LIBPYTHON = sysconfig.get_config_var("INSTSONAME") or f"libpython{VERSION}.so.1.0"
LIBDIR = Path(sysconfig.get_config_var("LIBDIR") or sys.base_prefix + "/lib")
FOLDER = "python"           # resources/python/ in the FMU
DYNLOAD = f"lib/python{VERSION}/lib-dynload"
SITE = "site-packages"
# the GCC runtime, in the order to preload it (only where the process has none)
GCC_RUNTIME = ("libgcc_s.so.1", "libstdc++.so.6")
ZIP_TIME = (1980, 1, 1, 0, 0, 0)


@dataclass
class Runtime:
    """A laid-out runtime (``root/python``) and what ``root/runtime.json`` says of it."""
    root: Path
    digest: str                    # 16 hex digits of the MANIFEST's sha256
    glibc: dict[str, str]          # "core" or a top-level package -> oldest glibc it needs
    packages: dict[str, str]       # top-level package -> its distribution's version
    preload: list[str]             # SONAMEs in python/libs to load before libpython

    def part(self, rel: Path) -> str:
        """"core", or the top-level package whose part ``rel`` (under python/) is."""
        return rel.parts[1].split(".")[0] if rel.parts[0] == SITE else "core"

    def files(self) -> dict[str, list[Path]]:
        """Each part's files (under python/)."""
        base, parts = self.root / FOLDER, {}
        for file in sorted(base.rglob("*")):
            if file.is_file():
                parts.setdefault(self.part(file.relative_to(base)), []).append(file)
        return parts

    def archive(self, part: str) -> Path:
        """``part`` deflated, its members named resources/python/..."""
        return self.root / "parts" / f"{part}.zip"

    @classmethod
    def load(cls, root: Path) -> "Runtime":
        return cls(root=root, **json.loads((root / "runtime.json").read_text()))


def inputs_key(needs: Needs) -> str:
    """The digest of what a runtime is made of: each file's path, size and mtime, the
    Python, and this package's code."""
    digest = hashlib.sha256(f"{sys.version}\n{sys.base_prefix}\n".encode())
    for file in needs.files():
        st = file.stat()
        digest.update(f"{file}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    for code in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(code.read_bytes())
    return digest.hexdigest()[:24]


def runtime_for(needs: Needs, dest: Path, cache: Path | None = None) -> Runtime:
    """The runtime for ``needs`` at ``dest`` (replaced): linked from ``cache`` when it
    holds one of the same inputs, else laid out (and kept there)."""
    if cache is None:
        return _built(needs, dest)
    # made by one build at a time; what a killed build half laid out is removed (cache.py)
    entry = cache_entry(cache, inputs_key(needs), lambda e: (e / "runtime.json").is_file(),
                        lambda partial: _built(needs, partial))
    shutil.rmtree(dest, ignore_errors=True)
    shutil.copytree(entry, dest, copy_function=link_or_copy)
    return Runtime.load(dest)


def link_or_copy(src, dst) -> None:
    """``dst`` a hard link of ``src``; a copy where a link cannot be made."""
    try:
        os.link(src, dst)
    except OSError:          # another file system
        shutil.copy2(src, dst)


def _built(needs: Needs, dest: Path) -> Runtime:
    shutil.rmtree(dest, ignore_errors=True)
    base = dest / FOLDER
    for folder in ("lib", DYNLOAD, "libs", SITE):
        (base / folder).mkdir(parents=True, exist_ok=True)
    libpython = base / "lib" / LIBPYTHON
    shutil.copy2(LIBDIR / LIBPYTHON, libpython)
    relocate.relocate(libpython, None)
    relocate.scrub_prefix(libpython, sys.base_prefix)
    _stdlib_zip(needs.stdlib, base / "lib" / ZIP)
    for ext in needs.dynload:
        shutil.copy2(ext, base / DYNLOAD / ext.name)
        relocate.relocate(base / DYNLOAD / ext.name, "$ORIGIN/../../../libs")
    for soname, lib in needs.libs.items():
        shutil.copy2(lib, base / "libs" / soname)
        relocate.relocate(base / "libs" / soname, "$ORIGIN")
    for top, files in needs.site.items():
        _copy_package(needs.site_roots[top], files, base / SITE)
    runtime = Runtime(root=dest, digest=_manifest(dest), glibc={}, packages=_versions(needs),
                      preload=[so for so in GCC_RUNTIME if so in needs.libs])
    (dest / "parts").mkdir()

    def write_part(part: str, files: list[Path]) -> None:
        with archive.Writer(runtime.archive(part)) as zf:
            for file in files:
                zf.add(f"resources/{FOLDER}/{file.relative_to(base).as_posix()}",
                       file.read_bytes(), mode=file.stat().st_mode)
    parts = sorted(runtime.files().items())
    for part, files in parts:
        runtime.glibc[part] = elf.glibc_floor(files)[0]
    # the parts' archives side by side (zlib deflates without holding the GIL)
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for job in [pool.submit(write_part, part, files) for part, files in parts]:
            job.result()
    fields = {k: v for k, v in asdict(runtime).items() if k != "root"}
    (dest / "runtime.json").write_text(json.dumps(fields, indent=1) + "\n")
    return runtime


def _pyc(source: Path, name: str) -> bytes:
    """``source`` compiled, unchecked-hash .pyc, its code's file name ``name``."""
    return bytecode.compiled(source.read_bytes(), name, bytecode.UNCHECKED)


def _stdlib_zip(files: set[Path], dest: Path) -> None:
    """The stdlib modules ``files`` as .pyc in the zip ``dest``; ``_sysconfigdata`` with
    the build's prefix replaced by the runtime's place in the FMU."""
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zf:
        for source in sorted(files):
            rel = source.relative_to(STDLIB).as_posix()
            if source.name.startswith("_sysconfigdata"):
                with tempfile.TemporaryDirectory() as tmp:
                    clean = Path(tmp) / source.name
                    clean.write_text(source.read_text().replace(
                        sys.base_prefix, f"@fmu/resources/{FOLDER}"))
                    data = _pyc(clean, rel)
            else:
                data = _pyc(source, rel)
            zf.writestr(zipfile.ZipInfo(rel[:-3] + ".pyc", ZIP_TIME), data,
                        zipfile.ZIP_DEFLATED)


def _copy_package(root: Path, files: set[Path], site: Path) -> None:
    """``files`` (of the site-packages folder ``root``) into ``site``, each .py with its
    unchecked-hash .pyc beside (``__pycache__``)."""
    for source in sorted(files):
        rel = source.relative_to(root)
        dest = site / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, dest)
        if source.suffix == ".py":
            pyc = Path(bytecode.cache_name(dest.as_posix()))
            pyc.parent.mkdir(exist_ok=True)
            pyc.write_bytes(_pyc(source, rel.as_posix()))


def _versions(needs: Needs) -> dict[str, str]:
    owners = metadata.packages_distributions()
    return {top: metadata.version(owners[top][0]) for top in sorted(needs.site)
            if owners.get(top)}


def _manifest(dest: Path) -> str:
    """Write dest/MANIFEST (sha256 and path of every runtime file); its digest."""
    base = dest / FOLDER
    lines = [f"{hashlib.sha256(f.read_bytes()).hexdigest()}  {f.relative_to(base).as_posix()}"
             for f in sorted(base.rglob("*")) if f.is_file()]
    text = "\n".join(lines) + "\n"
    (dest / "MANIFEST").write_text(text)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
