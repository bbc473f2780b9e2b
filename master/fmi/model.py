"""FMU model descriptions: each distinct FMU file extracted once (``master.extracted``)
and read with fmpy."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy.model_description import ModelDescription, ModelVariable

from master.archive import check_members
from master.errors import MasterError
from master.extracted import ENVIRONMENT, cache_root, extracted


@dataclass(frozen=True)
class FmuModel:
    """An extracted FMU, the interface the master uses and its model description (FMI 3.0:
    the scalar view the master uses, ``master.fmi.fmi3``; ``scalars`` maps its value references)."""

    path: Path
    display: str
    unzipdir: Path
    description: ModelDescription
    variables: dict[str, ModelVariable]
    fmi_version: str = "2.0"
    scalars: dict | None = None
    interface: str = "CoSimulation"  # or "ModelExchange" (``master.fmi.me``)

    @property
    def model_identifier(self) -> str:
        return self._interface_description.modelIdentifier

    @property
    def _interface_description(self):
        md = self.description
        return md.coSimulation if self.interface == "CoSimulation" else md.modelExchange

    @property
    def adapted(self) -> bool:
        """Whether the FMU runs behind an adapter (``master.fmi.adapter``): all but FMI 2.0
        co-simulation."""
        return self.fmi_version != "2.0" or self.interface != "CoSimulation"

    def recorded_type(self, var: ModelVariable) -> str:
        """The type a results column of ``var`` has: its type, or ``UInt64`` for an FMI 3.0
        UInt64 (an Integer whose 64 bits are unsigned)."""
        if self.scalars is not None and self.scalars[var.valueReference][0] == "UInt64":
            return "UInt64"
        return var.type

    @property
    def can_get_state(self) -> bool:
        return bool(self._interface_description.canGetAndSetFMUstate)


class ModelCache:
    """Loads each distinct FMU file once: extracted into the per-user folder of extractions
    (``master.extracted``, reused by later runs), or under ``workdir`` when that is
    switched off."""

    def __init__(self, workdir: Path):
        self._workdir = workdir
        self._models: dict[Path, FmuModel] = {}
        self._extractions = cache_root()

    def load(self, path: Path, display: str, implementation: str = "any") -> FmuModel:
        """``implementation``: the SSD's (any, CoSimulation, ModelExchange)."""
        key = (path.resolve(), implementation)
        if key not in self._models:
            unzipdir = self._workdir / f"fmu{len(self._models)}"
            self._models[key] = load_model(path, display, unzipdir, implementation,
                                           self._extractions)
        return self._models[key]


def load_model(path: Path, display: str, unzipdir: Path, implementation: str = "any",
               extractions: Path | None = None) -> FmuModel:
    """Extract the FMU at ``path`` into ``unzipdir`` (or find its extraction in the folder
    ``extractions``) and read its model description; its co-simulation interface unless it
    has none or ``implementation`` is ModelExchange."""
    def extract(folder: Path) -> None:
        try:
            fmpy.extract(path, folder)
        except OSError as e:
            if e.filename is not None and Path(e.filename) == Path(path):   # the FMU itself
                raise MasterError(f"{display}: cannot read the FMU: {e.strerror or e}") from None
            raise   # writing the extraction (a full disk): the callers name its folder
        except Exception as e:  # fmpy raises plain Exceptions with readable text
            raise MasterError(f"{display}: cannot read the FMU: {e}") from None

    try:
        with zipfile.ZipFile(path) as archive:
            check_members(archive, display)
            if extractions is not None:
                try:
                    unzipdir = extracted(archive, extractions, extract)
                except OSError as e:
                    raise MasterError(f"{display}: cannot extract the FMU into {extractions}: "
                                      f"{e.strerror or e} (set {ENVIRONMENT} to another "
                                      "folder, or to 'off')") from None
    except zipfile.BadZipFile:
        raise MasterError(f"{display}: not an FMU (not a ZIP archive)") from None
    if extractions is None:
        try:
            unzipdir.mkdir(parents=True)
            extract(unzipdir)
        except OSError as e:
            raise MasterError(f"{display}: cannot extract the FMU into {unzipdir}: "
                              f"{e.strerror or e}") from None
    return read_extracted(path, display, unzipdir, implementation)


def read_extracted(path: Path, display: str, unzipdir: Path,
                   implementation: str = "any") -> FmuModel:
    """The model of the FMU extracted in ``unzipdir`` (``load_model``; also a worker
    process's, ``master.workers.remote``, which gets the folder)."""
    try:
        description = fmpy.read_model_description(unzipdir, validate=False)
    except Exception as e:  # fmpy raises plain Exceptions with readable text
        raise MasterError(f"{display}: cannot read the FMU: {e}") from None
    version = description.fmiVersion
    if version not in ("1.0", "2.0", "3.0"):
        raise MasterError(f"{display}: FMI {version} FMUs are not supported "
                          "(FMI 1.0, 2.0 and 3.0)")
    interface = "CoSimulation"
    if implementation == "ModelExchange" or description.coSimulation is None:
        if description.modelExchange is None:
            if implementation == "ModelExchange":
                raise MasterError(f"{display}: implementation 'ModelExchange': the FMU (FMI "
                                  f"{version}) has no Model Exchange interface")
            raise MasterError(f"{display}: the FMU has neither a co-simulation nor a Model "
                              "Exchange interface")
        interface = "ModelExchange"
    if implementation == "CoSimulation" and description.coSimulation is None:
        raise MasterError(f"{display}: implementation 'CoSimulation': the FMU has no "
                          "co-simulation interface")
    scalars = None
    if version == "3.0":
        from master.fmi.fmi3 import scalar_description

        description, scalars = scalar_description(description, display)
    variables = {v.name: v for v in description.modelVariables}
    return FmuModel(path, display, unzipdir, description, variables, version, scalars, interface)
