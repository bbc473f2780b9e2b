"""``auvtrack``: build the FMUs and the SSP, run co-simulations, summarise tracking runs.

Each subcommand lives in ``auvtrack/commands/`` (see its ``__init__``). This module imports
nothing else at first, so that ``entry`` installs the signal handlers (``auvtrack.interrupt``)
before the half second of importing the commands: a signal then ends the command cleanly too.
"""
from __future__ import annotations

import os
import sys

from auvtrack import interrupt
from auvtrack.errors import EXIT_ERROR, EXIT_USAGE, BuildError, ReportError, UsageError


def commands() -> tuple:
    """The subcommands' modules, in the order of the help."""
    from auvtrack.commands import build, check, export, plot, report, run, sweep
    return (build, run, report, plot, check, sweep, export)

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


def _parser():
    import argparse

    class Versions(argparse.Action):
        """``--version``: the versions looked up only when asked (``importlib.metadata``
        reads every installed distribution's metadata)."""

        def __init__(self, option_strings, dest, help=None):
            super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                             help=help)

        def __call__(self, parser, namespace, values, option_string=None):
            print(versions())
            parser.exit()

    parser = argparse.ArgumentParser(prog="auvtrack", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action=Versions,
                        help="print the versions of auvtrack, fmpy, pythonfmu, numpy and "
                        "filterpy, and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in commands():
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from master.errors import MasterError
    from master.fmi import exitguard

    exitguard.PROGRAM = "auvtrack"   # its line, should an FMU end the process, is ours
    previous = interrupt.install()
    try:
        args = _parser().parse_args(argv)
        command = {c.NAME: c for c in commands()}[args.command]
        return command.execute(args)
    except UsageError as e:
        print(f"auvtrack: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except (MasterError, BuildError, ReportError) as e:
        print(f"auvtrack: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt as e:  # Ctrl-C, SIGTERM, SIGHUP: e says what was kept
        return interrupted(e)
    finally:
        interrupt.restore(previous)


def interrupted(e: KeyboardInterrupt) -> int:
    """Say what stopped the command (and what ``e`` says was kept); its exit status."""
    print(f"auvtrack: interrupted by {interrupt.describe()}" + (f"; {e}" if str(e) else ""),
          file=sys.stderr)
    return interrupt.exit_status()


def entry() -> None:
    """Console-script entry point: the signal handlers first, ``main``, then a normal exit
    with its status; a signal until the last byte is written (the summary on stdout
    included) ends it as interrupted, one after that changes nothing."""
    interrupt.install()
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:          # e.g. `auvtrack run | head`: the reader went away
        # point stdout at /dev/null, so the interpreter's own flush at exit cannot fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = EXIT_ERROR
    except KeyboardInterrupt as e:   # outside main's own handling: while importing, flushing
        code = interrupted(e)
    interrupt.ignore()
    interrupt.handled()
    sys.exit(code)


if __name__ == "__main__":
    entry()
