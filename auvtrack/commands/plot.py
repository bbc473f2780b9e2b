"""``auvtrack plot``: plot recorded variables of any run against time or each other."""
from __future__ import annotations

from pathlib import Path

from auvtrack.commands.argtypes import path_arg
from auvtrack.errors import EXIT_OK, ReportError, UsageError

NAME = "plot"


def add_parser(sub):
    p = sub.add_parser(NAME, help="plot recorded variables of any run",
                       description="Plot columns of RESULTS_DIR/results.csv (or "
                       "results.parquet) against time, or with --xy the second and later "
                       "against the first.",
                       epilog="example: auvtrack plot results Vehicle.u Vehicle.v; "
                       "auvtrack plot results --xy Vehicle.x Vehicle.y")
    p.add_argument("results_dir", type=path_arg, metavar="RESULTS_DIR")
    p.add_argument("variables", nargs="+", metavar="VAR", help="column names, e.g. Vehicle.x")
    p.add_argument("--xy", action="store_true", help="plot VAR2.. against VAR1")
    p.add_argument("-o", "--output", type=path_arg, metavar="FILE",
                   help="image file to write, its format by its suffix: .png, .pdf, .svg, ... "
                   "(default: RESULTS_DIR/plot_<VARS>.png)")
    return p


def execute(args) -> int:
    from auvtrack.claims import load_columns
    from auvtrack.plots import plot_variables

    from auvtrack.paths import run_results

    path = run_results(args.results_dir)
    if args.xy and len(args.variables) < 2:
        raise UsageError("--xy needs at least two variables")
    columns = load_columns(path)
    if "time" not in columns:
        raise ReportError(f"{path}: no column 'time': not the results of a run")
    if len(columns["time"]) == 0:
        raise ReportError(f"{path}: no rows, only the header line")
    unknown = [v for v in args.variables if v not in columns]
    if unknown:
        raise UsageError(f"{path}: no column {', '.join(repr(u) for u in unknown)} "
                         f"(columns: {', '.join(list(columns)[1:6])}, ...)")
    output = args.output or args.results_dir / f"plot_{'_'.join(args.variables)}.png"
    check_output(output)
    try:
        print(f"plot: {plot_variables(columns, args.variables, output, xy=args.xy)}")
    except OSError as e:
        raise ReportError(f"cannot write {e.filename or output}: {e.strerror or e}") from None
    return EXIT_OK


def check_output(output: Path) -> None:
    """Refuse an output that is a folder or whose suffix names no format matplotlib writes."""
    from matplotlib.backend_bases import FigureCanvasBase

    if output.is_dir():
        raise UsageError(f"-o {output}: is a folder (give a file name, e.g. {output / 'plot.png'})")
    formats = FigureCanvasBase.get_supported_filetypes()
    if output.suffix[1:].lower() not in formats:
        raise UsageError(f"-o {output}: the suffix names no image format (one of "
                         f"{', '.join('.' + f for f in sorted(formats))})")
