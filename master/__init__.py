"""A generic FMI 2.0 co-simulation master driven by SSP 1.0 and 2.0 files (built on fmpy).

``simulate`` and ``SimulationResult`` are imported on first use, so that a process
importing one module of the package (a worker process: ``master.remote``) does not
load all of it.
"""

from master.errors import MasterError

__all__ = ["simulate", "SimulationResult", "MasterError"]


def __getattr__(name: str):
    if name in ("simulate", "SimulationResult"):
        from master import simulation
        return getattr(simulation, name)
    raise AttributeError(f"module 'master' has no attribute {name!r}")
