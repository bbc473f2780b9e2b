"""Locating the SSD of an SSP input: a ``.ssp`` archive, a ``.ssd`` file or a folder.

An archive is extracted once into the per-user folder of extractions and reused by later
runs (``master.extracted``, as FMUs are), or, with that folder switched off, into a
caller-owned work folder; members that would escape it are refused (``master.archive``).
"""

from __future__ import annotations

import os
import posixpath
import zipfile
from dataclasses import dataclass
from pathlib import Path

from master.archive import check_members, safe_extract
from master.errors import MasterError
from master.extracted import ENVIRONMENT, cache_root, extracted

SSD_NAME = "SystemStructure.ssd"


@dataclass(frozen=True)
class SspSource:
    """Where the SSD is on disk, and how to name its files in messages.

    ``root`` is the folder that relative ``source`` URIs resolve against (the
    SSD's folder); ``display_root`` is how that folder is shown to the user;
    ``archived`` tells whether sources must stay inside ``root``.
    """

    ssd_path: Path
    root: Path
    display_root: str
    archived: bool

    @property
    def ssd_display(self) -> str:
        return self.display(self.ssd_path)

    def display(self, path: Path) -> str:
        """``path`` as the user would recognise it (relative to how they named the input)."""
        rel = Path(os.path.relpath(path, self.root)).as_posix()
        return posixpath.normpath(posixpath.join(self.display_root, rel)) if self.display_root else rel


def open_source(path: str | Path, workdir: Path) -> SspSource:
    """Resolve ``path`` to its SSD; extract a ``.ssp`` archive into ``workdir``."""
    given = str(path)
    path = Path(path)
    if not path.exists():
        raise MasterError(f"no such file: {given}")
    if path.is_dir():
        ssd = path / SSD_NAME
        if not ssd.is_file():
            raise MasterError(f"{given}: folder holds no {SSD_NAME}")
        return SspSource(ssd.resolve(), path.resolve(), given.rstrip("/\\") or ".", False)
    if path.suffix.lower() == ".ssp" or (path.suffix.lower() != ".ssd" and zipfile.is_zipfile(path)):
        root = _extraction(path, workdir, given)
        ssd = root / SSD_NAME
        if not ssd.is_file():
            raise MasterError(f"{given}: archive has no {SSD_NAME} at its root")
        return SspSource(ssd, root, given, True)
    if path.suffix.lower() == ".ssd":
        resolved = path.resolve()
        parent = Path(given).parent.as_posix()
        return SspSource(resolved, resolved.parent, "" if parent == "." else parent, False)
    raise MasterError(
        f"{given}: expected a .ssp archive, a .ssd file or a folder holding {SSD_NAME}"
    )


def _extraction(path: Path, workdir: Path, given: str) -> Path:
    """The folder holding the archive's files: its extraction in the per-user folder (made
    now if there is none), or ``workdir/ssp`` when that folder is switched off."""
    cache = cache_root()
    if cache is None:
        root = workdir / "ssp"
        root.mkdir()
        safe_extract(path, root, given)
        return root
    try:
        with zipfile.ZipFile(path) as archive:
            check_members(archive, given)
            return extracted(archive, cache, lambda folder: safe_extract(path, folder, given))
    except zipfile.BadZipFile:
        raise MasterError(f"{given}: not a ZIP archive") from None
    except OSError as e:
        if e.filename is not None and Path(e.filename) == Path(path):  # the archive itself
            raise MasterError(f"{given}: cannot read: {e.strerror or e}") from None
        raise MasterError(f"{given}: cannot extract it into {cache}: {e.strerror or e} (set "
                          f"{ENVIRONMENT} to another folder, or to 'off')") from None
