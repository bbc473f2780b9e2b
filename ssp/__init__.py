"""The built-in SSP sources, installed as package data: the paper scenario's SSD and SSV
files (one folder per variant, ``auvtrack.scenario.VARIANTS``), event files and campaigns."""
