"""``auvtrack check``: is an FMU a clean FMI 1.0, 2.0 or 3.0 FMU (co-simulation, Model
Exchange), and can it play a role?"""
from __future__ import annotations

import argparse
import json
import sys

from auvtrack.commands.argtypes import path_arg, positive_int, positive_number
from auvtrack.errors import EXIT_ERROR, EXIT_OK
from fmus.contract import ROLES

NAME = "check"

EPILOG = """\
checks: model description, fmpy validation, XSD (of the FMU's FMI version), units (a Real
without a unit is a warning, with --role a failure), then for each interface checked:
simulation, FMU state (when declared), reset, two instances (unless
canBeInstantiatedOnlyOncePerProcess), logging off, exit (the check process unloads the FMU
and exits normally), C host (the FMU in a C program compiled with $CC or cc, empty
environment), self-contained, named "simulation (ME)" and so on
when Model Exchange is checked; FMI 3.0 clocks and scheduled execution: one line, not
checked; and with
--role the role's interface contract (docs/interface.md). Co-simulation runs N steps
(--steps), Model Exchange to the default experiment's stop time. The FMU runs in child
processes. FMI 1.0, 2.0 and 3.0 FMUs; a check the version lacks (FMI 1.0: FMU state) is
skipped. See docs/compliance.md.

examples:
  auvtrack check out/fmus/Vehicle.fmu --role vehicle
  auvtrack check out/fmus/VehicleME.fmu --role vehicle
  auvtrack check their_sonar.fmu --role sonar --json
  auvtrack check both_interfaces.fmu --interface me
Each failure is an error (a rule of the FMU's standard, named: "FMI 2.0 §2.1.8: ...") or a
warning (good practice, a host's expectation: a WARN line); a failed FMU state, reset or
two instances is confirmed by fmpy's classes driven by hand in a fresh process, else it is
a warning ("not confirmed").
exit status: 0 no error (warnings and skipped checks do not count, unless --strict), 1 an
error, or the FMU cannot be read (or lacks the --interface asked for), 2 usage."""


def _seconds(text: str) -> float:
    return positive_number(text, "a number of seconds")


def add_parser(sub):
    c = sub.add_parser(NAME, help="check an FMU (ours or anyone's) for FMI compliance and "
                       "a role's interface", epilog=EPILOG,
                       description="Check one FMI 1.0, 2.0 or 3.0 FMU: co-simulation, Model "
                       "Exchange.", formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("fmu", type=path_arg, metavar="FMU", help="the .fmu file")
    c.add_argument("--role", choices=list(ROLES),
                   help="also check the role's interface contract (names, causalities, types, "
                   "units)")
    c.add_argument("--interface", choices=["cs", "me", "both"],
                   help="the interface(s) to check: cs (co-simulation), me (Model Exchange) "
                   "or both (default: every interface the FMU has)")
    c.add_argument("--json", action="store_true", help="print the report as JSON (each "
                   "check with its severity and rule)")
    c.add_argument("--strict", action="store_true",
                   help="warnings fail too (without it a warning is a WARN line and the exit "
                   "status is 0 unless an error)")
    c.add_argument("--steps", type=positive_int, default=10, metavar="N",
                   help="steps of the co-simulation checks that run the FMU (default: 10)")
    c.add_argument("--timeout", type=_seconds, default=120.0, metavar="S",
                   help="time limit of the check process and of the C host, each "
                   "(default: 120 s)")
    return c


def _terminated(signum, _frame):
    """SIGTERM or SIGHUP: unwind (the child processes are killed and every folder the check
    made is removed on the way), then exit 128 + the signal."""
    raise SystemExit(128 + signum)


def execute(args) -> int:
    import signal

    from auvtrack.check.compliance import CheckError, check_fmu
    for signum in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, _terminated)
    try:
        report = check_fmu(args.fmu, role=args.role, steps=args.steps, timeout=args.timeout,
                           interface=args.interface, strict=args.strict)
    except CheckError as e:
        print(f"auvtrack: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    print(json.dumps(report.to_dict(), indent=2) if args.json else report.format())
    return EXIT_OK if report.passed else EXIT_ERROR
