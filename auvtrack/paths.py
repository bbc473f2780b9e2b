"""Where auvtrack finds its sources and puts what it builds.

* ``SSP_SOURCES``: the built-in SSP files (the ``ssp`` package's data), wherever
  auvtrack is installed or checked out.
* ``cache_root()``: the per-user cache folder (``platformdirs``: on Linux
  ``$XDG_CACHE_HOME/auvtrack``, by default ``~/.cache/auvtrack``), which holds the default
  build folders (``auvtrack.build.default_build_dir``).
"""
from __future__ import annotations

from pathlib import Path

import ssp

SSP_SOURCES = Path(ssp.__file__).resolve().parent
APP = "auvtrack"


def cache_root() -> Path:
    import platformdirs
    return Path(platformdirs.user_cache_dir(APP, appauthor=False))
