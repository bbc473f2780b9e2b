"""``auvtrack check``: the FMU compliance check (``compliance`` runs every check,
``report`` holds the verdicts, ``rules`` the severity and the rule of each kind of finding,
``runs`` the checks that run the FMU in child processes (``child``: each in its own process
group): ``fmu_probe`` for co-simulation, ``probe_me`` and ``me_run`` for Model Exchange,
through ``fmu_instance``; ``confirm`` makes a failed FMU state, reset or two instances again
the second way, ``by_hand`` (fmpy's classes driven by hand); ``crash`` names the FMI call a
crash happened in; ``c_host`` compiles and runs the C hosts ``hosts/fmi*_host.c``,
``selfcontained`` runs one where this machine's Pythons are hidden).

Checks any FMU: may use ``master.fmi`` (the FMI callbacks) and ``fmus.contract`` (the
interface a role must offer), nothing else of the product.
"""
