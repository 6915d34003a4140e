"""Can the robot drive the reference at all? Per limit, the peak ratio of what the reference's
feedforward needs to what the robot has (SPEC §1, §9.2), computed by the Rust core.

A ratio above 1 means the loop saturates on the reference itself, whatever the gains:
:func:`wmr_fast.simulate` and :func:`wmr_fast.sweep` then warn (:class:`FeasibilityWarning`) when
a ratio exceeds ``1 + WARN_TOLERANCE``.

``WARN_TOLERANCE`` (2 %) is the between-knot overshoot of a path from
``Reference.from_waypoints(..., robot=R)``: as WPILib's generator, it holds the speed, turn-rate
and wheel-speed limits at its knots (at most 5 in and 0.0872 rad apart), and between them the
curvature moves on, so ``R`` sees ratios up to ~1.002 on smooth paths and ~1.012 on the tests'
three-pose path driven backwards (hairpins of a few cm radius go further, and warn). The
ratios themselves, :attr:`Feasibility.feasible` and :attr:`Feasibility.exceeded` are exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from . import _core
from ._keywords import suggest_keywords
from ._warn import warn

__all__ = [
    "INFEASIBLE",
    "WARN_TOLERANCE",
    "Feasibility",
    "FeasibilityWarning",
    "Peak",
    "feasibility",
]

#: Ratios up to ``1 + WARN_TOLERANCE`` are not warned about (a waypoint path's between-knot
#: overshoot; see the module's documentation).
WARN_TOLERANCE = 0.02
#: How the warning's text begins (the CLI, which prints it on stderr, leaves it out of a
#: command's own list of cautions).
INFEASIBLE = "the reference needs more than the robot has"


class FeasibilityWarning(UserWarning):
    """The reference needs more of some limit than the robot has."""


@dataclass(frozen=True)
class Peak:
    """The peak of one need along the reference.

    Attributes
    ----------
    ratio : float
        ``need / limit``; 0 where the robot has no such limit.
    time : float
        Time of the (first) peak [s].
    need, limit : float
        What the reference needs there, and what the robot has.
    """

    ratio: float
    time: float
    need: float
    limit: float


_UNITS = {
    "speed": ("speed |v_r|", "v_max", "m/s"),
    "turn_rate": ("turn rate |w_r|", "w_max", "rad/s"),
    "wheel_speed": ("wheel speed |v_r| + |w_r| L/2", "wheel_speed_max", "m/s"),
    "wheel_acceleration": ("wheel acceleration", "a_max", "m/s^2"),
}


@dataclass(frozen=True)
class Feasibility:
    """What a reference needs of a robot, per limit (see :func:`feasibility`)."""

    speed: Peak
    turn_rate: Peak
    wheel_speed: Peak
    wheel_acceleration: Peak
    #: Why a limit is exceeded, where that is known: a step of the curvature at an interior
    #: waypoint of a WPILib-style spline (see ``Reference.from_waypoints``), else None.
    cause: str | None = None

    @property
    def feasible(self) -> bool:
        """Every ratio is at most 1."""
        return not self.exceeded

    @property
    def exceeded(self) -> list[str]:
        """The names of the limits whose ratio exceeds 1."""
        return [name for name in _UNITS if getattr(self, name).ratio > 1.0]

    def message(self) -> str:
        """One line naming every exceeded limit, its ratio, need and time."""
        parts = []
        for name in self.exceeded:
            p: Peak = getattr(self, name)
            label, limit, unit = _UNITS[name]
            parts.append(
                f"{label} {p.need:.3g} {unit} at t={p.time:.2f} s is {p.ratio:.3g}x "
                f"{limit}={p.limit:.3g}"
            )
        if not parts:
            return "the robot can drive the reference within every limit"
        cause = f" ({self.cause})" if self.cause and "wheel_acceleration" in self.exceeded else ""
        return f"{INFEASIBLE}: " + "; ".join(parts) + cause


def _waypoint_step(reference: _core.Reference, peak: Peak) -> str | None:
    """The cause of a wheel-acceleration peak that sits on an interior waypoint of poses joined
    by WPILib's curvature pass, which steps the curvature, so ``w_r``, there."""
    o = reference.origin
    if not o or o.get("from") != "waypoints" or o.get("continuous_curvature", False):
        return None
    rows = o["waypoints"]
    if len(rows) < 3 or len(rows[0]) != 3 or peak.ratio <= 1.0:
        return None
    k = min(max(round(peak.time / reference.ts), 1), reference.steps)
    x, y, v = reference.x, reference.y, reference.v
    reach = max(abs(v[k]), abs(v[k - 1])) * reference.ts * 1.01 + 1e-9
    for i, (wx, wy, _) in enumerate(rows[1:-1], start=1):
        if math.hypot(x[k] - wx, y[k] - wy) <= reach:
            return (
                f"at waypoint {i} ({wx:g}, {wy:g}), where WPILib's curvature pass steps the "
                "curvature: continuous_curvature=True (TOML: continuous_curvature = true) joins it"
            )
    return None


