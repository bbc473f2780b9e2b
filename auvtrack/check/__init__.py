"""``auvtrack check``: the FMU compliance check (``compliance`` runs every check,
``report`` holds the verdicts, ``runs`` the checks that run the FMU in a child process:
``fmu_probe`` for co-simulation, ``probe_me`` and ``me_run`` for Model Exchange, through
``fmu_instance``; ``c_host`` compiles and runs the C host ``hosts/fmi2_host.c``).

Checks any FMU: may use ``master.fmi`` (the FMI callbacks) and ``fmus.contract`` (the
interface a role must offer), nothing else of the product.
"""
