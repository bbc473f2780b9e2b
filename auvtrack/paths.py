"""Where auvtrack finds its sources and puts what it builds.

* ``SSP_SOURCES``: the built-in SSP files (the ``ssp`` package's data), wherever
  auvtrack is installed or checked out.
* ``default_build_dir()``: the per-user cache folder of this version of the sources and
  this Python, ``<user cache>/auvtrack/<version>-<digest>`` (``platformdirs``: on Linux
  ``$XDG_CACHE_HOME/auvtrack``, by default ``~/.cache/auvtrack``); a build there is reused
  until the sources or the Python change.
"""
from __future__ import annotations

from pathlib import Path

import ssp

SSP_SOURCES = Path(ssp.__file__).resolve().parent
APP = "auvtrack"


def cache_root() -> Path:
    import platformdirs
    return Path(platformdirs.user_cache_dir(APP, appauthor=False))


def default_build_dir() -> Path:
    from auvtrack import __version__
    from auvtrack.build import source_digest
    return cache_root() / f"{__version__}-{source_digest()[:16]}"
