"""Where auvtrack finds its sources and puts what it builds.

* ``SSP_SOURCES``: the built-in SSP files (the ``ssp`` package's data), wherever
  auvtrack is installed or checked out.
* ``cache_root()``: the per-user cache folder (``platformdirs``: on Linux
  ``$XDG_CACHE_HOME/auvtrack``, by default ``~/.cache/auvtrack``), which holds the default
  build folders (``auvtrack.build.default_build_dir``).
* ``write_whole(target, write)``: a file written under a hidden temporary name and renamed,
  so that none of what auvtrack writes is ever found half written (an interrupted command,
  a full disk); an OSError names ``target``.
* ``run_results(folder)``: the results file of the run in ``folder``.
"""
from __future__ import annotations

from pathlib import Path

import ssp

SSP_SOURCES = Path(ssp.__file__).resolve().parent
APP = "auvtrack"


def write_whole(target: Path, write) -> Path:
    """``write(partial)`` (a path beside ``target``: ``.NAME.part``), then renamed to
    ``target``; on any failure or interruption the partial file is removed. Its mode is the
    one the umask gives, as for any file opened for writing."""
    target = Path(target)
    partial = target.with_name(f".{target.name}.part")
    try:
        write(partial)
        partial.replace(target)
    except BaseException as e:
        try:
            partial.unlink(missing_ok=True)
        except OSError:  # a read-only folder: nothing was written to remove
            pass
        if isinstance(e, OSError):  # the file it was writing, not its hidden partial name
            raise OSError(e.errno, e.strerror, str(target)) from e
        raise
    return target


def cache_root() -> Path:
    """The per-user cache folder (``master.usercache``: MasterError, one line, where there
    is none, e.g. no HOME and a user id without a home directory)."""
    from master import usercache  # noqa: PLC0415
    return usercache.folder()


def run_results(folder: Path) -> Path:
    """``folder``'s results.csv or results.parquet; ReportError (exit status 1) if it has
    neither."""
    from auvtrack.errors import ReportError
    from master.output.results import results_file

    path = results_file(folder)
    if path is None:
        raise ReportError(f"no results.csv or results.parquet in {folder}")
    return path
