"""ZIP archives extracted safely, for SSP archives (``master.ssp.package``) and FMUs
(``master.fmi.model``): a member that is absolute or would escape the target folder is
refused before anything is written."""

from __future__ import annotations

import zipfile
from pathlib import Path, PurePosixPath

from master.errors import MasterError


def check_members(archive: zipfile.ZipFile, display: str) -> None:
    """Refuse archive members that are absolute or would escape the target folder."""
    for name in archive.namelist():
        p = PurePosixPath(name)
        if "\\" in name or p.is_absolute() or ".." in p.parts or ":" in name:
            raise MasterError(f"{display}: archive member {name!r} escapes the archive folder")


def safe_extract(archive_path: Path, dest: Path, display: str) -> None:
    """Extract a ZIP archive into ``dest`` after checking every member name."""
    try:
        with zipfile.ZipFile(archive_path) as archive:
            check_members(archive, display)
            archive.extractall(dest)
    except zipfile.BadZipFile:
        raise MasterError(f"{display}: not a ZIP archive") from None
    except OSError as e:   # a full disk, a file-size limit: not the output folder's fault
        if e.filename is not None and Path(e.filename) == Path(archive_path):
            raise MasterError(f"{display}: cannot read: {e.strerror or e}") from None
        if e.filename is not None and not str(e.filename).startswith(str(dest)):
            raise
        raise MasterError(f"{display}: cannot extract it into {dest}: "
                          f"{e.strerror or e}") from None
