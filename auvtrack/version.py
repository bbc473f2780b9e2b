"""auvtrack's version: the one place it is written (pyproject.toml reads it from here), so
that knowing it costs no ``importlib.metadata`` scan of the installed distributions."""

__version__ = "0.1.0"
