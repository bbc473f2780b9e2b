"""FMUs as the master calls them: model descriptions (``model``), one call surface, fmpy's
``FMU2Slave``'s, over every FMI version and interface (``adapter`` the shared part,
``versions`` which one for an FMU; ``fmi1``, ``fmi3``, Model Exchange integrated by the
master in ``me`` with each version's calls in ``me_calls``), the FMI callbacks and log
routing (``callbacks``), the hot path's C calls (``fmicall``) and the stop signals'
handlers set again after an FMU's start-up calls (``handlers``).

Knows FMI and fmpy: may use ``master.errors`` and ``master.archive``, never SSP
(``master.ssp``), the run or the workers.
"""
