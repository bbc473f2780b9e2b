"""Exit statuses and the user-error type of the command line."""

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_CLAIMS = 0, 1, 2, 3


class UsageError(Exception):
    """A malformed command-line value (exit status 2)."""
