"""Types of the compiled core ``wmr_fast._core`` (Rust, pyo3)."""

from typing import Any, final

import numpy as np
import numpy.typing as npt

from wmr_fast.feasibility import Feasibility

__all__ = [
    "__version__",
    "InputError",
    "ReferenceStopError",
    "TooLargeError",
    "Reference",
    "Robot",
    "simulate",
    "grid_stats",
    "initial_poses",
    "FLOQUET_STEPS",
    "RANK_TOL",
    "linearize",
    "controllability_matrix",
    "controllability_rank",
    "closed_loop_matrix",
    "frozen_poles",
    "paper_criterion",
    "step_jacobians",
    "sampled_spectral_radius",
    "floquet_multipliers",
    "linear_map",
    "feasibility",
]

__version__: str

class InputError(ValueError):
    """An argument is out of its domain; the message names it."""

class ReferenceStopError(InputError):
    """A reference stops and gives no heading there."""

class TooLargeError(InputError):
    """A request would need more memory than allowed."""

@final
class Reference:
    """A reference trajectory sampled at ``t_k = t_0 + k Ts``, ``k = 0..N`` (SPEC §2).

    Every reference has ``ts`` and float64 arrays ``t, x, y, theta, v, w`` of length ``N + 1``:
    the reference poses and the feedforward ``(v_r, w_r)``. Build one with the static
    constructors; ``direction=-1`` drives the path in reverse (``v_r < 0``, heading flipped).
    """

    @staticmethod
    def figure_eight(
        ts: float = 0.033,
        duration: float = 30.0,
        center: tuple[float, float] = ...,
        amplitude: tuple[float, float] = ...,
        period: float = 30.0,
        direction: int = 1,
    ) -> Reference:
        """The book's figure-eight, with analytic derivatives:
        ``x = cx + ax sin(2 pi t / P)``, ``y = cy + ay sin(4 pi t / P)``."""

    @staticmethod
    def circle(
        ts: float = 0.033,
        duration: float = 20.0,
        center: tuple[float, float] = ...,
        radius: float = 1.0,
        period: float = 20.0,
        direction: int = 1,
    ) -> Reference:
        """A counter-clockwise circle from ``(cx + r, cy)``:
        ``v_r = 2 pi r / P``, ``w_r = 2 pi / P``."""

    @staticmethod
    def line(
        ts: float = 0.033,
        duration: float = 10.0,
        start: tuple[float, float] = ...,
        heading: float = 0.0,
        speed: float = 0.3,
        direction: int = 1,
    ) -> Reference:
        """A straight line from ``start`` along ``heading`` at ``speed >= 0``
        (0: standing still)."""

    @staticmethod
    def from_samples(
        t: npt.ArrayLike,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        theta: npt.ArrayLike | None = None,
        direction: int = 1,
    ) -> Reference:
        """A reference from uniformly spaced samples (at least 3).

        Derivatives follow ``numpy.gradient(., ts, edge_order=2)`` (second-order central inside,
        second-order one-sided at the ends; the second derivative applies the rule twice). With
        ``theta``, the heading is ``theta`` and ``w_r`` its derivative (unwrapped); without it, a
        sample slower than 1e-9 m/s raises :class:`ReferenceStopError`.
        """

    @staticmethod
    def from_arrays(
        t: npt.ArrayLike,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        theta: npt.ArrayLike,
        v: npt.ArrayLike,
        w: npt.ArrayLike,
    ) -> Reference:
        """A reference from explicit poses and feedforward, as a planner gives them."""

    @staticmethod
    def _from_state(
        kind: str,
        params: list[float],
        ts: float,
        direction: float,
        arrays: tuple[Any, Any, Any, Any, Any, Any],
    ) -> Reference: ...
    def __reduce__(self) -> tuple[Any, ...]: ...
    @property
    def ts(self) -> float:
        """Sampling step ``Ts`` [s]."""
    @property
    def steps(self) -> int:
        """Number of control steps ``N`` (there are ``N + 1`` samples)."""
    @property
    def direction(self) -> int:
        """Driving direction: 1 forward, -1 reverse."""
    @property
    def kind(self) -> str:
        """The family: ``"figure_eight"``, ``"circle"``, ``"line"`` or ``"samples"``."""
    @property
    def period(self) -> float | None:
        """The period [s] of a periodic family, else None."""
    @property
    def params(self) -> list[tuple[str, float]]:
        """The parameters of the family (empty for samples)."""
    @property
    def t(self) -> npt.NDArray[np.float64]: ...
    @property
    def x(self) -> npt.NDArray[np.float64]: ...
    @property
    def y(self) -> npt.NDArray[np.float64]: ...
    @property
    def theta(self) -> npt.NDArray[np.float64]: ...
    @property
    def v(self) -> npt.NDArray[np.float64]: ...
    @property
    def w(self) -> npt.NDArray[np.float64]: ...
    def __len__(self) -> int: ...
    def __eq__(self, other: object, /) -> bool: ...
    def feasibility(self, robot: Robot | None) -> Feasibility:
        """``wmr_fast.feasibility(self, robot)``: what this reference needs of ``robot``."""

