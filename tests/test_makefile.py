"""The Makefile's set-up on a fresh clone (``make -n``, nothing run): ``make run`` and
``make build`` install the package alone, what running needs; ``make test`` and ``make
test-quick`` add the ``dev`` extra (pytest, playwright, libcosimpy, ecospy, hypothesis)."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def planned(target: str, venv: Path) -> list[str]:
    """The commands ``make TARGET`` would run for a virtual environment not made yet."""
    if shutil.which("make") is None:
        pytest.skip("no make")
    proc = subprocess.run(["make", "-n", target, f"VENV={venv}"], cwd=ROOT,
                          capture_output=True, text=True, check=True)
    return [line.strip() for line in proc.stdout.splitlines()]


def pip_installs(commands: list[str]) -> list[str]:
    return [c.split("pip install --quiet ", 1)[1] for c in commands
            if "pip install --quiet " in c and "--upgrade pip" not in c]


@pytest.mark.parametrize("target", ["run", "build"])
def test_running_installs_the_package_alone(tmp_path, target):
    assert pip_installs(planned(target, tmp_path / "venv")) == ["-e ."]


@pytest.mark.parametrize("target", ["test", "test-quick", "install"])
def test_testing_adds_the_dev_extra(tmp_path, target):
    commands = planned(target, tmp_path / "venv")
    assert pip_installs(commands) == ["-e .", "-e '.[dev]'"]
    if target != "install":
        assert commands.index(next(c for c in commands if "[dev]" in c)) < commands.index(
            next(c for c in commands if "-m pytest" in c))
