"""A folder made once into a cache shared by later builds (the runtimes of
``layout.runtime_for``, the C binaries of ``fmus.build``): ``entry(cache, name, ready,
make)``; ``prune(cache, unused)`` removes the entries no build uses any more.

The entry is made in ``cache/<name>.part`` by one process at a time, holding an exclusive
``flock`` of ``cache/<name>.lock``, and renamed into place when whole. Another build that
needs the same entry meanwhile waits for it and then finds it made (rather than making a
second copy on a busy machine). A kernel lock ends with its process, so a ``.part``
folder found while holding the lock was left by a build that was killed (SIGKILL, a lost
machine) half way: it is removed before the entry is made again, and a killed build leaves
nothing behind for long (before, each kill left its partial folder, a runtime's up to
~100 MB, for good). Partial folders of the earlier naming (``<name>.<random>``, no lock)
are removed once an hour old.
"""
from __future__ import annotations

import fcntl
import os
import shutil
import time
from pathlib import Path
from typing import Callable

PART, LOCK = ".part", ".lock"
STALE_S = 3600.0   # a partial folder of the earlier naming this old belongs to no build


def entry(cache: Path, name: str, ready: Callable[[Path], bool],
          make: Callable[[Path], object]) -> Path:
    """``cache/name``: as it is when ``ready`` says so, else ``make(an empty folder)``,
    renamed into place (one process at a time; see the module docstring)."""
    folder = cache / name
    if ready(folder):
        _touch(folder)
        return folder
    cache.mkdir(parents=True, exist_ok=True)
    with open(cache / f"{name}{LOCK}", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if ready(folder):        # made meanwhile by the process we waited for
            return folder
        partial = cache / f"{name}{PART}"
        shutil.rmtree(partial, ignore_errors=True)   # a killed build's: no lock holds it
        _remove_stale(cache, name)
        if folder.exists():      # not ready: incomplete, and nobody uses it
            shutil.rmtree(folder)
        partial.mkdir()
        try:
            make(partial)
            partial.rename(folder)
        except BaseException:    # a failure or an interruption: nothing half made stays
            shutil.rmtree(partial, ignore_errors=True)
            raise
    return folder


def _remove_stale(cache: Path, name: str) -> None:
    now = time.time()
    for left in cache.glob(f"{name}.*"):
        if left.suffix in (PART, LOCK) or not left.is_dir():
            continue
        try:
            if now - left.stat().st_mtime > STALE_S:
                shutil.rmtree(left, ignore_errors=True)
        except OSError:
            pass


def _touch(folder: Path) -> None:
    """Mark ``folder`` as used now (its time), for ``prune``; best effort (a read-only cache)."""
    try:
        os.utime(folder)
    except OSError:
        pass


def prune(cache: Path, unused: Callable[[Path], bool], keep_s: float = STALE_S) -> list[Path]:
    """Remove the entries of ``cache`` that ``unused`` says no build needs and that were
    neither made nor used (``entry``) within ``keep_s``; one that a build is making (its
    lock held) stays. Returns the entries removed."""
    removed = []
    now = time.time()
    for folder in sorted(cache.glob("*")) if cache.is_dir() else ():
        if folder.suffix in (PART, LOCK) or not folder.is_dir():
            continue
        try:
            if now - folder.stat().st_mtime < keep_s or not unused(folder):
                continue
            with open(cache / f"{folder.name}{LOCK}", "a") as lock:
                try:
                    fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:   # being made or remade now
                    continue
                if now - folder.stat().st_mtime >= keep_s and unused(folder):
                    shutil.rmtree(folder, ignore_errors=True)
                    removed.append(folder)
        except OSError:   # gone meanwhile, or a read-only cache
            continue
    return removed
