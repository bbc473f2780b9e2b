"""``auvtrack run``: simulate an SSP system; summarise and plot tracking runs."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from auvtrack.errors import EXIT_CLAIMS, EXIT_OK, UsageError
from auvtrack.provenance import write_run_record

NAME = "run"

EPILOG = """\
Without SSP, the built-in paper scenario is built (if its sources changed) into
--build-dir and run: 0..1440 s at 0.1 s. Results: OUT/results.csv (column 'time', then
'Component.connector'; the first row is the state after initialization, the row at t the
values after the step that ends at t), OUT/run.json (what produced them) and, for
tracking runs, OUT/summary.json, the paper's Figs. 4-9 (OUT/fig4_trajectory.png ...
fig9_distance.png) and OUT/report.html.

examples:
  auvtrack run
  auvtrack run --stop-time 300 --param Sonar.seed=7 --out results/seed7
  auvtrack run build/paper.ssp --param Sonar.sigma_bearing=0.035
exit status: 0 done, 1 error (bad input or a failed FMU), 2 usage, 3 a paper claim failed
with --strict."""


def parse_param(text: str) -> tuple[str, str]:
    """'Comp.var=value' -> ('Comp.var', 'value')."""
    name, sep, value = text.partition("=")
    component, dot, variable = name.partition(".")
    if not sep or not dot or not component or not variable or not value.strip():
        raise UsageError(f"--param '{text}': expected Component.variable=value")
    return name.strip(), value.strip()


def add_parser(sub):
    r = sub.add_parser(NAME, help="run a co-simulation (default: the paper scenario)",
                       description="Run an SSP system with the fixed-step master.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("ssp", nargs="?", type=Path, metavar="SSP",
                   help=".ssp archive, SystemStructure.ssd file, or a folder holding one "
                   "(default: build and run the paper scenario)")
    r.add_argument("--stop-time", type=float, metavar="S",
                   help="stop time [s] (default: the SSD's DefaultExperiment)")
    r.add_argument("--step", type=float, metavar="H",
                   help="macro step [s] (default: the SSD's OSP FixedStepAlgorithm annotation)")
    r.add_argument("--algorithm", choices=["jacobi"], default="jacobi",
                   help="co-simulation algorithm (default: jacobi: every FMU steps on the "
                   "values exchanged at the end of the previous step)")
    r.add_argument("--param", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="set a parameter, after the SSD's parameter bindings (repeatable)")
    r.add_argument("--out", type=Path, default=Path("results"),
                   help="output folder (default: ./results)")
    r.add_argument("--build-dir", type=Path, default=Path("build"),
                   help="build folder for the paper scenario (default: ./build)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-report", action="store_true",
                   help="for a tracking run, do not write Figs. 4-9 and OUT/report.html")
    r.add_argument("--strict", action="store_true",
                   help="exit with status 3 when a paper claim fails")
    return r


def _progress_factory(enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    def factory(total: int):
        return tqdm(total=total, unit="step", desc="simulating", leave=False,
                    mininterval=0.5, disable=None)
    return factory


def execute(args) -> int:
    from auvtrack import claims
    from master import simulate

    parameters = dict(parse_param(p) for p in args.param)
    ssp = args.ssp
    if ssp is None:
        from auvtrack.build import build
        ssp = build(args.build_dir)
    result = simulate(ssp, args.out, stop_time=args.stop_time, step_size=args.step,
                      parameters=parameters, algorithm=args.algorithm,
                      progress=_progress_factory(not args.no_progress))
    speed = (result.stop_time - result.start_time) / max(result.wall_time_s, 1e-9)
    print(f"{result.steps} steps of {result.step_size:g} s in {result.wall_time_s:.2f} s "
          f"({speed:.0f}x real time) -> {result.results_path}")
    write_run_record(args.out, ssp=ssp, result=result, algorithm=args.algorithm,
                     parameters=result.parameters)
    columns = claims.load_columns(result.results_path)
    if not claims.is_tracking_run(columns):
        return EXIT_OK
    summary = claims.evaluate(columns, claims.Limits.from_parameters(result.parameters))
    (Path(args.out) / "summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
    print(claims.format_summary(summary))
    if not args.no_report:
        from auvtrack.report import write_report
        print(f"report: {write_report(args.out, columns, summary)} (and Figs. 4-9 beside it)")
    return EXIT_CLAIMS if args.strict and not summary.all_passed else EXIT_OK
