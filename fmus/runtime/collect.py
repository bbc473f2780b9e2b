"""What the FMUs need from the build's Python, from their traces (``trace.py``): the pure
standard-library modules, the extension modules of lib-dynload, the files of each
site-packages distribution they import, and the non-glibc shared libraries all of these
link (found by walking DT_NEEDED from the files mapped at run time, then ``ldconfig``'s
cache)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
from dataclasses import dataclass, field
from pathlib import Path

from fmus.runtime import elf

STDLIB = Path(sysconfig.get_paths()["stdlib"]).resolve()
DYNLOAD = STDLIB / "lib-dynload"
# _hashlib links libcrypto (4.7 MB, which reads /usr/lib/ssl/openssl.cnf): left out;
# hashlib then uses these builtin modules
REPLACED = {"_hashlib": ("_md5", "_sha1", "_sha256", "_sha512", "_sha3", "_blake2")}
WHOLE = ("encodings",)            # codecs are looked up by name, lazily
# site-packages entries that the build's .pth files load, not the FMUs
NOT_PACKAGES = ("__editable__", "_distutils_hack")


@dataclass
class Needs:
    """The build's files an FMU set needs, by kind (absolute paths)."""
    stdlib: set[Path] = field(default_factory=set)
    dynload: set[Path] = field(default_factory=set)
    site: dict[str, set[Path]] = field(default_factory=dict)   # top-level name -> files
    site_roots: dict[str, Path] = field(default_factory=dict)  # top-level name -> folder
    libs: dict[str, Path] = field(default_factory=dict)        # SONAME -> file

    def files(self) -> list[Path]:
        """Every file, sorted (the runtime cache's key is computed from them)."""
        return sorted({*self.stdlib, *self.dynload, *self.libs.values(),
                       *(f for files in self.site.values() for f in files)})


def site_top(path: Path) -> tuple[str, Path] | None:
    """(top-level name, site-packages folder) of a file in a site-packages folder."""
    if "site-packages" not in path.parts:
        return None
    i = path.parts.index("site-packages")
    if i + 1 >= len(path.parts):
        return None
    top = path.parts[i + 1].split(".")[0]     # numpy, numpy.libs, six.py -> six
    return (None if top.startswith(NOT_PACKAGES) else (top, Path(*path.parts[:i + 1])))


def distributions(trace: dict) -> set[str]:
    """The site-packages top-level names an FMU imports."""
    return {found[0] for file in trace["modules"].values() if file
            and (found := site_top(Path(file))) is not None}


def _ldconfig() -> dict[str, Path]:
    """The dynamic linker's cache (``ldconfig -p``): SONAME -> file."""
    ldconfig = shutil.which("ldconfig") or "/sbin/ldconfig"
    if not os.access(ldconfig, os.X_OK):
        return {}
    out = subprocess.run([ldconfig, "-p"], capture_output=True, text=True).stdout
    found: dict[str, Path] = {}
    for line in out.splitlines():
        if "=>" in line and "x86-64" in line:
            found.setdefault(line.split()[0], Path(line.split("=>")[1].strip()))
    return found


def collect(traces: list[dict]) -> Needs:
    """The union of what ``traces`` used, with the libraries their ELF files link."""
    needs, mapped, imported = Needs(), {}, set()
    for file in sorted({Path(f) for trace in traces for f in trace["maps"]}):
        # shared libraries outside site-packages and lib-dynload, by SONAME
        if ".so" in file.name and file.is_file() and "site-packages" not in file.parts \
                and not file.is_relative_to(DYNLOAD):
            mapped.setdefault(elf.dynamic(file)[0] or file.name, file)
    for trace in traces:
        for name, file in trace["modules"].items():
            imported.add(name)
            if name.split(".")[0] in REPLACED:
                continue
            needs.stdlib.update(_named_source(name))
            if not file:
                continue
            path = Path(file).resolve()
            top = site_top(path)
            if top is not None:
                needs.site.setdefault(top[0], set()).add(path)
                needs.site_roots[top[0]] = top[1]
            elif path.is_relative_to(DYNLOAD):
                needs.dynload.add(path)
            elif path.is_relative_to(STDLIB) and "site-packages" not in path.parts:
                needs.stdlib.add(path)
    for name, builtin in REPLACED.items():
        if name in imported:
            for module in builtin:
                needs.dynload.update(DYNLOAD.glob(f"{module}.cpython-*.so"))
    for package in WHOLE:
        needs.stdlib.update((STDLIB / package).glob("*.py"))
    _add_parents(needs)
    _add_libraries(needs, mapped)
    return needs


def _named_source(name: str) -> list[Path]:
    """The stdlib source that importing the submodule ``name`` runs, which may not be the
    file of the module ``sys.modules`` holds under that name: a module that puts another in
    its place (Python 3.13's ``collections/abc.py`` installs ``_collections_abc``, which
    3.13 freezes, as ``collections.abc``; the trace then names no file for it, and the
    runtime lacked the file ``import collections.abc`` looks for). A top-level module the
    build's Python froze is frozen in the runtime's libpython too: nothing to add."""
    if "." not in name:
        return []
    base = STDLIB.joinpath(*name.split("."))
    return [f for f in (base.with_suffix(".py"), base / "__init__.py") if f.is_file()]


def _add_parents(needs: Needs) -> None:
    """Every package's ``__init__.py`` above a needed file, and each distribution's
    ``<top>.libs`` folder (auditwheel's bundled libraries) whole."""
    for top, files in needs.site.items():
        root = needs.site_roots[top]
        for file in list(files):
            for parent in file.relative_to(root).parents:
                init = root / parent / "__init__.py"
                if parent != Path(".") and init.is_file():
                    files.add(init)
        for libs in root.glob(f"{top}.libs"):
            files.update(p for p in libs.rglob("*") if p.is_file())


def _add_libraries(needs: Needs, mapped: dict[str, Path]) -> None:
    """The non-glibc libraries, outside site-packages, that the needed ELF files link."""
    cache = None
    todo = [*needs.dynload, *(f for files in needs.site.values() for f in files
                              if ".so" in f.name)]
    while todo:
        for name in elf.dynamic(todo.pop())[1]:
            if name in elf.GLIBC or name in needs.libs or name.startswith("libpython"):
                continue
            found = mapped.get(name)
            if found is None:
                cache = _ldconfig() if cache is None else cache
                found = cache.get(name)
            if found is None or "site-packages" in found.parts:
                continue   # a wheel's own library (RUNPATH $ORIGIN/...), bundled with it
            needs.libs[name] = found.resolve()
            todo.append(found.resolve())