@suggest_keywords
def feasibility(reference: _core.Reference, robot: _core.Robot | None) -> Feasibility:
    """Per limit, the peak ratio of what ``reference`` needs to what ``robot`` has.

    The needs are the feedforward's: speed ``|v_r|`` against ``v_max``, turn rate ``|w_r|``
    against ``w_max``, the faster wheel ``|v_r| + |w_r| L/2`` against ``wheel_speed_max``, and
    the wheel acceleration ``max(|dv_R|, |dv_L|) / Ts`` between consecutive samples (timed at the
    later one; the start from rest is not counted) against ``a_max``. ``robot=None`` has no
    limits (every ratio 0). Also ``reference.feasibility(robot)``.
    """
    if not isinstance(reference, _core.Reference):
        raise TypeError(f"reference: expected a wmr_fast.Reference, got {type(reference).__name__}")
    if robot is None:
        robot = _core.Robot()
    if not isinstance(robot, _core.Robot):
        raise TypeError(f"robot: expected a wmr_fast.Robot or None, got {type(robot).__name__}")
    return _from_core(reference, _core.feasibility(reference, robot))


def _from_core(reference: _core.Reference, peaks: Any) -> Feasibility:
    """The core's ``(name, ratio, time, need, limit)`` rows as a :class:`Feasibility`, with the
    cause of a wheel-acceleration peak where it is known."""
    found = {name: Peak(*rest) for name, *rest in peaks}
    return Feasibility(**found, cause=_waypoint_step(reference, found["wheel_acceleration"]))


# The last (reference, robot) pair found feasible: both are immutable, so a loop of calls on the
# same reference pays for the check once, also with a new but equal robot per call
# (``robot=Robot.small()`` in the loop; the check reads the whole reference).
_feasible: tuple[object, object] = (None, None)


def infeasibility(reference: _core.Reference, robot: _core.Robot | None) -> str | None:
    """The :class:`FeasibilityWarning`'s one line when some ratio exceeds
    ``1 + WARN_TOLERANCE``, else None (also without a robot)."""
    global _feasible
    last = _feasible
    if robot is None or (last[0] is reference and (last[1] is robot or last[1] == robot)):
        return None
    peaks = _core.feasibility(reference, robot)
    if any(ratio > 1.0 + WARN_TOLERANCE for _, ratio, *_ in peaks):
        return _from_core(reference, peaks).message()
    _feasible = (reference, robot)
    return None


def warn_if_infeasible(reference: _core.Reference, robot: _core.Robot | None) -> str | None:
    """A :class:`FeasibilityWarning` (one line) when some ratio exceeds ``1 + WARN_TOLERANCE``;
    returns its text (None when there is none)."""
    text = infeasibility(reference, robot)
    if text is not None:
        warn(text, FeasibilityWarning)
    return text
