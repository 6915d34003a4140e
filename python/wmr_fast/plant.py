"""The real robot against the controller's model (``docs/MODEL.md``, "The real robot"):
actuation delay in whole steps and calibration mismatch of the wheel base and of each wheel's
radius, fixed (:class:`Plant`) or as a Monte-Carlo population for maps (:class:`PlantSpread`).
Both are converted once to the core's ``(P, 4)`` table
``[delay_steps, wheel_base_scale, wheel_scale_right, wheel_scale_left]``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from ._arrays import F64
from ._keywords import suggest_keywords

__all__ = ["Plant", "PlantSpread", "plant_table", "delay_limit"]

#: Largest delay a Plant takes before it sees a reference (any reference has fewer steps).
_DELAY_CAP = 10**9


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _is_real(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_)
    )


def _delay_value(name: str, x: Any) -> int:
    if not _is_int(x):
        if _is_real(x):
            raise ValueError(f"{name}: must be a whole number of steps (an int), got {x!r}")
        raise TypeError(f"{name}: expected an int number of steps, got {type(x).__name__} {x!r}")
    d = int(x)
    if d < 0:
        raise ValueError(f"{name}: must be >= 0, got {d}")
    if d > _DELAY_CAP:
        raise ValueError(f"{name}: must be < the reference's steps, got {d}")
    return d


def _scale_value(name: str, x: Any) -> float:
    if not _is_real(x):
        raise TypeError(f"{name}: expected a real number, got {type(x).__name__} {x!r}")
    try:
        f = float(x)
    except OverflowError:
        digits = len(str(abs(int(x))))
        raise ValueError(f"{name}: must be finite and > 0, got an int of {digits} digits") from None
    if not (math.isfinite(f) and f > 0.0):
        raise ValueError(f"{name}: must be finite and > 0, got {f}")
    return f


def _array(name: str, x: Any) -> npt.NDArray[Any]:
    try:
        a = np.asarray(x)
    except (ValueError, TypeError):  # ragged
        raise ValueError(f"{name}: expected a number or an array of numbers, got {x!r}") from None
    if a.dtype.kind not in "iuf" or a.dtype == np.bool_:
        raise TypeError(f"{name}: expected numbers, got an array of {a.dtype}")
    return a


def _delays(x: Any) -> npt.NDArray[np.int64] | int:
    if not isinstance(x, (list, tuple, np.ndarray)):
        return _delay_value("delay_steps", x)
    a = _array("delay_steps", x)
    if a.ndim == 0:
        return _delay_value("delay_steps", a[()])
    if a.ndim != 1:
        raise ValueError(f"delay_steps: expected an int or one per rollout (B,), got {a.shape}")
    if a.size == 0:
        raise ValueError("delay_steps: the batch is empty")
    if a.dtype.kind == "f":
        bad = ~np.isfinite(a) | (a != np.round(a))
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(
                f"delay_steps: must be whole numbers of steps, got {a[i]!r} at index {i}"
            )
        raise ValueError(
            "delay_steps: must be whole numbers of steps, as an integer array (got float64)"
        )
    if (a < 0).any():
        i = int(np.argmax(a < 0))
        raise ValueError(f"delay_steps: must be >= 0, got {int(a[i])} at index {i}")
    if (a > _DELAY_CAP).any():
        i = int(np.argmax(a > _DELAY_CAP))
        raise ValueError(f"delay_steps: must be < the reference's steps, got {a[i]} at index {i}")
    out = a.astype(np.int64)
    out.setflags(write=False)
    return out


def _scales(name: str, x: Any, width: int) -> Any:
    """A scalar (or a pair for ``width`` 2) or one per rollout, finite and > 0."""
    single = () if width == 1 else (width,)
    if not isinstance(x, (list, tuple, np.ndarray)):
        f = _scale_value(name, x)
        return f if width == 1 else (f,) * width
    a = _array(name, x)
    if a.ndim == 0:
        f = _scale_value(name, a[()])
        return f if width == 1 else (f,) * width
    a = a.astype(np.float64)
    per = (a.ndim == 1 and width == 1) or (a.ndim == 2 and a.shape[1] == width)
    if a.shape != single and not per:
        want = "a number or (B,)" if width == 1 else "a number, (right, left) or (B, 2)"
        raise ValueError(f"{name}: expected {want}, got shape {a.shape}")
    bad = ~(np.isfinite(a) & (a > 0))
    if bad.any():
        i = np.unravel_index(int(np.argmax(bad)), a.shape)
        raise ValueError(
            f"{name}: must be finite and > 0, got {a[i]} at index {tuple(int(j) for j in i)}"
        )
    if a.shape == single:
        return tuple(float(v) for v in a)
    if a.shape[0] == 0:
        raise ValueError(f"{name}: the batch is empty")
    a.setflags(write=False)
    return a


@suggest_keywords
@dataclass(frozen=True, eq=False)
class Plant:
    """The robot as it really is, against the controller's model (all ideal by default;
    ``docs/MODEL.md``, "The real robot").

    Parameters
    ----------
    delay_steps
        Actuation delay ``d`` in whole control steps: the robot receives the wheel commands
        computed ``d`` steps earlier (the first ``d`` steps it receives the rest command
        ``(0, 0)``). An int, or one per rollout ``(B,)`` ints; ``0 <= d < N``.
    wheel_base_scale
        ``s_B``: the real wheel base is ``s_B * L`` (the controller computes with ``L``), so the
        body turns at ``w = (v_R' - v_L') / (s_B L)``. A number or ``(B,)``; finite, > 0.
    wheel_scale
        ``(s_R, s_L)``: each wheel's ground speed is its commanded speed times its scale (a wheel
        radius off by that ratio). A number (both wheels), a pair, or ``(B, 2)``; finite, > 0.

    The fields keep what was given (checked; arrays read-only). :attr:`table` is the core's
    ``(P, 4)`` float64 array, ``P`` 1 or the batch.
    """

    delay_steps: Any = 0
    wheel_base_scale: Any = 1.0
    wheel_scale: Any = (1.0, 1.0)
    table: F64 = field(init=False, repr=False)

    def __post_init__(self) -> None:
        d = _delays(self.delay_steps)
        sb = _scales("wheel_base_scale", self.wheel_base_scale, 1)
        sw = _scales("wheel_scale", self.wheel_scale, 2)
        sizes = {
            name: np.shape(v)[0]
            for name, v in (("delay_steps", d), ("wheel_base_scale", sb), ("wheel_scale", sw))
            if isinstance(v, np.ndarray)
        }
        if len(set(sizes.values())) > 1:
            got = ", ".join(f"{n} {s}" for n, s in sizes.items())
            raise ValueError(f"wheel_scale: the per-rollout batches differ ({got})")
        p = max(sizes.values(), default=1)
        table = np.empty((p, 4))
        table[:, 0] = d
        table[:, 1] = sb
        table[:, 2:] = sw
        table.setflags(write=False)
        object.__setattr__(self, "delay_steps", d)
        object.__setattr__(self, "wheel_base_scale", sb)
        object.__setattr__(self, "wheel_scale", sw)
        object.__setattr__(self, "table", table)

    @classmethod
    def from_table(cls, table: Any) -> Plant:
        """A Plant from a ``(P, 4)`` table (``[delay_steps, wheel_base_scale, s_R, s_L]``)."""
        t = np.asarray(table, dtype=np.float64)
        if t.ndim != 2 or t.shape[1] != 4:
            raise ValueError(f"plant: expected a (P, 4) table, got shape {t.shape}")
        d = t[:, 0]
        if not (np.isfinite(d).all() and (d == np.round(d)).all()):
            raise ValueError("delay_steps: must be whole numbers of steps")
        return cls(d.astype(np.int64), t[:, 1].copy(), t[:, 2:].copy())

    @property
    def is_ideal(self) -> bool:
        """No delay and no mismatch: the robot is the controller's model."""
        t = self.table
        return bool((t[:, 0] == 0).all() and (t[:, 1:] == 1.0).all())

    @property
    def max_delay(self) -> int:
        """The largest delay of any rollout."""
        return int(self.table[:, 0].max())

    def __len__(self) -> int:
        return int(self.table.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Plant):
            return NotImplemented
        return bool(np.array_equal(self.table, other.table))

    def __hash__(self) -> int:
        return hash(self.table.tobytes())


