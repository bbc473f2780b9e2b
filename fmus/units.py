"""SI units used by our FMUs, as FMI 2.0 UnitDefinitions.

Each unit is given by its exponents of the SI base units (kg, m, s, rad); radians count as
a base unit, as FMI 2.0 allows. ``DISPLAY`` gives the display units people read angles in.
"""
from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement

# unit name -> exponents {base unit: exponent}
BASE_UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "kg": {"kg": 1},
    "m/s": {"m": 1, "s": -1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s2": {"rad": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg/s": {"kg": 1, "s": -1},
    "kg/m": {"kg": 1, "m": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg.m2/s": {"kg": 1, "m": 2, "s": -1},
    "m2/s3": {"m": 2, "s": -3},
    "N/m": {"kg": 1, "s": -2},
    "N/(m.s)": {"kg": 1, "s": -3},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m/(rad.s)": {"kg": 1, "m": 2, "s": -3, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "1": {},
}

# unit name -> (display unit name, factor) with display value = factor * value
DISPLAY: dict[str, tuple[str, float]] = {
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
}


def unit_definitions(names: set[str]) -> Element:
    """``<UnitDefinitions>`` for the given unit names (sorted, so the XML is reproducible)."""
    root = Element("UnitDefinitions")
    for name in sorted(names):
        if name not in BASE_UNITS:
            raise KeyError(f"unit '{name}' has no definition in fmus/units.py")
        unit = SubElement(root, "Unit", name=name)
        SubElement(unit, "BaseUnit", {k: str(e) for k, e in BASE_UNITS[name].items()})
        if name in DISPLAY:
            display, factor = DISPLAY[name]
            SubElement(unit, "DisplayUnit", name=display, factor=repr(factor))
    return root
