"""Helpers of the interop tests (``import interop_kit``): runs of the CLI in child processes,
and the row alignment of libcosim's results."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from auvtrack.claims import load_columns
from master.output.describe import describe_ssp

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def auvtrack(*args) -> list[str]:
    return [sys.executable, "-m", "auvtrack.cli", *map(str, args)]


def run_all(*commands) -> list[subprocess.CompletedProcess]:
    """Run the commands side by side; all must succeed."""
    procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              cwd=ROOT) for c in commands]
    done = []
    for c, p in zip(commands, procs):
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, f"{c}: {err[-2000:]}"
        done.append(subprocess.CompletedProcess(c, p.returncode, out, err))
    return done


def input_columns(ssp) -> set[str]:
    return {c.name for c in describe_ssp(ssp).connectors if c.kind == "input"}


def differences(ours_csv, libcosim_csv, inputs: set[str]) -> dict[str, float]:
    """Max |ours - libcosim| per column over every shared row.

    Ours has a row at t_0 (after initialization) that libcosim has not: libcosim's row k-1
    is at t_k. Outputs (and every other non-input) in a row at t_k are the values after the
    step ending at t_k in both; an input in libcosim's row is the value the FMU stepped on
    (set at t_{k-1}), in ours the value after the exchange at t_k: so inputs compare with
    our previous row."""
    ours, theirs = load_columns(ours_csv), load_columns(libcosim_csv)
    assert list(ours) == list(theirs), "same columns, same order"
    n = len(theirs["time"])
    assert len(ours["time"]) == n + 1
    diff = {}
    for name, values in theirs.items():
        mine = ours[name][:n] if name in inputs else ours[name][1:]
        diff[name] = float(np.max(np.abs(mine - values)))
    return diff
