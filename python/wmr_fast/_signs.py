"""Gains that run but cannot work: the linear law's ``k22`` against the driving direction.

Linearised about the reference, the lateral error and the heading error obey
``e2' = v_r e3`` and ``e3' = -(k21 e1 + k22 e2 + k23 e3)``: with ``w_r = 0`` their characteristic
polynomial is ``s^2 + k23 s + k22 v_r``, stable only for ``k22 v_r > 0``. A constant ``k22 > 0``
(the sweep's default 5) therefore fails on a reference driven in reverse, and any constant
``k22`` fails on one direction of a reference that drives both ways; the scheduled and nonlinear
laws (``k22 = g v_r``) change sign with ``v_r`` themselves.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._units import per_reference
from ._warn import warn

__all__ = ["GainSignWarning", "directed", "driving_sign", "warn_if_wrong_sign"]


class GainSignWarning(UserWarning):
    """A constant ``k22`` whose sign is against the reference's driving direction; the run goes
    on (the map shows what it does)."""


# Each reference's share of moving samples driven in reverse (see _units.per_reference).
_BACK: dict[int, tuple[tuple[Any, ...], Any]] = {}


def _back(reference: Any) -> float | None:
    """The share of the reference's moving samples (``|v_r|`` over 1 % of its top) with
    ``v_r < 0``, or None when it stands still."""

    def share() -> float | None:
        v = np.asarray(reference.v)
        top = float(np.abs(v).max()) if v.size else 0.0
        return float(np.mean(v[np.abs(v) > 0.01 * top] < 0.0)) if top > 0.0 else None

    back: float | None = per_reference(_BACK, reference, share)
    return back


def driving_sign(reference: Any) -> int:
    """+1 for a reference driven forward, -1 in reverse (on at least 90 % of its moving
    samples), 0 for one that drives both ways or stands still: the sign ``k22`` needs."""
    back = _back(reference)
    if back is None or 0.1 < back < 0.9:
        return 0
    return -1 if back >= 0.9 else 1


def directed(k22: float, reference: Any) -> float:
    """A default ``k22`` with the sign ``reference``'s direction needs: negated for a reference
    driven in reverse, as it is otherwise (and for anything that is not a Reference, which its
    caller's checks refuse)."""
    from . import _core

    if isinstance(reference, _core.Reference) and driving_sign(reference) < 0:
        return -k22
    return k22


def _values(k: list[float]) -> str:
    lo, hi = min(k), max(k)
    return f"k22 = {lo:g}" if lo == hi else f"k22 = {lo:g} to {hi:g}"


def warn_if_wrong_sign(reference: Any, k22: Any, law: Any) -> None:
    """Warn (:class:`GainSignWarning`) when the linear law's ``k22`` (any values: one per
    rollout, or a map's) has the sign that destabilises the lateral loop on the reference
    (see the module's documentation)."""
    if getattr(law, "name", law) != "linear":
        return
    a = np.asarray(k22, dtype=float).ravel()
    if a.size > 16:  # many rollouts: each sign's extremes stand for them
        k = [float(f(s)) for s in (a[a > 0], a[a < 0]) if s.size for f in (np.min, np.max)]
    else:  # a few gains as Python floats: no NumPy reduction (tests/test_overhead.py)
        k = a.tolist()
    k = [x for x in k if x != 0.0 and abs(x) < 1e308]  # finite, nonzero
    back = _back(reference) if k else None
    if back is None:
        return
    pos, neg = [x for x in k if x > 0], [x for x in k if x < 0]
    fix = "; the scheduled and nonlinear laws (k22 = g v_r) follow the direction themselves"
    loop = "the lateral loop (s^2 + k23 s + k22 v_r, linearised) needs k22 v_r > 0"
    sign = driving_sign(reference)
    if sign == 0:
        text = (
            f"the reference drives both ways (v_r < 0 on {back:.0%} of its moving samples): a "
            f"constant {_values(k)} has the wrong sign on one of them, as {loop}{fix}"
        )
    elif sign < 0 and pos:
        text = (
            f"{_values(pos)} with the reference driving in reverse (v_r < 0): {loop}, so "
            f"use k22 < 0 there (e.g. k22 = {-max(pos):g}){fix}"
        )
    elif sign > 0 and neg:
        text = (
            f"{_values(neg)} with the reference driving forward (v_r > 0): {loop}, so use "
            f"k22 > 0 there{fix}"
        )
    else:
        return
    warn(text, GainSignWarning)
