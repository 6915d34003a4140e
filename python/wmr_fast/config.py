"""Options of a simulation, as frozen dataclasses converted once at the boundary."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from typing import Any

from ._format import did_you_mean
from ._keywords import suggest_keywords

__all__ = ["BOOK_LAWS", "LAW_PARAMETERS", "LTV_Q", "LTV_R", "Criteria", "Law", "Noise"]

_LAWS = ("linear", "scheduled", "nonlinear", "ramsete", "ltv", "lqr")
#: WPILib's LTV defaults: tolerated errors (m, m, rad) and efforts (m/s, rad/s).
LTV_Q = (0.0625, 0.125, 2.0)
LTV_R = (1.0, 2.0)
#: The book's zeta (the scheduled law) and WPILib's RAMSETE zeta.
_ZETA = {"ramsete": 0.7}
_BOOK_ZETA = 0.9
#: The laws that take the book's gains ``K`` (the paper's own, its scheduled gains and the
#: nonlinear law on k11, k23), as against WPILib's peers and the LQR.
BOOK_LAWS = ("linear", "scheduled", "nonlinear")
#: Each law's own constants, by the names a map's axis may give them.
LAW_PARAMETERS = {
    "linear": (),
    "scheduled": ("zeta", "g"),
    "nonlinear": ("g",),
    "ramsete": ("b", "zeta"),
    "ltv": ("q1", "q2", "q3", "r1", "r2"),
    "lqr": ("q1", "q2", "q3", "r1", "r2"),
}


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


@suggest_keywords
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
        ``"ramsete"``: WPILib's ``RamseteController`` (:meth:`ramsete`).
        ``"ltv"``: WPILib's ``LTVUnicycleController``, its gains exact at every sample
        (:meth:`ltv`).
        ``"lqr"``: the time-varying LQR of the sampled loop along the reference (:meth:`lqr`).
    zeta
        Damping of the scheduled law (default the book's 0.9) and of RAMSETE (default 0.7,
        in (0, 1)).
    g
        Constant of the scheduled and nonlinear laws (the book's 85).
    b
        RAMSETE's ``b`` [rad^2/m^2] (> 0; WPILib's default 2).
    q, r
        Bryson's tolerances of the LTV and LQR laws: ``Q = diag(1/q^2)`` with ``q`` the tolerated
        errors ``(x [m], y [m], heading [rad])`` (``inf``: not weighed), ``R = diag(1/r^2)``
        with ``r`` the tolerated efforts ``(v [m/s], w [rad/s])``; WPILib's defaults.
    """

    name: str = "linear"
    zeta: float | None = None
    g: float = 85.0
    b: float = 2.0
    q: tuple[float, float, float] = LTV_Q
    r: tuple[float, float] = LTV_R

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"law: expected a str or Law, got {type(self.name).__name__}")
        if self.name not in _LAWS:
            raise ValueError(
                f"law: unknown law {self.name!r}{did_you_mean(self.name, _LAWS)}; expected one "
                f"of {_LAWS}"
            )
        zeta = _ZETA.get(self.name, _BOOK_ZETA) if self.zeta is None else self.zeta
        object.__setattr__(self, "zeta", _nonneg("zeta", zeta))
        object.__setattr__(self, "g", _nonneg("g", self.g))
        object.__setattr__(self, "b", _nonneg("b", self.b))
        object.__setattr__(self, "q", _tolerances("q", self.q, 3, allow_inf=True))
        object.__setattr__(self, "r", _tolerances("r", self.r, 2, allow_inf=False))
        if self.name == "ramsete":
            if not self.b > 0.0:
                raise ValueError(f"b: must be finite and > 0, got {self.b}")
            if not 0.0 < self.zeta < 1.0:  # type: ignore[operator]
                raise ValueError(f"zeta: must be in (0, 1), got {self.zeta}")

    @classmethod
    @suggest_keywords
    def ramsete(cls, b: float = 2.0, zeta: float = 0.7) -> Law:
        """WPILib's ``RamseteController``: ``k = 2 zeta sqrt(w_r^2 + b v_r^2)``,
        ``v = v_r cos e3 + k e1``, ``w = w_r + k e3 + b v_r sinc(e3) e2`` (defaults WPILib's)."""
        return cls("ramsete", zeta=zeta, b=b)

    @classmethod
    @suggest_keywords
    def ltv(cls, q: tuple[float, float, float] = LTV_Q, r: tuple[float, float] = LTV_R) -> Law:
        """WPILib's ``LTVUnicycleController`` with its gains exact at every sample: the discrete
        LQR of the unicycle linearised at ``v_r`` (``dt = Ts``, Bryson's ``q``, ``r``);
        ``v = v_r + (K e)_1``, ``w = w_r + (K e)_2`` (defaults WPILib's)."""
        return cls("ltv", q=q, r=r)

    @classmethod
    @suggest_keywords
    def lqr(cls, q: tuple[float, float, float] = LTV_Q, r: tuple[float, float] = LTV_R) -> Law:
        """The time-varying LQR of the sampled loop linearised along the reference (cost
        ``sum e'Qe + u_B'R u_B``, Bryson's ``q``, ``r``, terminal weight the last sample's
        algebraic Riccati solution): the linear law with a gain per step."""
        return cls("lqr", q=q, r=r)

    @property
    def uses_gains(self) -> bool:
        """Whether the law reads the given gains (``linear`` all six, ``nonlinear`` k11, k23)."""
        return self.name in ("linear", "nonlinear")

    def params(self) -> dict[str, float]:
        """The law's own constants by the names of :data:`LAW_PARAMETERS`."""
        every = {
            "zeta": self.zeta,
            "g": self.g,
            "b": self.b,
            **{f"q{i + 1}": x for i, x in enumerate(self.q)},
            **{f"r{i + 1}": x for i, x in enumerate(self.r)},
        }
        return {n: float(every[n]) for n in LAW_PARAMETERS[self.name]}  # type: ignore[arg-type]

    def with_param(self, name: str, value: float) -> Law:
        """This law with one constant (a name of :data:`LAW_PARAMETERS`) changed."""
        own = LAW_PARAMETERS[self.name]
        if name not in own:
            raise ValueError(
                f"law: {name!r}{did_you_mean(name, own)} is not a parameter of the "
                f"{self.name!r} law (its parameters: {', '.join(own) or 'none'})"
            )
        if name[0] in "qr":
            i = int(name[1:]) - 1
            if name[0] == "q":
                q = list(self.q)
                q[i] = value
                return replace(self, q=(q[0], q[1], q[2]))
            r = list(self.r)
            r[i] = value
            return replace(self, r=(r[0], r[1]))
        if name == "zeta":
            return replace(self, zeta=value)
        if name == "g":
            return replace(self, g=value)
        return replace(self, b=value)

    def with_params(self, values: dict[str, float]) -> Law:
        """This law with several constants changed (:meth:`with_param` for each)."""
        law = self
        for name, value in values.items():
            law = law.with_param(name, value)
        return law

    def core_kwargs(self) -> dict[str, object]:
        """The keyword arguments of the extension's functions for this law."""
        return {
            "law": self.name,
            "zeta": self.zeta,
            "g": self.g,
            "b": self.b,
            "q": self.q,
            "r": self.r,
        }

    @classmethod
    def coerce(cls, law: str | Law) -> Law:
        """A :class:`Law` from a law or its name."""
        if isinstance(law, Law):
            return law
        if isinstance(law, str):
            return cls(law)
        raise TypeError(f"law: expected a str or Law, got {type(law).__name__} {law!r}")


def _tolerances(name: str, x: object, n: int, *, allow_inf: bool) -> Any:
    """``n`` positive tolerances (``inf`` allowed where ``allow_inf``), as a tuple."""
    if hasattr(x, "tolist") and getattr(x, "ndim", 0) == 1:  # a NumPy vector
        x = x.tolist()
    if not isinstance(x, (tuple, list)) or len(x) != n:
        raise TypeError(f"{name}: expected {n} numbers, got {x!r}")
    out = []
    for i, v in enumerate(x):
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise TypeError(f"{name}{i + 1}: expected a real number, got {type(v).__name__} {v!r}")
        v = float(v)
        if not (v > 0.0 and (allow_inf or math.isfinite(v))):
            what = "> 0" if allow_inf else "finite and > 0"
            raise ValueError(f"{name}{i + 1}: must be {what}, got {v}")
        out.append(v)
    return tuple(out)


@suggest_keywords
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


@suggest_keywords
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