def _pair(name: str, x: Any, value: Any) -> tuple[Any, Any]:
    if isinstance(x, (str, bytes)) or not hasattr(x, "__len__"):
        raise TypeError(f"{name}: expected a (lo, hi) pair, got {type(x).__name__} {x!r}")
    if len(x) != 2:
        raise ValueError(f"{name}: expected a (lo, hi) pair, got {x!r}")
    lo, hi = value(name, x[0]), value(name, x[1])
    if lo > hi:
        raise ValueError(f"{name}: the spread is reversed (lo {lo} > hi {hi})")
    return lo, hi


@suggest_keywords
@dataclass(frozen=True)
class PlantSpread:
    """A population of robots for a map: each scenario draws its own :class:`Plant` from
    ``(seed, sample)`` (``_core.plant_scenarios``), the same in every cell.

    Parameters
    ----------
    delay_steps
        ``(lo, hi)`` ints: the delay is uniform over ``lo..hi`` inclusive.
    wheel_base_scale
        ``(lo, hi)``: ``s_B`` uniform in ``[lo, hi]``.
    wheel_scale
        ``(lo, hi)``: ``s_R`` and ``s_L`` each uniform in ``[lo, hi]``, independently.
    """

    delay_steps: tuple[int, int] = (0, 0)
    wheel_base_scale: tuple[float, float] = (1.0, 1.0)
    wheel_scale: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "delay_steps", _pair("delay_steps", self.delay_steps, _delay_value)
        )
        for name in ("wheel_base_scale", "wheel_scale"):
            object.__setattr__(self, name, _pair(name, getattr(self, name), _scale_value))

    def draw(self, seed: int, samples: int) -> F64:
        """The ``(samples, 4)`` table of scenarios ``0 .. samples-1`` drawn from ``seed``."""
        return np.ascontiguousarray(
            _core.plant_scenarios(
                delay_steps=self.delay_steps,
                wheel_base_scale=self.wheel_base_scale,
                wheel_scale=self.wheel_scale,
                seed=seed,
                samples=samples,
            ),
            dtype=np.float64,
        )


