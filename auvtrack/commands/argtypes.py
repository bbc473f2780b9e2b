"""argparse value types shared by the subcommands."""
import argparse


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
