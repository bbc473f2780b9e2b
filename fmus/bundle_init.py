"""``__init__`` of the package an FMU bundles its code in (``resources/auvtrack_<digest>_<model>/``).

``fmus/build.py`` copies this file there as ``__init__.py``. It has nothing to do: our FMI
binary has already put the FMU's site-packages (numpy, filterpy) on ``sys.path``, from the
FMU's Python configuration (``resources/auvtrack_python.cfg``, ``fmus/python_config.py``).
"""
