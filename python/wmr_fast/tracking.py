"""Tracking errors of recorded poses, in NumPy (``docs/MODEL.md``, "The tracking error"), for
pictures and files."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._arrays import F64

__all__ = ["tracking_errors"]


def tracking_errors(reference: Any, poses: F64) -> F64:
    """``e = R(theta)(q_r - q)`` for poses ``(B, N+1, 3)`` along ``reference``; ``e3`` wrapped."""
    dx = reference.x - poses[..., 0]
    dy = reference.y - poses[..., 1]
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    d3 = reference.theta - poses[..., 2]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, np.arctan2(np.sin(d3), np.cos(d3))], -1)
