"""``auvtrack.simulate``: the built-in paper scenario (or any SSP system) from Python.

    import auvtrack
    r = auvtrack.simulate(stop_time=600, parameters={"Sonar.sigma_bearing": 0.035},
                          record=["Vehicle.*", "Target.*"])
    r.df                    # the rows as a pandas DataFrame (column "time" first)
    r["Vehicle.x"]          # one column as a numpy array
    r.claims                # the paper's claims: [{"claim", "measured", "passed"}, ...]
    r.figures("figs")       # the paper's Figs. 4-9 as PNG files in figs/

What ``auvtrack run`` does, without files unless asked: with ``out=FOLDER`` the results
(and run.json, summary.json for a tracking run) are written there as by ``auvtrack run
--out FOLDER``; without, the rows are kept in memory only. The claims and figures exist
for a tracking run (the paper scenario's columns recorded: the default ``record``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from auvtrack import claims as _claims
from auvtrack.paths import write_whole


@dataclass
class Result:
    """A finished run: ``columns`` (name -> array), the master's ``run`` report, the
    claims' ``summary`` (None unless a tracking run) and the ``out`` folder (or None)."""

    columns: dict[str, np.ndarray]
    run: object                       # master.SimulationResult
    summary: _claims.Summary | None
    out: Path | None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def time(self) -> np.ndarray:
        return self.columns["time"]

    @property
    def df(self):
        """The rows as a ``pandas.DataFrame``, one column per recorded variable."""
        import pandas as pd
        return pd.DataFrame(self.columns)

    @property
    def claims(self) -> list[dict]:
        """The paper's claims with their verdicts (empty unless a tracking run)."""
        return self.summary.to_dict()["claims"] if self.summary else []

    @property
    def passed(self) -> bool | None:
        """Whether every claim that applies passed (None unless a tracking run)."""
        return self.summary.all_passed if self.summary else None

    def figures(self, folder: str | Path) -> list[Path]:
        """Write the paper's Figs. 4-9 into ``folder`` (created); their paths."""
        if self.summary is None:
            raise ValueError("the paper's figures need a tracking run (the paper scenario "
                             "with its default recording)")
        from auvtrack.plots import write_paper_figures
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        return write_paper_figures(self.columns, folder,
                                   _claims.Limits.from_parameters(self.run.parameters))


def simulate(ssp: str | Path | None = None, *, stop_time: float | None = None,
             step_size: float | None = None, parameters: dict[str, object] | None = None,
             record: Sequence[str] = (), out: str | Path | None = None,
             build_dir: str | Path | None = None, **options) -> Result:
    """Run ``ssp`` (a .ssp, .ssd or SSP folder; default: the built-in paper scenario,
    built into ``build_dir``, by default the per-user cache) and return its ``Result``.

    ``parameters`` maps ``"Component.variable"`` to a value; ``record`` holds globs of
    variables to record (default: every connector); ``stop_time`` and ``step_size``
    default to the SSD's (the paper: 1440 s at 0.1 s). Other keywords go to
    ``master.simulate`` (``algorithm``, ``parameter_sets``, ``events``, ``record_every``,
    ``results_format``, ``parallel``, ...). Errors raise ``master.MasterError`` or
    ``auvtrack.build.BuildError`` with a one-line message.
    """
    from master import arguments, simulate as run_master

    # checked before the scenario is built or anything is written
    ssp = arguments.path(ssp, "ssp", optional=True)
    out = arguments.path(out, "out", optional=True)
    build_dir = arguments.path(build_dir, "build_dir", optional=True)
    parameters = arguments.mapping(parameters, "parameters")
    record = arguments.names(record, "record")
    if ssp is None:
        from auvtrack.build import build
        ssp = build(build_dir)
    texts = {name: str(value) for name, value in parameters.items()}
    from contextlib import nullcontext
    from auvtrack.earlier_run import replacing_earlier_run
    from master.output.outdir import FolderLock

    # the folder held from the run to its records, as `auvtrack run` holds it: another run
    # cannot come between the results and the run.json and summary.json that describe them
    with FolderLock(out) if out is not None else nullcontext():
        with replacing_earlier_run(out) if out is not None else nullcontext():
            result = run_master(ssp, out, stop_time=stop_time, step_size=step_size,
                                parameters=texts, record=record, **options)
        columns = result.data if out is None else _claims.load_columns(result.results_path)
        summary = summarise(columns, result.parameters)
        if out is not None:
            write_records(out, ssp, result, summary, result.algorithm)
    return Result(columns, result, summary, out)


def summarise(columns: dict[str, np.ndarray], parameters: dict) -> _claims.Summary | None:
    """The paper's claims measured on a tracking run (None for any other run), with the
    l_l, l_d, l_m of the run's Controller."""
    if not _claims.is_tracking_run(columns):
        return None
    return _claims.evaluate(columns, _claims.Limits.from_parameters(parameters))


def write_records(out: str | Path, ssp, result, summary: _claims.Summary | None,
                  algorithm: str) -> None:
    """out/run.json (what produced the run) and, for a tracking run, out/summary.json."""
    from auvtrack.provenance import write_run_record
    write_run_record(out, ssp=ssp, result=result, algorithm=algorithm,
                     parameters=result.parameters)
    if summary is not None:
        text = json.dumps(summary.to_dict(), indent=2, allow_nan=False) + "\n"
        write_whole(Path(out) / "summary.json", lambda partial: partial.write_text(text))
