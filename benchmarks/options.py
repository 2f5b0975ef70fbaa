"""Argument types shared by the benchmarks: bad values end in argparse's exit 2 with a line
naming the option, before anything runs."""

import argparse


def at_least(low: float, kind=int, below: float | None = None):
    """An argparse type: a number of ``kind`` with low <= value (< below, if given)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not value >= low or (below is not None and not value < below):   # NaN too
            top = "" if below is None else f" and below {below}"
            raise argparse.ArgumentTypeError(f"{text}: give at least {low}{top}")
        return value
    return parse
