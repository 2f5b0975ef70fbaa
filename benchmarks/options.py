"""Argument types shared by the benchmarks: bad values end in argparse's exit 2 with a line
naming the option, before anything runs."""

import argparse
import math


def at_least(low: float, kind=int, below: float | None = None):
    """An argparse type: a number of ``kind`` with low <= value (< below, if given)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (math.isfinite(value) and value >= low) or (below is not None
                                                           and not value < below):
            top = "" if below is None else f" and below {below}"
            finite = "" if math.isfinite(value) else "a finite number "
            raise argparse.ArgumentTypeError(f"{text}: give {finite}at least {low}{top}")
        return value
    return parse


def checked(ap: argparse.ArgumentParser, P):
    """P after its own check (as a run makes it), or argparse's exit 2 naming the problem."""
    try:
        P.check()
    except ValueError as err:
        ap.error(str(err))
    return P
