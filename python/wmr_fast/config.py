"""Options of a simulation, as frozen dataclasses converted once at the boundary."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Criteria", "Law", "Noise"]

_LAWS = ("linear", "scheduled", "nonlinear")


def _nonneg(name: str, x: float) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise TypeError(f"{name}: expected a real number, got {type(x).__name__} {x!r}")
    try:
        x = float(x)
    except OverflowError:  # an int beyond float64
        raise ValueError(f"{name}: must be finite and >= 0, got {x}") from None
    if not (math.isfinite(x) and x >= 0.0):
        raise ValueError(f"{name}: must be finite and >= 0, got {x}")
    return x


@dataclass(frozen=True)
class Law:
    """A named control law (``docs/MODEL.md``, "The control laws").

    Parameters
    ----------
    name
        ``"linear"``: the paper's ``u = u_F + K e`` with the given gains.
        ``"scheduled"``: the book's gains ``k11 = k23 = 2 zeta sqrt(w_r^2 + g v_r^2)``,
        ``k22 = g v_r`` (the given gains are not used).
        ``"nonlinear"``: ``v = v_r cos e3 + k11 e1``, ``w = w_r + g v_r sinc(e3) e2 + k23 e3``
        (only ``k11`` and ``k23`` of the given gains are used).
    zeta, g
        Constants of the scheduled and nonlinear laws (the book's 0.9 and 85).
    """

    name: str = "linear"
    zeta: float = 0.9
    g: float = 85.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"law: expected a str or Law, got {type(self.name).__name__}")
        if self.name not in _LAWS:
            raise ValueError(f"law: unknown law {self.name!r}; expected one of {_LAWS}")
        object.__setattr__(self, "zeta", _nonneg("zeta", self.zeta))
        object.__setattr__(self, "g", _nonneg("g", self.g))

    @classmethod
    def coerce(cls, law: str | Law) -> Law:
        """A :class:`Law` from a law or its name."""
        if isinstance(law, Law):
            return law
        if isinstance(law, str):
            return cls(law)
        raise TypeError(f"law: expected a str or Law, got {type(law).__name__} {law!r}")


@dataclass(frozen=True)
class Criteria:
    """What counts as converged and as diverged.

    Parameters
    ----------
    position_tol
        A sample is within tolerance when ``hypot(e1, e2) <= position_tol`` [m] ...
    heading_tol
        ... and ``|e3| <= heading_tol`` [rad].
    window
        A rollout has converged when every sample of the last ``window`` seconds is within
        tolerance (and it did not diverge).
    divergence_bound
        A rollout has diverged, and is frozen, once its position error exceeds this [m] or its
        state stops being finite (or the squared error or the ISE so far overflows).
    """

    position_tol: float = 0.02
    heading_tol: float = 0.05
    window: float = 1.0
    divergence_bound: float = 10.0

    def __post_init__(self) -> None:
        for name in ("position_tol", "heading_tol", "divergence_bound"):
            x = _nonneg(name, getattr(self, name))
            if x == 0.0:
                raise ValueError(f"{name}: must be > 0, got 0")
            object.__setattr__(self, name, x)
        object.__setattr__(self, "window", _nonneg("window", self.window))


@dataclass(frozen=True)
class Noise:
    """Disturbances of a rollout, all off by default. Random ones are drawn per step from a
    counter-based stream keyed by ``(seed, sample)``, so they are the same in every cell of a map.

    Parameters
    ----------
    pose_std
        Standard deviations of Gaussian noise on the pose the controller measures (x, y, theta).
    slip_std
        Relative wheel slip: each wheel drives at ``(1 + slip_std * n)`` times its speed, ``n``
        standard normal, drawn per wheel and step.
    lag_tau
        Time constant [s] of a first-order wheel response (the paper's low-level PID loop); each
        step a wheel moves ``1 - exp(-Ts / lag_tau)`` of the way to its command. 0: none.
    """

    pose_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    slip_std: float = 0.0
    lag_tau: float = 0.0

    def __post_init__(self) -> None:
        try:
            ps = tuple(self.pose_std)
        except TypeError:
            raise TypeError(
                f"pose_std: expected 3 values (x, y, theta), got {type(self.pose_std).__name__}"
            ) from None
        if len(ps) != 3:
            raise ValueError(f"pose_std: expected 3 values (x, y, theta), got {ps!r}")
        object.__setattr__(
            self, "pose_std", tuple(_nonneg(f"pose_std[{i}]", x) for i, x in enumerate(ps))
        )
        object.__setattr__(self, "slip_std", _nonneg("slip_std", self.slip_std))
        object.__setattr__(self, "lag_tau", _nonneg("lag_tau", self.lag_tau))

    @property
    def is_off(self) -> bool:
        """True when no disturbance is on (the rollouts are then noise-free)."""
        return self.pose_std == (0.0, 0.0, 0.0) and self.slip_std == 0.0 and self.lag_tau == 0.0
