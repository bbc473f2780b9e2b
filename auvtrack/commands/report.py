"""``auvtrack report``: Figs. 4-9 and report.html for a results folder of a tracking run."""
from __future__ import annotations


from auvtrack.commands.argtypes import path_arg
from auvtrack.errors import EXIT_OK, ReportError

NAME = "report"


def add_parser(sub):
    p = sub.add_parser(NAME, help="write the paper's figures and an HTML report of a run",
                       description="Write Figs. 4-9 (fig4_trajectory.png ... "
                       "fig9_distance.png) and report.html (claims table, figures, "
                       "parameters, provenance) into RESULTS_DIR, which must hold the "
                       "results.csv or results.parquet of a tracking run (and, for provenance, "
                       "its run.json).")
    p.add_argument("results_dir", type=path_arg, metavar="RESULTS_DIR")
    return p


def execute(args) -> int:
    from auvtrack.report import write_report
    try:
        print(f"report: {write_report(args.results_dir)}")
    except OSError as e:  # writing a figure or the page (reading errors are ReportErrors)
        raise ReportError(f"cannot write {e.filename or args.results_dir}: "
                          f"{e.strerror or e}") from None
    return EXIT_OK
