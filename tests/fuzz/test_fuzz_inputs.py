"""Fuzzing (issue 17): valid SSD, SSV and campaign files, mutated by Hypothesis
(tests/fuzz/mutations.py), go through the loaders in this process and through `auvtrack
run --stop-time 0.2` / `auvtrack sweep` in a process of their own. Every outcome is a
success or one error line with exit 1 or 2: never a traceback, a hang or a signal.

The example budget is fixed and the examples are derandomized, so CI runs the same
examples in about a minute; AUVTRACK_FUZZ=N runs N times as many, drawn afresh (a longer
run: AUVTRACK_FUZZ=50 .venv/bin/python -m pytest tests/fuzz -p no:cacheprovider).
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from mutations import mutated_toml, mutated_xml
from shared import linked_copy

from auvtrack.sweep import CampaignError, load_campaign
from master import MasterError
from master.output.describe import describe_ssp

ROOT = Path(__file__).resolve().parents[2]
SCALE = int(os.environ.get("AUVTRACK_FUZZ", "1"))
TIMEOUT_S = 120  # one CLI run; a hang fails the example


def budget(examples: int):
    return settings(max_examples=examples * SCALE, deadline=None, derandomize=SCALE == 1,
                    database=None, suppress_health_check=list(HealthCheck))


CAMPAIGN = """\
[campaign]
name = "fuzz"
ssp = "system"
stop_time = 0.2
step = 0.1
algorithm = "jacobi"
metrics = ["distance_min", "max:Vehicle.u", "claims"]
plots = ["distance_min"]
format = "csv"

[parameters]
"Controller.desired_distance" = 40.0

[grid]
"Sonar.sigma_bearing" = [0.01, 0.02]
"Vehicle.current_speed" = { from = 0.0, to = 0.2, num = 2 }

[random]
draws = 1
seed = 1
"Sonar.sigma_range" = { uniform = [0.3, 0.8] }

[seeds]
variables = ["Sonar.seed"]
values = [1]
"""


@pytest.fixture(scope="module")
def paper(build_dir) -> dict[str, bytes]:
    folder = build_dir / "paper"
    return {name: (folder / name).read_bytes()
            for name in ("SystemStructure.ssd", "initial_conditions.ssv")}


class Cases:
    """Fresh folders for the examples of one test: the paper system with one file replaced."""

    def __init__(self, build_dir: Path, root: Path):
        self.build_dir, self.root, self.n = build_dir, root, 0

    def system(self, name: str, content: bytes) -> Path:
        self.n += 1
        case = self.root / f"case{self.n}"
        folder = case / "system"
        linked_copy(self.build_dir / "paper", folder)
        (folder / name).unlink()
        (folder / name).write_bytes(content)
        return folder

    def campaign(self, content: bytes) -> Path:
        folder = self.system("SystemStructure.ssd",
                             (self.build_dir / "paper" / "SystemStructure.ssd").read_bytes())
        path = folder.parent / "c.toml"
        path.write_bytes(content)
        return path


@pytest.fixture
def cases(build_dir, tmp_path):
    return Cases(build_dir, tmp_path)


def assert_clean(proc: subprocess.CompletedProcess) -> None:
    """Exit 0 (its lines on stderr all auvtrack's: warnings, failed runs of a sweep), or 1/2
    with exactly one error line (warnings aside); never a traceback."""
    assert proc.returncode in (0, 1, 2), (proc.returncode, proc.stderr[-3000:])
    lines = [ln for ln in proc.stderr.splitlines() if not ln.startswith("auvtrack: warning: ")]
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr[-3000:]
    if proc.returncode == 0:
        assert all(ln.startswith("auvtrack: ") for ln in lines), proc.stderr[-3000:]
    else:
        assert len(lines) == 1 and lines[0].startswith("auvtrack: error: "), proc.stderr[-3000:]


def cli(*args, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, TMPDIR=str(cwd))
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=TIMEOUT_S, env=env)


# --- in this process: the loaders ----------------------------------------------------------

@pytest.mark.parametrize("name", ["SystemStructure.ssd", "initial_conditions.ssv"])
def test_a_fuzzed_system_loads_or_is_one_error(paper, cases, name):
    @budget(100)
    @given(mutated_xml(paper[name]))
    def check(content):
        try:
            describe_ssp(cases.system(name, content))
        except MasterError as e:
            assert "\n" not in str(e) and str(e)
    check()


def test_a_fuzzed_campaign_loads_or_is_one_error(cases):
    @budget(200)
    @given(mutated_toml(CAMPAIGN.encode()))
    def check(content):
        try:
            campaign = load_campaign(cases.campaign(content))
            campaign.runs("0" * 64)
        except CampaignError as e:
            assert "\n" not in str(e) and str(e)
    check()


# --- in a process of its own: the command line ---------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("name", ["SystemStructure.ssd", "initial_conditions.ssv"])
def test_a_fuzzed_system_runs_or_is_one_error(paper, cases, name):
    @budget(8)
    @given(mutated_xml(paper[name]))
    def check(content):
        folder = cases.system(name, content)
        assert_clean(cli("run", folder, "--stop-time", "0.2", "--no-progress", "--no-report",
                         "--out", folder.parent / "out", cwd=folder.parent))
    check()


@pytest.mark.slow
def test_a_fuzzed_campaign_sweeps_or_is_one_error(cases, build_dir):
    @budget(4)
    @given(mutated_toml(CAMPAIGN.encode()))
    def check(content):
        path = cases.campaign(content)
        assert_clean(cli("sweep", path, "--workers", "1", "--no-progress", "--no-plots",
                         "--out", path.parent / "out", "--build-dir", build_dir,
                         cwd=path.parent))
    check()