def delay_limit(table: F64, reference: _core.Reference) -> None:
    """A ValueError naming ``delay_steps`` when a delay is not below the reference's steps (and
    a :class:`~wmr_fast.UnitWarning` when it lasts over half a second or a scale looks like a
    percentage)."""
    d = int(table[:, 0].max())
    if d >= reference.steps:
        raise ValueError(
            f"delay_steps: must be < {reference.steps} (the reference's steps), got {d}"
        )
    from ._units import check_delay, check_scales

    check_delay(d, reference.ts)
    check_scales(table)


def plant_table(plant: object, reference: _core.Reference, batch: int) -> F64 | None:
    """The core's ``(P, 4)`` table of ``plant`` for a batch of ``batch`` rollouts (``P`` 1 or
    ``batch``), or None for no plant; checked against the reference's steps."""
    if plant is None:
        return None
    if isinstance(plant, PlantSpread):
        raise TypeError("plant: a PlantSpread is for maps (sweep(plant_spread=...)); give a Plant")
    if not isinstance(plant, Plant):
        raise TypeError(f"plant: expected a wmr_fast.Plant or None, got {type(plant).__name__}")
    t = plant.table
    if t.shape[0] not in (1, batch):
        raise ValueError(
            f"plant: {t.shape[0]} values per rollout do not match the batch of {batch}"
        )
    delay_limit(t, reference)
    return t
