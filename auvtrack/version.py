"""The installed distribution's version (``0+unknown`` in a checkout that is not installed)."""
from importlib import metadata

try:
    __version__ = metadata.version("auvtrack")
except metadata.PackageNotFoundError:   # a checkout that is not installed
    __version__ = "0+unknown"
