"""``__init__`` of the package an FMU bundles its code in (``resources/auvtrack_<digest>_<model>/``).

``fmus/build.py`` copies this file there as ``__init__.py``, beside ``environment.json`` (the
build environment). It runs before any of the FMU's own modules, in whatever process loads
the FMU, and makes the FMU's dependencies importable there:

the build environment's site-packages (numpy, filterpy) are appended to ``sys.path`` when
they are missing: a host that is not Python embeds a bare interpreter that knows only its
standard library. Appended, not prepended, so a Python host keeps its own packages first.
(libpython itself is loaded by the FMU's binary, ``fmus/fmi2_shim.c``.)

Only the standard library may be used here.
"""
import json
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))

with open(os.path.join(_HERE, "environment.json"), encoding="utf-8") as _f:
    ENVIRONMENT = json.load(_f)

for _path in ENVIRONMENT.get("site_packages", ()):
    if _path not in sys.path and os.path.isdir(_path):
        sys.path.append(_path)

