"""``auvtrack sweep``: run a campaign (many runs over parameters and seeds) on Dask."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auvtrack.commands.argtypes import path_arg, positive_int
from auvtrack.errors import EXIT_ERROR, EXIT_OK

NAME = "sweep"

EPILOG = """\
CAMPAIGN is a TOML file (see ssp/campaigns/example.toml and docs/campaigns.md): the SSP
(default: the built paper scenario), stop time and step, a [grid] and/or [random] draws
over parameters, [seeds], and the metrics. Every run is one row of OUT/runs.parquet (or
.csv): index, run_id, status (ok / failed), the parameters, seed, the metrics (distances,
heading error p99, UKF RMSE, energy, PASS/FAIL of each paper claim), wall time, worker and
the failure message. OUT/aggregate.csv has one row per grid point (means, standard
deviations, pass rates); OUT/plots/ the figures.

Running the same command again skips the runs that finished (OUT/runs.jsonl is the
journal, written as each run finishes); Ctrl-C, SIGTERM and SIGHUP keep what finished.
One sweep at a time writes into OUT: a second one is refused. A run whose FMU fails
is recorded as failed with its message; the others go on.

Workers: a dask.distributed LocalCluster with --workers N processes (default: one per
core), or an existing cluster: --scheduler tcp://host:port (start its workers with one
thread each: dask worker tcp://host:port --nthreads 1 --nworkers N, in an environment
where auvtrack is installed). Each worker loads the FMUs once and resets them between runs.

examples:
  auvtrack sweep ssp/campaigns/example.toml
  auvtrack sweep ssp/campaigns/example.toml --workers 2 --out results/example
  auvtrack sweep campaign.toml --scheduler tcp://10.0.0.5:8786
exit status: 0 done (failed runs are rows with status 'failed'), 1 a bad campaign or
system, 2 usage, 128 + the signal when interrupted (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP;
the finished runs are kept)."""


def add_parser(sub):
    p = sub.add_parser(NAME, help="run a campaign of many runs in parallel (Dask)",
                       description="Run every run of a campaign file on Dask workers and "
                       "collect one row of metrics per run.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("campaign", type=path_arg, metavar="CAMPAIGN", help="campaign file (TOML)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, metavar="N",
                       help="worker processes of the local cluster (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", type=path_arg, metavar="DIR",
                   help="output folder (default: ./results/sweep_<campaign name>)")
    p.add_argument("--format", choices=["parquet", "csv"],
                   help="runs table format (default: the campaign's, else parquet)")
    p.add_argument("--retry-failed", action="store_true",
                   help="run the runs that failed in an earlier sweep again")
    p.add_argument("--build-dir", type=path_arg,
                   help="build folder for the paper scenario (default: the per-user cache, "
                   "as `auvtrack build` prints)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="do not write OUT/plots/")
    return p


def execute(args) -> int:
    from auvtrack.sweep import CampaignError, load_campaign, run_campaign
    from master.output.outdir import FolderLock

    try:
        campaign = load_campaign(args.campaign)
        out = args.out or Path("results") / f"sweep_{campaign.name}"
        with FolderLock(out):  # one sweep at a time in a folder (its journal)
            result = run_campaign(campaign, out, workers=args.workers, scheduler=args.scheduler,
                                  build_dir=args.build_dir, progress=not args.no_progress,
                                  retry_failed=args.retry_failed, fmt=args.format,
                                  plots=not args.no_plots)
    except CampaignError as e:
        print(f"auvtrack: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    print(f"{result.ran} runs in {result.wall_time_s:.1f} s"
          + (f" on {result.workers} workers" if result.ran else "")
          + f" ({result.skipped} finished earlier); {result.ok} ok, "
          f"{result.failed} failed -> {result.runs_path}")
    print(f"aggregate: {result.aggregate_path}"
          + (f"; {len(result.plots)} plots in {result.out_dir / 'plots'}" if result.plots else ""))
    if result.failed:
        print(f"auvtrack: {result.failed} run(s) failed; see the 'message' column",
              file=sys.stderr)
    return EXIT_OK
