"""Warnings that point at the user's line: the first frame outside this package, however many
of the package's own frames (a keyword-checking wrapper, a check helper, a per-reference cache)
lie between it and the check that warns."""

from __future__ import annotations

import os
import sys
import warnings

__all__ = ["warn"]

_PACKAGE = os.path.dirname(os.path.abspath(__file__)) + os.sep


def warn(message: str, category: type[Warning]) -> None:
    """``warnings.warn(message, category)`` attributed to the nearest caller outside
    ``wmr_fast`` (the CLI's own frames count as the package's: it prints warnings itself)."""
    level, frame = 2, sys._getframe(1)  # stacklevel 2 is the caller of this function
    while frame is not None and frame.f_code.co_filename.startswith(_PACKAGE):
        level, frame = level + 1, frame.f_back  # type: ignore[assignment]
    warnings.warn(message, category, stacklevel=level)
