"""Engines that run an SSP for ``auvtrack run --engine``.

* ``master`` (the default): our fmpy master (``master.simulate``), in this process.
* ``libcosim``: OSP libcosim (PyPI ``libcosimpy``, a C++ master), on the SSP unchanged, in a
  child process (``auvtrack.engines.libcosim``). Same results layout (minus the first row:
  libcosim records no row for the state after initialization); see docs/interop.md.
"""
from __future__ import annotations

from master import MasterError

ENGINES = ("master", "libcosim")
DEFAULT_ENGINE = "master"


class EngineError(MasterError):
    """An engine could not run the SSP; ``str(e)`` is one line."""
