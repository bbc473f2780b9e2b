"""Build our five FMUs with pythonfmu: ``python -m fmus.build DEST_DIR``.

Each FMU bundles, under ``resources/``, its slave script, the shared FMI glue (``fmus/``
minus this file) and the ``components/`` package. Run it in a fresh process (as
``auvtrack build`` does): pythonfmu imports each slave module by its file name, and a
process that later loads the built FMUs must not already hold those modules.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
COMPONENTS = HERE.parent / "components"

# FMU model name -> slave script in this folder
SLAVES = {
    "Target": "auvtrack_target.py",
    "Vehicle": "auvtrack_vehicle.py",
    "Sonar": "auvtrack_sonar.py",
    "Estimator": "auvtrack_estimator.py",
    "Controller": "auvtrack_controller.py",
}
GLUE = ("__init__.py", "contract.py", "slave.py", "units.py")


def build_fmus(dest: Path) -> dict[str, Path]:
    """Build every FMU into ``dest``; returns model name -> .fmu path."""
    from pythonfmu.builder import FmuBuilder

    dest.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix="auvtrack_stage_") as tmp:
        stage = Path(tmp)
        (stage / "fmus").mkdir()
        for name in GLUE:
            shutil.copy2(HERE / name, stage / "fmus" / name)
        shutil.copytree(COMPONENTS, stage / "components",
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        for model, script in SLAVES.items():
            built[model] = FmuBuilder.build_FMU(
                HERE / script, dest=dest / f"{model}.fmu",
                project_files=[stage / "fmus", stage / "components"])
    return built


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m fmus.build DEST_DIR")
    for path in build_fmus(Path(sys.argv[1])).values():
        print(path)
