"""A generic FMI 2.0 co-simulation master driven by SSP 1.0 files (built on fmpy)."""

from master.errors import MasterError
from master.simulation import SimulationResult, simulate

__all__ = ["simulate", "SimulationResult", "MasterError"]
