"""argparse value types shared by the subcommands."""
import argparse
from pathlib import Path


def path_arg(text: str) -> Path:
    """A path that is not empty text: ``Path("")`` is the working folder, so an unset shell
    variable (``--out "$DIR"``) would write a run, or a build's FMUs, there."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a path, got {text!r}")
    return Path(text)


def positive_int(text: str) -> int:
    """An integer >= 1, or argparse's usage error naming the text."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return n


def positive_number(text: str, what: str = "a number") -> float:
    """A finite number > 0, or argparse's usage error naming ``what`` and the text."""
    try:
        x = float(text)
    except ValueError:
        x = 0.0
    if not (x > 0 and x < float("inf")):
        raise argparse.ArgumentTypeError(f"expected {what} > 0, got {text!r}")
    return x
