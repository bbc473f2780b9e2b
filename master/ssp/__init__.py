"""Reading SSP 1.0 and 2.0 files: archives and folders (``package``), the SSD
(``ssd``, with its signal dictionaries ``ssb``, parameter sets ``ssv``, mappings
``ssm``, transformations ``transforms`` and units ``units``, all parsed through
``xmlio``), and the nested systems flattened into one (``flatten``).

Knows SSP and XML only: may use ``master.errors`` and ``master.archive``, never an FMU
(``master.fmi``) or the run (``master.run``).
"""
