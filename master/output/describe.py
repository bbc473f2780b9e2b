"""What an SSP declares, without loading any FMU: components, connectors, parameter
bindings and the experiment.

For tools that run an SSP with another engine and want the master's view of it (the
results columns ``Component.connector`` in SSD order, the time grid, the bound parameter
values), read with the same validation and flattening as ``simulate``.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from master.run.experiment import Experiment, resolve_experiment
from master.ssp.flatten import flatten
from master.ssp.package import open_source
from master.ssp.ssd import load_ssd


@dataclass(frozen=True)
class ConnectorInfo:
    """``Component.connector``: its kind (input/output/...) and declared type (or None)."""

    name: str
    component: str
    connector: str
    kind: str
    type: str | None


@dataclass(frozen=True)
class SspDescription:
    name: str
    components: tuple[str, ...]
    connectors: tuple[ConnectorInfo, ...]   # component order, then SSD connector order
    # "Component.variable" -> bound value (later wins), as the SSP writes it: an ssv:Real
    # with a unit is in that unit (simulate converts it to the variable's, from the FMU's
    # unit definitions, which describe does not open)
    parameters: dict[str, object]
    experiment: Experiment

    @property
    def columns(self) -> list[str]:
        """The default results columns of ``simulate`` after ``time``."""
        return [c.name for c in self.connectors]


def describe_ssp(ssp_path: str | Path, *, start_time: float | None = None,
                 stop_time: float | None = None,
                 step_size: float | None = None) -> SspDescription:
    """Read and check the SSD of ``ssp_path`` (a .ssp, a .ssd or a folder) as ``simulate``
    does; the times default to the SSD's DefaultExperiment and OSP step size. Raises
    ``MasterError`` (one line) for bad input. No FMU is opened."""
    with tempfile.TemporaryDirectory(prefix="master-describe-", ignore_cleanup_errors=True) as tmp:
        source = open_source(ssp_path, Path(tmp))
        system = flatten(load_ssd(source))
    experiment = resolve_experiment(system.experiment, start_time, stop_time, step_size)
    connectors = tuple(ConnectorInfo(f"{comp.name}.{c.name}", comp.name, c.name, c.kind, c.type)
                       for comp in system.components for c in comp.connectors)
    parameters = {f"{comp.name}.{p.name}": p.value
                  for comp in system.components for p in comp.parameters}
    return SspDescription(system.name, tuple(c.name for c in system.components), connectors,
                          parameters, experiment)
