"""Text for people: fractions as percentages, "100%" and "0%" only when they are exact (a cell
that lost one scenario of 1024 never reads as converging in all of them), and the "did you
mean" of an error about a misspelt name."""

from __future__ import annotations

import math
from collections.abc import Iterable

__all__ = ["closest", "did_you_mean", "percent"]


def closest(word: object, candidates: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The candidate closest to a misspelt ``word`` (difflib's ratio at least ``cutoff``), or
    None."""
    import difflib

    close = difflib.get_close_matches(str(word), list(candidates), n=1, cutoff=cutoff)
    return close[0] if close else None


def did_you_mean(word: object, candidates: Iterable[str]) -> str:
    """`` (did you mean X?)`` for the candidate closest to a misspelt ``word``, or ``""``."""
    close = closest(word, candidates)
    return f" (did you mean {close}?)" if close else ""


def percent(fraction: float, decimals: int = 0, width: int = 0) -> str:
    """``fraction`` (0..1) as a percentage with ``decimals`` decimals, or as many more as it takes
    for a fraction short of 1 not to round up to 100 % nor one above 0 down to 0 %.

    Parameters
    ----------
    fraction
        The share, 0 to 1 (NaN prints as ``nan%``).
    decimals
        Decimals shown when they do not round to 0 % or 100 % falsely.
    width
        The number's width (right-aligned, as ``f"{x:{width}.{decimals}f}"``), for tables.
    """
    x = 100.0 * float(fraction)
    if not math.isfinite(x):
        return f"{x:{width}}%"
    for d in range(decimals, decimals + 16):
        s = f"{x:.{d}f}"
        if not (0.0 < x < 100.0) or 0.0 < float(s) < 100.0:
            break
    return f"{s:>{width}}%"
