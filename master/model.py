"""FMU model descriptions: each distinct FMU file extracted once and read with fmpy."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy.model_description import ModelDescription, ModelVariable

from master.errors import MasterError
from master.package import check_members


@dataclass(frozen=True)
class FmuModel:
    """An extracted FMI 2.0 co-simulation FMU and its model description."""

    path: Path
    display: str
    unzipdir: Path
    description: ModelDescription
    variables: dict[str, ModelVariable]

    @property
    def model_identifier(self) -> str:
        return self.description.coSimulation.modelIdentifier


class ModelCache:
    """Loads each distinct FMU file once, extracting it under ``workdir``."""

    def __init__(self, workdir: Path):
        self._workdir = workdir
        self._models: dict[Path, FmuModel] = {}

    def load(self, path: Path, display: str) -> FmuModel:
        key = path.resolve()
        if key not in self._models:
            unzipdir = self._workdir / f"fmu{len(self._models)}"
            self._models[key] = load_model(path, display, unzipdir)
        return self._models[key]


def load_model(path: Path, display: str, unzipdir: Path) -> FmuModel:
    """Extract the FMU at ``path`` into ``unzipdir`` and read its model description."""
    try:
        with zipfile.ZipFile(path) as archive:
            check_members(archive, display)
    except zipfile.BadZipFile:
        raise MasterError(f"{display}: not an FMU (not a ZIP archive)") from None
    unzipdir.mkdir(parents=True)
    try:
        fmpy.extract(path, unzipdir)
        description = fmpy.read_model_description(unzipdir, validate=False)
    except Exception as e:  # fmpy raises plain Exceptions with readable text
        raise MasterError(f"{display}: cannot read the FMU: {e}") from None
    if description.fmiVersion != "2.0":
        raise MasterError(f"{display}: FMI {description.fmiVersion} FMUs are not supported "
                          "(only FMI 2.0)")
    if description.coSimulation is None:
        raise MasterError(f"{display}: the FMU does not support co-simulation")
    variables = {v.name: v for v in description.modelVariables}
    return FmuModel(path, display, unzipdir, description, variables)