@final
class Robot:
    """A differential-drive robot's geometry and limits; ``math.inf`` means no limit.

    Parameters
    ----------
    wheel_base
        Distance ``L`` between the wheels [m] (default 0.16).
    v_max, w_max
        Largest tangential [m/s] and angular [rad/s] speed (curvature-preserving saturation).
    a_max
        Largest wheel acceleration [m/s^2], applied per wheel against its previous command.
    wheel_speed_max
        Largest ground speed of either wheel [m/s]: one curvature-preserving scale
        ``sigma = max(1, |v|/v_max, |w|/w_max, (|v| + |w| L/2)/wheel_speed_max)`` for all three.
    """

    def __new__(
        cls,
        wheel_base: float = ...,
        *,
        v_max: float = ...,
        w_max: float = ...,
        a_max: float = ...,
        wheel_speed_max: float = ...,
    ) -> Robot: ...
    @staticmethod
    def from_wheels(
        *, wheel_radius: float, wheel_speed_max: float, wheel_base: float, a_max: float = ...
    ) -> Robot:
        """Limits from the wheels (``wheel_speed_max`` is the motor's ``w_M`` [rad/s]):
        ``v_max = w_M R``, ``w_max = 2 w_M R / L`` and each wheel at most ``w_M R`` [m/s]."""
    @staticmethod
    def small() -> Robot:
        """The default sweep robot: ``L = 0.16 m``, ``R = 0.033 m``, ``w_M = 15 rad/s``
        (``v_max = 0.495 m/s``, ``w_max = 6.19 rad/s``), ``a_max = 1 m/s^2``; the paper's box only
        (``wheel_speed_max = inf``) until the lane kernel applies the wheel limit."""
    @staticmethod
    def _from_tuple(
        state: tuple[float, float, float, float, float] | tuple[float, float, float, float],
    ) -> Robot: ...
    def __reduce__(self) -> tuple[Any, ...]: ...
    @property
    def wheel_base(self) -> float: ...
    @property
    def v_max(self) -> float: ...
    @property
    def w_max(self) -> float: ...
    @property
    def a_max(self) -> float: ...
    @property
    def wheel_speed_max(self) -> float: ...

def simulate(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    initial_poses: npt.NDArray[np.float64],
    *,
    robot: Robot | None = None,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    record: bool = False,
    threads: int | None = None,
    grid: bool = False,
    position_tol: float = 0.02,
    heading_tol: float = 0.05,
    window: float = 1.0,
    divergence_bound: float = 10.0,
    pose_std: tuple[float, float, float] = ...,
    slip_std: float = 0.0,
    lag_tau: float = 0.0,
    seed: int = 0,
    record_limit: int | None = None,
) -> dict[str, npt.NDArray[Any]]:
    """The raw batch kernel behind :func:`wmr_fast.simulate`: gains ``(G, 6)`` and poses
    ``(P, 3)`` as contiguous float64. ``grid=True`` runs every gain row against every pose (rollout
    ``b`` is cell ``b // P``, sample ``b % P``); otherwise G and P broadcast."""

