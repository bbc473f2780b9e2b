"""Which adapter (``master.fmi.adapter.Adapter``) runs an FMU that is not FMI 2.0
co-simulation: FMI 1.0 or 3.0 co-simulation, or Model Exchange of any version."""

from __future__ import annotations

from master.fmi.adapter import Adapter


def adapted(model, name: str, log, solver=None) -> Adapter:
    """The adapter of ``model``'s FMI version and interface for instance ``name``: FMI 1.0
    or 3.0 co-simulation, or Model Exchange (FMI 1.0, 2.0, 3.0) integrated by ``solver``
    (``master.fmi.me.Solver``)."""
    if model.interface == "ModelExchange":
        from master.fmi.me import MeSlave

        return MeSlave(model, name, log, solver)
    if model.fmi_version == "1.0":
        from master.fmi.fmi1 import Fmi1Slave

        return Fmi1Slave(model, name, log)
    from master.fmi.fmi3 import Fmi3Slave

    return Fmi3Slave(model, name, log)
