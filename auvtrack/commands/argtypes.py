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
