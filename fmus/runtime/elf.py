"""What an ELF shared object asks of the dynamic linker, read with pyelftools: its SONAME,
the libraries it needs (DT_NEEDED) and the newest glibc symbol version it needs
(``.gnu.version_r``), from which the runtime's glibc floor is computed."""
from __future__ import annotations

from pathlib import Path

from elftools.elf.dynamic import DynamicSection
from elftools.elf.elffile import ELFFile
from elftools.elf.gnuversions import GNUVerNeedSection

# the libraries glibc provides: never bundled, the target's own are used
GLIBC = frozenset({"libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2", "librt.so.1",
                   "libutil.so.1", "libresolv.so.2", "ld-linux-x86-64.so.2"})


def is_elf(path: Path) -> bool:
    with open(path, "rb") as f:
        return f.read(4) == b"\x7fELF"


def dynamic(path: Path) -> tuple[str | None, list[str]]:
    """(SONAME or None, the DT_NEEDED names) of ``path``."""
    soname, needed = None, []
    with open(path, "rb") as f:
        for section in ELFFile(f).iter_sections():
            if isinstance(section, DynamicSection):
                for tag in section.iter_tags():
                    if tag.entry.d_tag == "DT_SONAME":
                        soname = tag.soname
                    elif tag.entry.d_tag == "DT_NEEDED":
                        needed.append(tag.needed)
    return soname, needed


def _version(name: str) -> tuple[int, ...]:
    return tuple(int(part) for part in name.split("_", 1)[1].split(".") if part.isdigit())


def glibc_needed(path: Path) -> tuple[int, ...]:
    """The newest ``GLIBC_x.y`` version ``path`` needs from glibc's libraries, () none."""
    newest: tuple[int, ...] = ()
    with open(path, "rb") as f:
        for section in ELFFile(f).iter_sections():
            if isinstance(section, GNUVerNeedSection):
                for need, auxiliaries in section.iter_versions():
                    if need.name in GLIBC:
                        for aux in auxiliaries:
                            if aux.name.startswith("GLIBC_2"):
                                newest = max(newest, _version(aux.name))
    return newest


def glibc_floor(files) -> tuple[str, Path | None]:
    """The oldest glibc that every ELF file of ``files`` runs on ("2.36"), and the first
    file that needs it."""
    floor, which = (2, 0), None
    for path in files:
        if is_elf(path):
            needed = glibc_needed(path)
            if needed > floor:
                floor, which = needed, path
    return ".".join(map(str, floor)), which
