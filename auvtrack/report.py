"""The one-page HTML report of a tracking run: claims table, Figs. 4-9, provenance and
parameters. It references the PNGs beside it by relative path, so the results folder can
be copied anywhere as a whole."""
from __future__ import annotations

import math
from pathlib import Path

import jinja2

from auvtrack import claims, scenario
from auvtrack.errors import ReportError
from auvtrack.plots import PAPER_FIGURES, write_paper_figures
from auvtrack.paths import run_results, write_whole
from auvtrack.provenance import read_run_record

REPORT = "report.html"
_VERDICT = {True: ("PASS", "pass"), False: ("FAIL", "fail"), None: ("n/a", "na")}


def load_tracking_run(results_dir: Path) -> dict:
    """The columns of results_dir/results.csv (or results.parquet); ReportError if it is
    not a tracking run."""
    path = run_results(results_dir)
    columns = claims.load_columns(path)
    missing = [n for n in claims.REQUIRED if n not in columns]
    if missing:
        raise ReportError(f"{path}: not a tracking run (no column {', '.join(missing[:3])}"
                          f"{' ...' if len(missing) > 3 else ''})")
    if len(columns["time"]) == 0:
        raise ReportError(f"{path}: no rows, only the header line")
    return columns


def write_report(results_dir: Path, columns: dict | None = None,
                 summary: claims.Summary | None = None) -> Path:
    """Write the figures and report.html into results_dir; return the report's path."""
    results_dir = Path(results_dir)
    columns = columns if columns is not None else load_tracking_run(results_dir)
    record = read_run_record(results_dir)
    try:
        limits = claims.Limits.from_parameters(record.get("parameters", {}))
    except (TypeError, ValueError) as e:
        raise ReportError(f"{Path(results_dir) / 'run.json'}: a tracking distance that is not "
                          f"a number ({e})") from None
    summary = summary or claims.evaluate(columns, limits)
    write_paper_figures(columns, results_dir, limits)
    html = _render(summary, record)
    return write_whole(results_dir / REPORT,
                       lambda partial: partial.write_text(html, encoding="utf-8"))


def _render(summary: claims.Summary, record: dict) -> str:
    env = jinja2.Environment(loader=jinja2.PackageLoader("auvtrack", "templates"),
                             autoescape=True, undefined=jinja2.StrictUndefined)
    failed = sum(c.passed is False for c in summary.claims)
    verdict = "all claims PASS" if summary.all_passed else f"{failed} claim(s) FAIL"
    rows = [{"claim": c.claim, "measured": c.measured, "verdict": _VERDICT[c.passed][0],
             "css": _VERDICT[c.passed][1]} for c in summary.claims]
    keys = ("ssp", "parameter_set", "algorithm", "start_time", "stop_time", "step_size",
            "steps", "wall_time_s", "created", "command")
    provenance = [(k, " ".join(record[k]) if k == "command" else record[k])
                  for k in keys if record.get(k) is not None]
    seed = record.get("parameters", {}).get("Sonar.seed")
    if seed is not None:
        provenance.insert(1, ("sonar seed", seed))
    provenance += [(f"version: {k}", v) for k, v in record.get("versions", {}).items()]
    after = f"{scenario.SETTLING_TIME:g} s"
    if math.isnan(summary.settled_distance_min):  # the run ends before the settling time
        headline = (f"Distance {summary.distance_min:.2f} .. {summary.distance_max:.2f} m; "
                    f"the run has no rows after {after}, where the settled figures are taken.")
    else:
        headline = (f"Distance {summary.settled_distance_min:.2f} .. "
                    f"{summary.settled_distance_max:.2f} m after {after}, |psi_e| <= "
                    f"{summary.settled_heading_error_max_deg:.3f} deg, estimate RMSE "
                    f"{claims.shown(summary.ukf_rmse, 3)} m against "
                    f"{claims.shown(summary.raw_fix_rmse, 3)} m for the raw sonar fix.")
    return env.get_template("report.html.j2").render(
        verdict=verdict, all_passed=summary.all_passed, headline=headline, claims=rows,
        figures=[{"src": name, "caption": caption}
                 for name, (caption, _) in PAPER_FIGURES.items()],
        provenance=provenance,
        parameters=sorted(record.get("parameters", {}).items()))
