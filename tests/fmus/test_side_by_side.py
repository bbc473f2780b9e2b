"""Our FMUs share a process with other pythonfmu FMUs and with FMUs of an older build of this
project (different code): no module-name collisions, no stale code (issue 3, item 4)."""
from __future__ import annotations

import json
import math
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import fmu_kit

ROOT = Path(__file__).resolve().parents[2]
RUNNER = Path(__file__).with_name("side_by_side_runner.py")
X_AT_1S = 300.0 + 100.0 * math.sin(1.0 * math.pi / 720)   # eq. (21) after 10 steps of 0.1 s

# A stranger's FMU: its slave file has the name our slave scripts used to have, and it bundles
# a package named 'components' with a module 'target' of its own.
STRANGER = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from components.target import offset


class Stranger(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.x = offset() + current_time + step_size
        return True
'''


@pytest.fixture(scope="module")
def older_build(tmp_path_factory):
    """The Target FMU of a different build: the component's x is off by 1000 m (its runtime
    from the per-user runtime cache, as ``auvtrack build`` takes it: the same inputs give
    the same runtime; its C binaries from the per-user binary cache likewise)."""
    from auvtrack.build import binary_cache, runtime_cache
    work = tmp_path_factory.mktemp("older")
    for package in ("components", "fmus"):
        shutil.copytree(ROOT / package, work / "src" / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    target = work / "src" / "components" / "target.py"
    text = target.read_text()
    assert "return TargetState(self.center_x + self.radius * s," in text
    target.write_text(text.replace("return TargetState(self.center_x + self.radius * s,",
                                   "return TargetState(self.center_x + 1000.0 + self.radius * s,"))
    proc = subprocess.run([sys.executable, "-m", "fmus.build", str(work / "out"),
                           "--runtime-cache", str(runtime_cache()),
                           "--binary-cache", str(binary_cache())],
                          cwd=work / "src", capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return work / "out" / "Target.fmu"


@pytest.fixture(scope="module")
def stranger(tmp_path_factory):
    work = tmp_path_factory.mktemp("stranger")
    package = work / "pkg" / "components"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "target.py").write_text("def offset():\n    return 7.0\n")
    return fmu_kit.build_pythonfmu(STRANGER, "auvtrack_target.py", work, [package],
                                   our_binary=False)


def side_by_side(*fmus, pythonfmu_binary=False) -> dict:
    """Run ``fmus`` in one process that exits normally. Ours never crash it at exit; with
    ``pythonfmu_binary`` (a stranger's FMU with pythonfmu 0.7.0's own binary) the exit may
    still die of that binary's use-after-free (docs/known-issues.md), after the results."""
    proc = subprocess.run([sys.executable, str(RUNNER), *map(str, fmus)], capture_output=True,
                          text=True, timeout=120)
    died_of_pythonfmu = pythonfmu_binary and proc.returncode in (-signal.SIGABRT,
                                                                 -signal.SIGSEGV)
    assert proc.returncode == 0 or died_of_pythonfmu, proc.stderr
    return json.loads(proc.stdout)


def test_ours_beside_another_pythonfmu_fmu_and_an_older_build(build_dir, older_build, stranger):
    ours = build_dir / "fmus" / "Target.fmu"
    got = side_by_side(stranger, ours, older_build, build_dir / "fmus" / "Estimator.fmu",
                       pythonfmu_binary=True)
    assert got["0:Stranger"]["x"] == pytest.approx(7.0 + 1.0)
    assert got["1:Target"]["x"] == pytest.approx(X_AT_1S, abs=1e-12)
    assert got["2:Target"]["x"] == pytest.approx(X_AT_1S + 1000.0, abs=1e-12)
    assert not got["3:Estimator"]["initialized"]      # no ping: runs, holds zeros


def test_the_older_build_loaded_first_does_not_shadow_ours(build_dir, older_build):
    got = side_by_side(older_build, build_dir / "fmus" / "Target.fmu")
    assert got["0:Target"]["x"] == pytest.approx(X_AT_1S + 1000.0, abs=1e-12)
    assert got["1:Target"]["x"] == pytest.approx(X_AT_1S, abs=1e-12)
