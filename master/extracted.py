"""FMUs and SSP archives extracted once and reused by every later run: a per-user folder of
extractions, each named after the archive's contents.

An FMU or ``.ssp`` is a ZIP archive whose central directory lists every member's name, size
and CRC-32; their SHA-256 (``fingerprint``, read from the directory alone, no member is
decompressed) names the extraction, so a copy of the same archive anywhere (the FMUs an SSP
archive holds, the same file in another folder) finds it again. A new FMU is
extracted into a temporary folder beside the others and renamed into place (two processes
extracting the same FMU at once: the first rename wins, the other's copy is removed), then
marked ready; a use touches the mark where it can (a read-only folder of extractions, or
one another user made, is used as it is). When the extractions together exceed
``MAX_BYTES``, the least recently used ones not used within ``KEEP_S`` are removed. The
folders get the mode the umask gives (as ``mkdir``), so that users who share a folder of
extractions (``AUVTRACK_FMU_CACHE``) can read each other's.

The folder is ``$AUVTRACK_FMU_CACHE``, else ``<user cache>/auvtrack/fmus-extracted``
(``platformdirs``: on Linux ``$XDG_CACHE_HOME``, by default ``~/.cache``);
``AUVTRACK_FMU_CACHE=off`` extracts into each run's own temporary folder instead (for an FMU
that writes into its own folder while it runs: runs of one FMU share the extraction). Users
only read an extraction.
"""
from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import time
import zipfile
from pathlib import Path

ENVIRONMENT = "AUVTRACK_FMU_CACHE"
OFF = ("off", "0", "no", "false")
READY = ".ready"
MAX_BYTES = 4 << 30      # all extractions together
KEEP_S = 3600.0          # one used within the last hour is never removed


def cache_root() -> Path | None:
    """The folder of extractions, or None when switched off."""
    given = os.environ.get(ENVIRONMENT)
    if given is not None:
        return None if given.strip().lower() in OFF or not given.strip() else Path(given)
    from master import usercache  # noqa: PLC0415
    return usercache.folder() / "fmus-extracted"


def fingerprint(archive: zipfile.ZipFile) -> str:
    """SHA-256 (hex, 32 digits) over each member's name, size and CRC-32, in order."""
    digest = hashlib.sha256()
    for info in archive.infolist():
        digest.update(f"{info.filename}\0{info.file_size}\0{info.CRC}\n".encode())
    return digest.hexdigest()[:32]


def _size(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file() and not f.is_symlink())


def _prune(root: Path, now: float) -> None:
    """Remove the least recently used extractions while all of them exceed MAX_BYTES,
    sparing those used within KEEP_S, and what killed processes left half extracted."""
    for part in root.glob("*.part-*"):
        try:
            if now - part.stat().st_mtime > KEEP_S:
                shutil.rmtree(part, ignore_errors=True)
        except OSError:
            continue
    entries = []
    for mark in root.glob(f"*{READY}"):
        folder = mark.with_suffix("")
        try:
            entries.append((mark.stat().st_mtime, folder, mark, _size(folder)))
        except OSError:
            continue
    total = sum(size for *_, size in entries)
    for used, folder, mark, size in sorted(entries, key=lambda e: e[0]):
        if total <= MAX_BYTES:
            break
        if now - used < KEEP_S:
            continue
        mark.unlink(missing_ok=True)
        shutil.rmtree(folder, ignore_errors=True)
        total -= size


def _new_folder(root: Path, prefix: str) -> Path:
    """A new folder ``root/prefix<random>`` with the mode the umask gives (tempfile.mkdtemp's
    is 0700, which would keep other users out of a shared folder of extractions)."""
    while True:
        work = root / f"{prefix}{secrets.token_hex(4)}"
        try:
            work.mkdir()
            return work
        except FileExistsError:
            continue


def extracted(archive: zipfile.ZipFile, root: Path, extract) -> Path:
    """The extraction of the (already checked) ``archive`` under ``root``: an existing one,
    else ``extract(folder)`` into a new folder moved into place."""
    folder = root / fingerprint(archive)
    mark = folder.with_name(folder.name + READY)
    if mark.is_file() and folder.is_dir():
        try:
            os.utime(mark)
        except OSError:   # a read-only folder, another user's mark: only its age is lost
            pass
        return folder
    root.mkdir(parents=True, exist_ok=True)
    work = _new_folder(root, f"{folder.name}.part-")
    try:
        extract(work)
        try:
            work.rename(folder)
        except OSError:   # extracted meanwhile by another process (or a stale folder)
            if not folder.is_dir():
                raise
            shutil.rmtree(work, ignore_errors=True)
        mark.touch()
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    _prune(root, time.time())
    return folder
