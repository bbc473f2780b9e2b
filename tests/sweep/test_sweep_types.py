"""A campaign's values fitted to the FMI types of the variables they set, before any run:
``{ from, to, num }`` (always Reals) or a list mixing 1 and 1.5 for an Integer variable made
every run fail (``'2.0' is not an Integer``) with exit status 0."""
from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from auvtrack.sweep import CampaignError, load_campaign

ROOT = Path(__file__).resolve().parents[2]


def campaign_file(tmp_path: Path, ssp: Path, body: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(f'[campaign]\nssp = "{ssp}"\nstop_time = 2.0\nformat = "csv"\n'
                    f'metrics = ["max:Sonar.range"]\n{body}\n')
    return path


def sweep(campaign: Path, out: Path, *args):
    return subprocess.run([sys.executable, "-m", "auvtrack.cli", "sweep", str(campaign),
                           "--out", str(out), "--no-progress", *args],
                          capture_output=True, text=True, cwd=ROOT)


def test_evenly_spaced_whole_numbers_set_an_integer(paper_ssp, tmp_path):
    campaign = campaign_file(tmp_path, paper_ssp, '[grid]\n"Sonar.seed" = { from = 1, to = 3, num = 3 }\n'
                                                  '[parameters]\n"Sonar.sigma_bearing" = 0.02')
    proc = sweep(campaign, tmp_path / "out", "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    assert "3 ok, 0 failed" in proc.stdout, proc.stdout + proc.stderr
    rows = list(csv.DictReader(open(tmp_path / "out" / "runs.csv")))
    assert [(r["status"], r["Sonar.seed"]) for r in rows] == [("ok", "1"), ("ok", "2"), ("ok", "3")]


@pytest.mark.parametrize("body, message", [
    # fitted, then checked with the runs' values (the message of runner.check_names)
    ('[grid]\n"Sonar.seed" = [1, 2.5]', r"parameter 'Sonar.seed' = 2.5: '2.5' is not an Integer"),
    ('[random]\ndraws = 3\n"Sonar.seed" = { choice = [1, 2.5] }',
     r"parameter 'Sonar.seed' = 2.5: '2.5' is not an Integer"),
    # a distribution of Reals for an Integer: named as such, not by one of its draws
    ('[random]\ndraws = 3\n"Sonar.seed" = { uniform = [1, 9] }',
     r"\[random\] 'Sonar.seed': uniform draws Real numbers, the variable is an Integer "
     r"\(use integers = \[low, high\] or choice = \[\.\.\.\]\)$"),
])
def test_a_value_the_variable_cannot_take_is_refused_before_any_run(paper_ssp, tmp_path, body,
                                                                       message):
    import re
    campaign = campaign_file(tmp_path, paper_ssp, body)
    proc = sweep(campaign, tmp_path / "out")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    line = proc.stderr.strip()
    assert line.startswith(f"auvtrack: error: {campaign}: ") and "\n" not in line, line
    assert re.search(message, line), line
    assert not (tmp_path / "out").exists()


def test_fit_types_without_a_system(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[parameters]\n"A.m" = 3.0\n[grid]\n"A.n" = { from = 0, to = 4, num = 3 }\n'
                    '"A.x" = [1, 2]\n"A.e" = [1.5, 2]\n'
                    '[random]\ndraws = 2\n"A.k" = { normal = [1, 4] }\n'
                    '"A.c" = { choice = [1.0, 3.0] }\n')
    c = load_campaign(path)
    assert c.grid["A.n"] == [0.0, 2.0, 4.0]
    types = {"A.m": "Integer", "A.n": "Integer", "A.x": "Real", "A.e": "Enumeration",
             "A.k": "Real", "A.c": "Integer"}
    c.fit_types(types)
    assert c.fixed["A.m"] == 3 and type(c.fixed["A.m"]) is int
    assert c.grid["A.n"] == [0, 2, 4] and all(type(v) is int for v in c.grid["A.n"])
    assert c.grid["A.x"] == [1, 2]       # a Real takes integers as they are
    assert c.grid["A.e"] == [1.5, 2]     # 1.5 stays, for the check to refuse
    assert c.random["A.c"] == ("choice", [1, 3])
    with pytest.raises(CampaignError, match=r"\[random\] 'A.k': normal draws Real numbers, "
                                            r"the variable is a Boolean"):
        c.fit_types({**types, "A.k": "Boolean"})
