"""A generic FMI 2.0 co-simulation master driven by SSP 1.0 and 2.0 files (built on fmpy).

``simulate`` and ``SimulationResult`` (``master.simulation``) and ``Session``
(``master.session``: one load, many runs) are imported on first use, so that a process
importing one module of the package (a worker process: ``master.workers.remote``) does not
load all of it. The packages by role are drawn in docs/design.md ("Layout").
"""

from master.errors import MasterError

__all__ = ["simulate", "SimulationResult", "Session", "MasterError"]


def __getattr__(name: str):
    if name in ("simulate", "SimulationResult"):
        from master import simulation
        return getattr(simulation, name)
    if name == "Session":
        from master.session import Session
        return Session
    raise AttributeError(f"module 'master' has no attribute {name!r}")
