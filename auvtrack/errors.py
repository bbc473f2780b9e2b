"""Exit statuses and the error types of the command line (importing this module costs
nothing: the CLI catches these before it knows which command runs)."""

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_CLAIMS = 0, 1, 2, 3


class UsageError(Exception):
    """A malformed command-line value (exit status 2)."""


class BuildError(Exception):
    """The FMU or SSP build failed; the message says why."""


class ReportError(Exception):
    """The folder does not hold a tracking run that can be reported."""
