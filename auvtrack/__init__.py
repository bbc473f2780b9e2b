"""auvtrack: FMI 2.0 co-simulation components for AUV target tracking, and an SSP master.

``auvtrack.simulate(...)`` runs the built-in paper scenario (or any SSP) from Python
(``auvtrack.api``); the command line is ``auvtrack`` (``auvtrack.cli``).
"""
from importlib import metadata

try:
    __version__ = metadata.version("auvtrack")
except metadata.PackageNotFoundError:   # a checkout that is not installed
    __version__ = "0+unknown"




def __getattr__(name: str):
    """``simulate`` and ``Result`` come from ``auvtrack.api``, imported on first use."""
    if name in ("simulate", "Result"):
        from auvtrack import api
        return getattr(api, name)
    raise AttributeError(f"module 'auvtrack' has no attribute {name!r}")
