"""``auvtrack run``: simulate an SSP system; summarise and plot tracking runs."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auvtrack.commands.argtypes import path_arg, positive_int, positive_number
from auvtrack.engines import DEFAULT_ENGINE, ENGINES
from auvtrack.errors import EXIT_CLAIMS, EXIT_OK, UsageError

NAME = "run"

EPILOG = """\
Without SSP, the built-in paper scenario is built (if its sources changed) into
--build-dir and run: 0..1440 s at 0.1 s. Results: OUT/results.csv (column 'time', then
'Component.connector'; the first row is the state after initialization, the row at t the
values after the step that ends at t), OUT/run.json (what produced them) and, for
tracking runs, OUT/summary.json, the paper's Figs. 4-9 (OUT/fig4_trajectory.png ...
fig9_distance.png) and OUT/report.html.

Parallel FMUs: by default the components the SSD marks (the paper's Estimator) run each
in a worker process of its own, stepping in parallel with the others, under jacobi
without --rollback or --step-multiple and when the machine has a CPU core for each
process; --parallel COMP chooses them, --serial runs all in this process. The results are the same either way (docs/master.md, "Parallel FMUs").

A run that fails after it started recording (an FMU error, a full disk, Ctrl-C, SIGTERM,
SIGHUP) keeps the rows so far as OUT/results.incomplete.csv (.parquet); OUT/results.csv is
only ever a complete run. One run at a time writes into OUT: a second one is refused. A run
into a folder an earlier run wrote replaces its results and removes the rest of what it
wrote (run.json, summary.json, the figures, report.html) once it starts recording.
Events file (--events): TOML, e.g.
  [[event]]
  time = 600.0
  set = { "Target.angular_rate" = 0.0087 }
or CSV with the header time,variable,value. Only tunable parameters and unconnected inputs.

examples:
  auvtrack run
  auvtrack run --stop-time 300 --param Sonar.seed=7 --out results/seed7
  auvtrack run out/paper.ssp --param Sonar.sigma_bearing=0.035
  auvtrack run --algorithm gauss-seidel --record 'Vehicle.*' --record-every 10 --format parquet
  auvtrack run out/paper.ssp --engine libcosim --out results/libcosim
exit status: 0 done, 1 error (bad input or a failed FMU), 2 usage, 3 a paper claim failed
with --strict, 128 + the signal when interrupted (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP).

--engine libcosim runs the SSP unchanged in OSP libcosim (package libcosimpy), in a child
process: the same results layout without the first row (libcosim records nothing before
its first step), times on libcosim's nanosecond clock; it takes --stop-time, --step,
--param, --record-every and --format (docs/interop.md)."""

# options only our master has: (attribute, flag, value meaning "not given")
MASTER_ONLY = (("algorithm", "--algorithm gauss-seidel", "jacobi"),
               ("step_multiple", "--step-multiple", []), ("rollback", "--rollback", False),
               ("parameter_set", "--parameter-set", []), ("events", "--events", None),
               ("record", "--record", []), ("real_time", "--real-time", None),
               ("parallel", "--parallel", None), ("serial", "--serial", False),
               ("solver", "--solver", []), ("fmu_timeout", "--fmu-timeout", None))


def parse_param(text: str) -> tuple[str, str]:
    """'Comp.var=value' -> ('Comp.var', 'value')."""
    name, sep, value = text.partition("=")
    component, dot, variable = name.partition(".")
    if not sep or not dot or not component or not variable or not value.strip():
        raise UsageError(f"--param '{text}': expected Component.variable=value")
    return name.strip(), value.strip()


def parse_multiple(text: str) -> tuple[str, int]:
    """'Comp=N' -> ('Comp', N)."""
    name, sep, value = text.partition("=")
    try:
        n = int(value)
    except ValueError:
        n = 0
    if not sep or not name.strip() or n < 1:
        raise UsageError(f"--step-multiple '{text}': expected Component=N with an integer N >= 1")
    return name.strip(), n


def _factor(text: str) -> float:
    return positive_number(text, "a factor")


def _seconds(text: str) -> float:
    return positive_number(text, "a number of seconds")


def add_parser(sub):
    r = sub.add_parser(NAME, help="run a co-simulation (default: the paper scenario)",
                       description="Run an SSP system with the fixed-step master.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("ssp", nargs="?", type=path_arg, metavar="SSP",
                   help=".ssp archive, SystemStructure.ssd file, or a folder holding one "
                   "(default: build and run the paper scenario)")
    r.add_argument("--stop-time", type=float, metavar="S",
                   help="stop time [s] (default: the SSD's DefaultExperiment)")
    r.add_argument("--step", type=float, metavar="H",
                   help="macro step [s] (default: the SSD's OSP FixedStepAlgorithm annotation)")
    r.add_argument("--engine", choices=ENGINES, default=DEFAULT_ENGINE,
                   help="who runs the SSP (default: master, ours; libcosim: OSP libcosim in "
                   "a child process, see below)")
    r.add_argument("--algorithm", choices=["jacobi", "gauss-seidel"], default="jacobi",
                   help="co-simulation algorithm (default: jacobi: every FMU steps on the "
                   "values exchanged at the end of the previous step; gauss-seidel: the FMUs "
                   "step in data-flow order, each seeing the outputs already produced in "
                   "this step)")
    r.add_argument("--step-multiple", action="append", default=[], metavar="COMP=N",
                   help="step component COMP every N macro steps (repeatable)")
    r.add_argument("--rollback", action="store_true",
                   help="save every FMU's state before each step, so that a discarded step "
                   "is retried in 2, 4, 8 sub-steps (needs FMU state support; costs time "
                   "each step: the paper run 2.61 -> 6.16 s in one process, docs/master.md)")
    r.add_argument("--parallel", action="append", default=None, metavar="COMP",
                   help="run component COMP's FMU in a worker process of its own, stepping "
                   "in parallel with the others; same results (repeatable; default: the "
                   "components the SSD annotates so, e.g. the paper's Estimator, under "
                   "jacobi without --rollback or --step-multiple, when the machine has a CPU "
                   "core for each process)")
    r.add_argument("--solver", action="append", default=[], metavar="COMP=METHOD[:OPTS]",
                   help="how the master integrates Model Exchange component COMP: cvode "
                   "(default) or euler, options rtol=R (default 1e-6) and max-step=S (default "
                   "the step), e.g. Vehicle=cvode:rtol=1e-8; wins over the SSD's Solver "
                   "annotation (repeatable)")
    r.add_argument("--serial", action="store_true",
                   help="run every FMU in this process, one after the other")
    r.add_argument("--fmu-timeout", type=_seconds, metavar="S",
                   help="the longest any one FMI call of an FMU in a worker process (--parallel, "
                   "or the SSD's OwnProcess) may take: a call that takes longer is named, its "
                   "worker killed, the rows so far kept (exit 1); default: no limit. FMUs in "
                   "this process cannot be stopped inside a call (docs/master.md)")
    r.add_argument("--fmu-stop-time", choices=["given", "none"], default="given",
                   help="whether fmi2SetupExperiment receives the stop time (default given, as "
                   "FMI intends); none helps with FMUs that misuse it, e.g. OpenModelica 1.13 "
                   "FMUs that jump to their stop-time state when given one (--engine "
                   "libcosim never passes it)")
    r.add_argument("--parameter-set", action="append", default=[], metavar="NAME",
                   help="apply the SSP's parameter sets named NAME (ssv:ParameterSet name): "
                   "those the SSD's bindings hold, inline or as .ssv files, again to their "
                   "components (e.g. the paper's initial_conditions, bound to the Vehicle), "
                   "and any other .ssv file of that name in the SSP, with Component.variable "
                   "names; after the SSD's bindings and before --param (repeatable)")
    r.add_argument("--param", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="set a parameter, after the SSD's parameter bindings (repeatable)")
    r.add_argument("--events", type=path_arg, metavar="FILE",
                   help="timed changes of tunable parameters or unconnected inputs "
                   "(TOML or CSV, see below)")
    r.add_argument("--record", action="append", default=[], metavar="GLOB",
                   help="record the variables matching GLOB, e.g. 'Vehicle.*' (repeatable; "
                   "default: every SSD connector)")
    r.add_argument("--record-every", type=positive_int, default=1, metavar="N",
                   help="record every N-th step (and the last); default 1")
    r.add_argument("--format", choices=["csv", "parquet"], default="csv",
                   help="results format (default csv; parquet: typed, compressed, for long runs)")
    r.add_argument("--real-time", nargs="?", type=_factor, const=1.0, metavar="FACTOR",
                   help="pace the run to the wall clock, FACTOR times as fast (default 1)")
    r.add_argument("--out", type=path_arg, default=Path("results"),
                   help="output folder (default: ./results)")
    r.add_argument("--build-dir", type=path_arg,
                   help="build folder for the paper scenario (default: the per-user cache, "
                   "as `auvtrack build` prints); a folder built with `auvtrack build "
                   "--tool-coupled` stays tool-coupled")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-report", action="store_true",
                   help="for a tracking run, do not write Figs. 4-9 and OUT/report.html")
    r.add_argument("--strict", action="store_true",
                   help="exit with status 3 when a paper claim fails")
    return r


def _simulate(args, ssp, parameters: dict, multiples: dict):
    """The run by our master (``master.simulate``) as the options say."""
    from master import simulate

    return simulate(ssp, args.out, stop_time=args.stop_time, step_size=args.step,
                    parameters=parameters, parameter_sets=args.parameter_set,
                    algorithm=args.algorithm, step_multiples=multiples, events=args.events,
                    record=args.record, record_every=args.record_every,
                    results_format=args.format, real_time=args.real_time,
                    rollback=args.rollback, parallel=() if args.serial else args.parallel,
                    fmu_stop_time=args.fmu_stop_time, solvers=args.solver,
                    fmu_timeout=args.fmu_timeout,
                    progress=_progress_factory(not args.no_progress),
                    warn=lambda message: print(f"auvtrack: warning: {message}", file=sys.stderr))


def _progress_factory(enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    def factory(total: int):
        return tqdm(total=total, unit="step", desc="simulating", leave=False,
                    mininterval=0.5, disable=None)
    return factory


def execute(args) -> int:
    """The run, holding its output folder (one run at a time: ``master.output.outdir``); a full
    disk or a file-size limit while writing into it is one error line."""
    import errno

    from master import MasterError
    from master.output.outdir import FolderLock

    with FolderLock(args.out):
        try:
            return _execute(args)
        except OSError as e:
            if e.errno not in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
                raise
            raise MasterError(f"cannot write into {args.out}: {e.strerror}"
                              + (f" ({e.filename})" if e.filename else "")) from None


def _execute(args) -> int:
    from auvtrack import interrupt

    parameters = dict(parse_param(p) for p in args.param)
    if args.engine == "libcosim":
        for attr, flag, unset in MASTER_ONLY:
            if getattr(args, attr) != unset:
                raise UsageError(f"--engine libcosim does not support {flag} (only the "
                                 "default engine, master, does)")
    if args.serial and args.parallel:
        raise UsageError("--serial and --parallel exclude each other")
    multiples = dict(parse_multiple(m) for m in args.step_multiple)
    ssp = args.ssp
    if ssp is None:
        from auvtrack.build import build
        ssp = build(args.build_dir)
    from auvtrack.earlier_run import replacing_earlier_run

    with replacing_earlier_run(args.out):
        if args.engine == "libcosim":
            result = _run_libcosim(args, ssp, parameters)
        else:
            from master import scratch

            with interrupt.unstuck("an FMU call in this process", before_exit=scratch.remove_all):
                result = _simulate(args, ssp, parameters, multiples)
    try:
        return _report(args, ssp, result)
    except KeyboardInterrupt:  # after the run: its results are whole, what follows is not
        from master.errors import Interrupted
        raise Interrupted(f"the run was complete, results in {result.results_path}; not all "
                          "of its summary, records, figures and report were written") from None


def _report(args, ssp, result) -> int:
    """What follows a finished run: its summary on stdout, run.json, summary.json, the
    figures and the report."""
    from auvtrack import claims
    from auvtrack.api import summarise, write_records
    from master.output.results import read_results

    if getattr(result, "ended", None):
        print(f"{result.ended}: results up to t={result.end_time!r}")
    end = result.end_time if getattr(result, "end_time", None) is not None else result.stop_time
    speed = (end - result.start_time) / max(result.wall_time_s, 1e-9)
    rate = f"{speed:.0f}" if speed >= 10 else f"{speed:.2g}"  # a slow run is not "0x"
    print(f"{result.steps} steps of {result.step_size:g} s in {result.wall_time_s:.2f} s "
          f"({rate}x real time) -> {result.results_path}")
    columns = read_results(result.results_path)
    summary = summarise(columns, result.parameters)
    write_records(args.out, ssp, result, summary,
                  args.algorithm if args.engine == "master" else result.algorithm)
    if summary is None:
        return EXIT_OK
    print(claims.format_summary(summary))
    if not args.no_report:
        from auvtrack.report import write_report
        print(f"report: {write_report(args.out, columns, summary)} (and Figs. 4-9 beside it)")
    return EXIT_CLAIMS if args.strict and not summary.all_passed else EXIT_OK


def _run_libcosim(args, ssp, parameters: dict):
    from auvtrack.engines.libcosim import simulate_libcosim
    return simulate_libcosim(ssp, args.out, stop_time=args.stop_time, step_size=args.step,
                             parameters=parameters, record_every=args.record_every,
                             results_format=args.format,
                             progress=_progress_factory(not args.no_progress))
