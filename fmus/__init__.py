"""FMI adapters of the components (one pythonfmu slave per FMU: ``auvtrack_<role>.py`` on
the shared glue ``slave``, ``contract``, ``store``, ``units``) and the build that turns them
into .fmu files (``build``, ``compiler``, ``python_config``; ``vehicle_me`` for the C
Model Exchange Vehicle).

May use ``components`` and pythonfmu, never ``master`` or ``auvtrack``.
"""
