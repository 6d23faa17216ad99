"""argparse value types shared by the command groups: each turns bad text into a one-line error."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def integer_at_least(low: int, why: str = "") -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``low``; ``why`` is added to the error message."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}{why}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"  # argparse names the type in its messages
    return parse


#: counts: sessions, seeds, workers, objects, grasps
positive = integer_at_least(1)
#: counts that may be zero (baseline iterations)
non_negative = integer_at_least(0)
#: ``--seed``: numpy's Generator accepts non-negative seeds only
seed_arg = integer_at_least(0, " (numpy seeds are non-negative)")
