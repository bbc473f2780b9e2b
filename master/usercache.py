"""The per-user cache folder, ``<user cache>/auvtrack`` (``platformdirs``: on Linux
``$XDG_CACHE_HOME/auvtrack``, else ``~/.cache/auvtrack``), where the builds, the FMU
extractions (``master.extracted``) and the compiled C loops (``master.native``) are kept.

Where there is no user cache folder to find (no ``HOME``, no ``XDG_CACHE_HOME``, and a user
id without a home directory in the password database: ``docker run --user 1234`` and
other CI containers), ``folder`` raises one ``MasterError`` that says what to set, rather
than platformdirs' traceback (or, with platformdirs before 4.x, a relative ``~/.cache``
made in the working folder).
"""
from __future__ import annotations

import os
from pathlib import Path

from master.errors import MasterError

APP = "auvtrack"


def folder() -> Path:
    """``<user cache>/auvtrack``, an absolute path; MasterError if there is none."""
    import platformdirs  # noqa: PLC0415 - only when a cache is looked for
    try:
        path = Path(platformdirs.user_cache_dir(APP, appauthor=False))
    except (RuntimeError, KeyError, OSError):   # no home directory to expand '~' to
        path = None
    if path is None or not path.is_absolute():
        raise MasterError(
            f"cannot tell where the per-user cache folder is: HOME is not set and user id "
            f"{os.getuid()} has no home directory (set XDG_CACHE_HOME or HOME to a "
            "writable folder)")
    return path
