"""``python -m auvtrack``: the ``auvtrack`` command."""
from auvtrack.cli import entry

entry()