def grid_stats(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    initial_poses: npt.NDArray[np.float64],
    *,
    robot: Robot | None = None,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    threads: int | None = None,
    position_tol: float = 0.02,
    heading_tol: float = 0.05,
    window: float = 1.0,
    divergence_bound: float = 10.0,
    pose_std: tuple[float, float, float] = ...,
    slip_std: float = 0.0,
    lag_tau: float = 0.0,
    seed: int = 0,
) -> dict[str, npt.NDArray[np.float64]]:
    """A map's tile: every gain row of ``(C, 6)`` against every pose of ``(S, 3)`` (sample ``s``
    of each cell starts from pose ``s``), reduced per row to the statistics of
    :data:`wmr_fast.maps.ROLLOUT_VARS` (``(C,)`` each; quantiles as NumPy's ``inverted_cdf``)."""

def initial_poses(
    reference: Reference, spread: tuple[float, float, float], seed: int, samples: int
) -> npt.NDArray[np.float64]:
    """Initial poses ``(samples, 3)`` of a map's scenarios: an error ``d`` uniform in
    ``[-spread, spread]`` in the reference's frame at ``t_0`` (along, across, heading), so
    ``q_0 = q_r(0) - (R(theta_r)^T (d1, d2), d3)``; sample ``s`` is drawn from ChaCha8 keyed by
    ``seed`` on stream ``s``, the same whatever else is drawn."""

# --- linear analysis (wmr_fast.analysis wraps these) ---------------------------------------------

FLOQUET_STEPS: int
RANK_TOL: float

def linearize(
    v_r: npt.NDArray[np.float64], w_r: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``A`` ``(n, 3, 3)`` and ``B`` ``(n, 3, 2)`` for 1-D ``v_r, w_r`` of length n."""

def controllability_matrix(
    v_r: npt.NDArray[np.float64], w_r: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``[B, AB, A^2 B]`` as ``(n, 3, 6)``."""

def controllability_rank(
    v_r: npt.NDArray[np.float64], w_r: npt.NDArray[np.float64], *, tol: float = ...
) -> npt.NDArray[np.int64]:
    """Ranks ``(n,)``: singular values above ``tol * sigma_max`` (default ``6 eps``)."""

def closed_loop_matrix(
    gains: npt.NDArray[np.float64], v_r: npt.NDArray[np.float64], w_r: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``A + B K`` ``(n, 3, 3)`` for gains ``(n, 6)`` and 1-D ``v_r, w_r``."""

def frozen_poles(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
) -> tuple[npt.NDArray[np.complex128], float, int]:
    """Poles ``(N+1, 3)``, the worst real part and the first sample where it occurs."""

def paper_criterion(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
) -> dict[str, Any]:
    """``holds`` and per-sample ``t``, ``bound``, ``ok``, ``frozen_ok``."""

def step_jacobians(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    delay_steps: int = 0,
) -> npt.NDArray[np.float64]:
    """Per-step Jacobians ``(N, 3 + 2d, 3 + 2d)`` of the sampled loop at zero error, the state
    augmented with the FIFO of the last ``d = delay_steps`` command deviations."""

def sampled_spectral_radius(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    delay_steps: int = 0,
) -> float:
    """Spectral radius of the product of the per-step Jacobians."""

def floquet_multipliers(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    steps: int = ...,
) -> npt.NDArray[np.complex128]:
    """Floquet multipliers ``(3,)`` over one period, by decreasing modulus (``steps`` Magnus
    steps per period)."""

def linear_map(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    threads: int | None = None,
    delay_steps: int = 0,
) -> dict[str, npt.NDArray[Any]]:
    """Per gain row of ``(C, 6)``: ``frozen_max_real``, ``sampled_spectral_radius``,
    ``paper_ok`` (bool), ``floquet_radius`` (NaN for a non-periodic reference)."""

def feasibility(reference: Reference, robot: Robot) -> list[tuple[str, float, float, float, float]]:
    """Per limit ``(name, ratio, time, need, limit)``: speed, turn_rate, wheel_speed,
    wheel_acceleration (typed by ``wmr_fast.feasibility``)."""
