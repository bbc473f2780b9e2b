"""Ecos (PyPI ``ecospy``): its command line ``ecos simulate`` on an SSP, and its CSV file.

Not an engine of ``auvtrack run``: the interop test (tests/interop/test_interop_ecos.py) and
the host matrix (benchmarks/host_matrix.py) run Ecos's own program on our paper SSP, in a
process of its own, as a user would (docs/interop.md):

    ecos simulate --path paper.ssp --stepSize 0.1 --stopTime 1440 --parameterSet initial_conditions

What these helpers know about ecospy 0.7.2:

* the wheel ships the program as ``ecospy/binaries/ecos`` (and a copy in the environment's
  ``Scripts/``) without execute permission, so ``command`` starts it through the system's
  dynamic loader when it is not executable; the program and ``libecosc.so`` need Debian's
  ``libtbb12`` (``make tbb``); a usage error exits 114, a failed run 1;
* its fixed-step algorithm steps the FMUs on parallel threads (``std::execution::par``;
  ``--noParallel``: one thread), passes doStep h itself and accumulates time (t += h);
* it writes ``<SSP file stem>.csv`` into its working folder (``result_file``): a row after
  initialization (t = 0) and one after every step; columns ``iterations, time`` and
  ``Component::variable[REAL|INT|BOOL|STR]``; Reals printed with six decimals
  (``std::to_string``), which limits any comparison to 5e-7 in absolute terms;
* ``--csvConfig FILE`` chooses the columns (``csv_config``): writing all 102 variables
  takes about half of a paper run's time;
* it applies at most one parameter set, the one ``--parameterSet NAME`` names (the option
  takes one name): Ecos gathers every ssv:ParameterSet of the SSD, inline or in a ``.ssv``
  file, by its name, and applies the set NAME to the components that hold it; every other
  ParameterBinding is ignored, and so is an unknown NAME, silently. Our paper SSD names its
  inline sets "paper" (values equal to the FMUs' defaults) and its ``.ssv`` file
  "initial_conditions" (the Vehicle's start): ``--parameterSet initial_conditions`` gives our
  scenario.
"""
from __future__ import annotations

import csv
import importlib.util
import os
from pathlib import Path
from typing import Iterable
from xml.sax.saxutils import quoteattr

import numpy as np

LOADER = Path("/lib64/ld-linux-x86-64.so.2")   # ecospy's binaries are Linux x86-64 only


class EcosUnavailable(Exception):
    """Ecos cannot run here; ``str(e)`` says why, in one line."""


def binary() -> Path:
    """The ``ecos`` program of the installed ecospy."""
    spec = importlib.util.find_spec("ecospy")
    if spec is None or not spec.submodule_search_locations:
        raise EcosUnavailable("the package ecospy is not installed (pip install ecospy)")
    path = Path(next(iter(spec.submodule_search_locations))) / "binaries" / "ecos"
    if not path.is_file():
        raise EcosUnavailable(f"ecospy has no program {path}")
    return path


def check() -> None:
    """Raise ``EcosUnavailable`` unless ecospy imports (it loads its native library, which
    needs libtbb.so.12) and its program is there."""
    try:
        import ecospy  # noqa: F401
    except (ImportError, OSError) as e:
        raise EcosUnavailable(f"ecospy does not import: {' '.join(str(e).split())} "
                              "(Debian's libtbb12: make tbb)") from None
    binary()


def command(ssp: str | Path, *, stop_time: float, step_size: float,
            parameter_set: str | None = None, csv_config: str | Path | None = None,
            log_level: str | None = None, parallel: bool = True) -> list[str]:
    """argv of ``ecos simulate`` on ``ssp`` (run it in the folder that should get the CSV)."""
    program = binary()
    argv = [str(program)] if os.access(program, os.X_OK) else [str(LOADER), str(program)]
    argv += ["simulate", "--path", str(Path(ssp).resolve()), "--stepSize", repr(float(step_size)),
             "--stopTime", repr(float(stop_time))]
    if parameter_set is not None:
        argv += ["--parameterSet", parameter_set]
    if csv_config is not None:
        argv += ["--csvConfig", str(Path(csv_config).resolve())]
    if log_level is not None:
        argv += ["--logLevel", log_level]
    if not parallel:
        argv.append("--noParallel")
    return argv


def write_csv_config(path: str | Path, variables: Iterable[str]) -> Path:
    """An Ecos CSV configuration that logs ``variables`` ("Component.variable"). Ecos matches
    a variable by its name within every listed component: "Vehicle.x" and "Target.y" also
    log Vehicle.y and Target.x."""
    components: dict[str, list[str]] = {}
    for name in variables:
        comp, dot, var = name.partition(".")
        if not dot or not comp or not var:
            raise ValueError(f"not a Component.variable name: {name!r}")
        components.setdefault(comp, []).append(var)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<ecos:CsvConfig xmlns:ecos="http://github.com/Ecos-platform/ecos">',
             "  <ecos:components>"]
    for comp, names in components.items():
        lines.append(f"    <ecos:component name={quoteattr(comp)}>")
        lines += [f"      <ecos:variable name={quoteattr(v)}/>" for v in names]
        lines.append("    </ecos:component>")
    lines += ["  </ecos:components>", "</ecos:CsvConfig>", ""]
    path = Path(path)
    path.write_text("\n".join(lines))
    return path


def result_file(folder: str | Path, ssp: str | Path) -> Path:
    """Where ``ecos simulate --path SSP`` run in ``folder`` writes its CSV."""
    return Path(folder) / (Path(ssp).stem + ".csv")


def read_results(path: str | Path) -> dict[str, np.ndarray]:
    """Ecos's CSV as "time" and "Component.variable" -> float array (Booleans 0/1)."""
    with open(path, newline="") as f:
        header = [h.strip() for h in next(csv.reader(f))]
    if header[:2] != ["iterations", "time"]:
        raise ValueError(f"{path}: not an Ecos CSV (header starts {header[:2]})")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    columns = {"time": data[:, 1]}
    for i, name in enumerate(header[2:], start=2):
        comp, _, rest = name.partition("::")
        columns[f"{comp}.{rest.split('[', 1)[0]}"] = data[:, i]
    return columns
