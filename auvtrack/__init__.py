"""auvtrack: FMI 2.0 co-simulation components for AUV target tracking, and an SSP master.

``auvtrack.simulate(...)`` runs the built-in paper scenario (or any SSP) from Python
(``auvtrack.api``); the command line is ``auvtrack`` (``auvtrack.cli``).
"""
from auvtrack.version import __version__


def __getattr__(name: str):
    """``simulate`` and ``Result`` come from ``auvtrack.api``, imported on first use."""
    if name in ("simulate", "Result"):
        from auvtrack import api
        return getattr(api, name)
    raise AttributeError(f"module 'auvtrack' has no attribute {name!r}")
