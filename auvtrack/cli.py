"""``auvtrack``: build the FMUs and the SSP, run co-simulations, summarise tracking runs.

Each subcommand lives in ``auvtrack/commands/`` (see its ``__init__``)."""
from __future__ import annotations

import argparse
import os
import sys

from auvtrack import interrupt
from auvtrack.commands import build, check, export, plot, report, run, sweep
from auvtrack.errors import EXIT_ERROR, EXIT_USAGE, BuildError, ReportError, UsageError

COMMANDS = (build, run, report, plot, check, sweep, export)

DESCRIPTION = """\
FMI 2.0 co-simulation of an AUV tracking an underwater target (UKF on sonar range/bearing,
pure-pursuit guidance, PID heading and surge control). Five pythonfmu FMUs (Target, Vehicle,
Sonar, Estimator, Controller) are coupled by an SSP 1.0 file and stepped by an fmpy master."""


def versions() -> str:
    """auvtrack's version and those of the packages its FMUs and master run on."""
    from importlib import metadata

    from auvtrack.version import __version__

    def version(package: str) -> str:
        try:
            return metadata.version(package)
        except metadata.PackageNotFoundError:
            return "not installed"
    others = ", ".join(f"{p} {version(p)}" for p in ("fmpy", "pythonfmu", "numpy", "filterpy"))
    return f"auvtrack {__version__} (Python {sys.version.split()[0]}; {others})"


class _Versions(argparse.Action):
    """``--version``: the versions looked up only when asked (``importlib.metadata`` reads
    every installed distribution's metadata)."""

    def __init__(self, option_strings, dest, help=None):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(versions())
        parser.exit()


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auvtrack", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action=_Versions,
                        help="print the versions of auvtrack, fmpy, pythonfmu, numpy and "
                        "filterpy, and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from master.errors import MasterError

    args = _parser().parse_args(argv)
    command = {c.NAME: c for c in COMMANDS}[args.command]
    previous = interrupt.install()
    try:
        return command.execute(args)
    except UsageError as e:
        print(f"auvtrack: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except (MasterError, BuildError, ReportError) as e:
        print(f"auvtrack: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt as e:  # Ctrl-C, SIGTERM, SIGHUP: e says what was kept
        print(f"auvtrack: interrupted by {interrupt.describe()}" + (f"; {e}" if str(e) else ""),
              file=sys.stderr)
        return interrupt.exit_status()
    finally:
        interrupt.restore(previous)


def entry() -> None:
    """Console-script entry point: ``main``, then a normal exit with its status."""
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:          # e.g. `auvtrack run | head`: the reader went away
        # point stdout at /dev/null, so the interpreter's own flush at exit cannot fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = EXIT_ERROR
    sys.exit(code)


if __name__ == "__main__":
    entry()
