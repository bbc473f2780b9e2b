"""The results of a campaign in its output folder.

* ``runs.jsonl``: the journal, one JSON line per finished run, appended (one write, then
  synced) as each run finishes: what a rerun reads to skip finished runs, and what
  survives a Ctrl-C, SIGTERM or a crash of the client (a line that a crash cut short is
  skipped, and the next line starts on a line of its own);
* ``runs.parquet`` (or ``runs.csv``): one row per run of the campaign, in campaign order,
  rewritten (atomically) from the journal whenever a sweep ends, also when interrupted;
* ``aggregate.csv``: per grid point, the number of runs, failures, mean and standard
  deviation of every numeric metric, and the pass rate of every claim.
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

JOURNAL = "runs.jsonl"
AGGREGATE = "aggregate.csv"
FINISHED = ("ok", "failed")


class RunStore:
    def __init__(self, out_dir: Path, campaign, specs, metric_columns: list[str]):
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.campaign, self.specs = campaign, specs
        self.metric_columns = metric_columns
        self.journal = self.out / JOURNAL
        self.rows: dict[str, dict] = {}
        self._torn = False  # the journal's last line was cut short
        self.reload()

    def reload(self) -> None:
        """The finished runs as the journal holds them (after an interruption, a line may
        be there whose row ``add`` did not keep yet)."""
        self.rows.clear()
        if not self.journal.is_file():
            return
        with open(self.journal, encoding="utf-8") as f:
            text = f.read()
        self._torn = bool(text) and not text.endswith("\n")
        for line in text.split("\n"):
            try:
                row = json.loads(line)
            except ValueError:  # a line cut short by a crash
                continue
            if isinstance(row, dict) and "run_id" in row:
                self.rows[row["run_id"]] = row  # a later line wins (a retried run)

    def finished(self, retry_failed: bool = False) -> set[str]:
        ids = {s.run_id for s in self.specs}
        return {i for i, r in self.rows.items() if i in ids
                and (r.get("status") == "ok" or (r.get("status") == "failed" and not retry_failed))}

    def add(self, row: dict) -> None:
        """Append a finished run to the journal (synced before returning): one write, so
        an interruption (a signal handled between two Python operations) writes the whole
        line or none of it."""
        line = ("\n" if self._torn else "") + json.dumps(row, allow_nan=True) + "\n"
        fd = os.open(self.journal, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            self._torn = True  # until the line is written whole
            data = line.encode("utf-8")
            if os.write(fd, data) == len(data):
                self._torn = False
            os.fsync(fd)
        finally:
            os.close(fd)
        self.rows[row["run_id"]] = row

    # --- tables -----------------------------------------------------------------------

    def table_rows(self) -> list[dict]:
        """One row per finished run of the campaign, in campaign order, every column."""
        rows = []
        names = self.campaign.parameter_names
        for spec in self.specs:
            r = self.rows.get(spec.run_id)
            if r is None or r.get("status") not in FINISHED:
                continue
            row = {"index": spec.index, "run_id": spec.run_id, "status": r["status"]}
            for n in names:
                if n not in self.campaign.seed_variables:
                    row[n] = spec.parameters[n]
            row["seed"] = spec.seed
            for m in self.metric_columns:
                row[m] = r.get(m)
            row["wall_time_s"] = r.get("wall_time_s")
            row["worker"] = r.get("worker", "")
            row["message"] = r.get("message", "")
            rows.append(row)
        return rows

    def write_runs(self, fmt: str) -> Path:
        rows = self.table_rows()
        path = self.out / f"runs.{fmt}"
        tmp = path.with_name(f".{path.name}.tmp")
        columns = self._columns()
        if fmt == "csv":
            with open(tmp, "w", newline="", encoding="utf-8") as f:
                w = csv.writer(f, lineterminator="\n")
                w.writerow(columns)
                for r in rows:
                    w.writerow(["" if r.get(c) is None else _cell(r.get(c)) for c in columns])
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            data = {c: [r.get(c) for r in rows] for c in columns}
            table = pa.table({c: pa.array(v, type=_arrow_type(c, v, self)) for c, v in data.items()})
            pq.write_table(table, tmp, compression="zstd")
        os.replace(tmp, path)
        other = self.out / f"runs.{'csv' if fmt == 'parquet' else 'parquet'}"
        other.unlink(missing_ok=True)  # never two tables of different ages side by side
        return path

    def _columns(self) -> list[str]:
        params = [n for n in self.campaign.parameter_names if n not in self.campaign.seed_variables]
        return ["index", "run_id", "status", *params, "seed", *self.metric_columns,
                "wall_time_s", "worker", "message"]

    def aggregate(self) -> list[dict]:
        """Per grid point: runs, ok, failed, mean/std of numeric metrics, claim pass rates."""
        import numpy as np

        groups: dict[tuple, list[dict]] = {}
        grid = list(self.campaign.grid)
        for r in self.table_rows():
            groups.setdefault(tuple(r[g] for g in grid), []).append(r)
        out = []
        for point, rows in groups.items():
            ok = [r for r in rows if r["status"] == "ok"]
            a = dict(zip(grid, point))
            a.update(runs=len(rows), ok=len(ok), failed=len(rows) - len(ok))
            for m in self.metric_columns:
                values = [r[m] for r in ok]
                if m.startswith("claim_"):
                    judged = [v for v in values if v in ("PASS", "FAIL")]
                    a[f"{m}_pass_rate"] = (sum(v == "PASS" for v in judged) / len(judged)
                                           if judged else math.nan)
                elif m == "claims_passed":
                    a["claims_pass_rate"] = (sum(bool(v) for v in values) / len(values)
                                             if values else math.nan)
                elif values and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                    for v in values):
                    x = np.asarray(values, dtype=float)
                    a[f"{m}_mean"] = float(np.nanmean(x)) if np.isfinite(x).any() else math.nan
                    a[f"{m}_std"] = float(np.nanstd(x)) if np.isfinite(x).any() else math.nan
            out.append(a)
        return out

    def write_aggregate(self, rows: list[dict]) -> Path:
        path = self.out / AGGREGATE
        columns: list[str] = []
        for r in rows:
            columns += [c for c in r if c not in columns]
        tmp = path.with_name(f".{path.name}.tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(columns)
            for r in rows:
                w.writerow([_cell(r.get(c, "")) for c in columns])
        os.replace(tmp, path)
        return path


def _cell(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _arrow_type(column: str, values: list, store: RunStore):
    import pyarrow as pa

    if column in ("index", "seed"):
        return pa.int64()
    if column in ("run_id", "status", "worker", "message") or column.startswith("claim_"):
        return pa.string()
    if column == "claims_passed":
        return pa.bool_()
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if present and all(isinstance(v, str) for v in present):
        return pa.string()
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    return pa.float64()
