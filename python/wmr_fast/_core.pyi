"""Types of the compiled core ``wmr_fast._core`` (Rust, pyo3)."""

import os
from collections.abc import Sequence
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
    "release_record_memory",
    "record_memory",
    "initial_poses",
    "plant_scenarios",
    "FLOQUET_STEPS",
    "RANK_TOL",
    "linearize",
    "controllability_matrix",
    "controllability_rank",
    "closed_loop_matrix",
    "frozen_poles",
    "paper_criterion",
    "law_gains",
    "step_jacobians",
    "sampled_spectral_radius",
    "floquet_multipliers",
    "linear_map",
    "law_gains",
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
    """A reference trajectory sampled at ``t_k = t_0 + k Ts``, ``k = 0..N``.

    Every reference has ``ts`` and float64 arrays ``t, x, y, theta, v, w`` of length ``N + 1``:
    the reference poses and the feedforward ``(v_r, w_r)``. Build one with the static
    constructors; ``direction=-1`` drives the path in reverse (``v_r < 0``, heading flipped).
    """

    @staticmethod
    def figure_eight(
        ts: float = 0.033,
        duration: float | None = None,
        center: tuple[float, float] = ...,
        amplitude: tuple[float, float] = ...,
        period: float = 30.0,
        direction: int = 1,
    ) -> Reference:
        """The book's figure-eight, with analytic derivatives:
        ``x = cx + ax sin(2 pi t / P)``, ``y = cy + ay sin(4 pi t / P)``; ``duration`` [s]
        one period ``P`` unless given."""

    @staticmethod
    def circle(
        ts: float = 0.033,
        duration: float | None = None,
        center: tuple[float, float] = ...,
        radius: float = 1.0,
        period: float = 20.0,
        direction: int = 1,
    ) -> Reference:
        """A counter-clockwise circle from ``(cx + r, cy)``:
        ``v_r = 2 pi r / P``, ``w_r = 2 pi / P``; ``duration`` [s] one lap ``P`` unless given."""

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
        *,
        ts: float | None = None,
        smooth: float = 0.0,
    ) -> Reference:
        """A reference from samples ``(t, x, y[, theta])`` (at least 3), e.g. a recorded log.

        Parameters
        ----------
        t
            Strictly increasing times [s] (the error names the first repeated or decreasing
            index); the reference starts at 0 (``t - t[0]``, so epoch timestamps work). A step
            above 1 s warns (milliseconds?).
        x, y
            Positions [m].
        theta
            Headings [rad], optional. With it, ``theta_r = theta``, ``w_r`` is its derivative
            (unwrapped), and the driving direction comes from it: where ``theta`` points against
            the motion, ``v_r < 0`` (a cusp passes through a stop with its heading); ``direction``
            is then not used. Without it, ``theta_r`` is the direction of motion, and where the
            log starts or ends at rest (the samples before the first and after the last one at
            2 % of the top speed or more) it holds the heading of the nearest moving sample,
            with ``w_r = 0`` there (``v_r`` keeps its small speed); a stop between moving
            samples (slower than 1e-9 m/s), or a log that never moves, raises
            :class:`ReferenceStopError`.
        direction
            1 forward, -1 reverse, when there is no ``theta``.
        ts
            Resample to ``t_k = k ts``. None: keep the samples, which must then be uniform
            (within 1e-6 of the step, or the timestamps' rounding).
        smooth
            Half-width [s] of the smoothing window (0: none).

        Notes
        -----
        Uniform samples with ``ts=None`` and ``smooth=0`` use ``numpy.gradient(., ts,
        edge_order=2)`` (second-order central inside, one-sided at the ends; the second
        derivative applies it twice). Otherwise every output sample comes from a local cubic
        regression: a cubic in ``t - t_k`` fitted by weighted least squares to the samples within
        ``+-h`` of ``t_k``, tricube weights ``(1 - |dt/h|^3)^3``, ``h = max(smooth, 1.5 x the
        distance to the 6th nearest sample)``; its value, slope and curvature give the pose and
        the derivatives, and ``v_r, theta_r, w_r`` follow SPEC §2.
        """

    @staticmethod
    def from_csv(
        path: str | os.PathLike[str],
        *,
        t: str = "t",
        x: str = "x",
        y: str = "y",
        theta: str | None = None,
        ts: float | None = None,
        smooth: float = 0.2,
        direction: int = 1,
        delimiter: str = ",",
        time_unit: str = "s",
        length_unit: str = "m",
        angle_unit: str = "rad",
        quaternion: Sequence[str] | None = None,
    ) -> Reference:
        """A reference from a CSV log with a header line, read by :meth:`from_samples`.

        Parameters
        ----------
        path
            The file; blank lines and lines starting with ``#`` are skipped.
        t, x, y, theta
            Column names of the time [s], positions [m] and (optional) heading [rad].
        ts
            Output step [s]; None: the log's own step, or, for a jittered log, its median step.
        smooth
            Half-width [s] of the local cubic regression (default 0.2 s; 0: none on a uniform
            log). Measured in ``tests/test_paths.py`` on a 50 Hz odometry log (2 mm position
            and 2 mrad heading noise, +-3 ms jitter, epoch stamps): positions within 3.4 mm,
            ``w_r`` within 0.013 rad/s RMS (0.05 max). Without a heading column ``w_r`` comes
            from second derivatives of the positions: use ``smooth=0.5`` (figure-eight, 50 Hz,
            2 mm: ``w_r`` RMS error 0.09 rad/s). Within ``smooth`` of either end the fit is
            one-sided and its slope several times noisier: on that log ``v_r`` is off by 0.15 m/s
            (median; at most 0.29) in its first and last 15 samples, against 0.036 (at most 0.06)
            elsewhere. A wider window there would halve that, but misses a stop's deceleration.
        direction, delimiter
            As :meth:`from_samples`; the field separator.

        Raises
        ------
        InputError
            A missing column, a malformed or short row, or a non-increasing time, naming the
            file's line.
        """

    @staticmethod
    def from_waypoints(
        waypoints: npt.ArrayLike,
        *,
        ts: float = 0.033,
        v_max: float,
        a_max: float,
        centripetal_max: float = ...,
        robot: Robot | None = None,
        wheel_speed_max: float | None = None,
        start_speed: float = 0.0,
        end_speed: float = 0.0,
        reversed: bool = False,
        continuous_curvature: bool = False,
    ) -> Reference:
        """A time-parameterised path through waypoints, as WPILib's ``TrajectoryGenerator``.

        Parameters
        ----------
        waypoints
            ``(M, 3)`` poses ``(x, y, theta)``: one quintic Hermite segment per pair, tangent
            magnitude 1.2 x the chord, then WPILib's curvature pass at the knots; ``theta`` is
            the robot's heading (with ``reversed=True`` it faces against the motion). ``(M, 2)``
            points: a clamped cubic through them, end headings along the first and last chords.
            At least 2, finite, no two in a row at the same place.
        ts
            Sampling step [s].
        v_max, a_max
            Largest speed [m/s] and along-path acceleration [m/s^2] (``a_max`` may be inf).
        centripetal_max
            Largest centripetal acceleration ``v^2 |kappa|`` [m/s^2] (default: none).
        robot
            Adds the robot's limits: ``|v| <= robot.v_max``, ``|v kappa| <= robot.w_max``, wheel
            speed ``|v| (1 + |kappa| L/2) <= robot.wheel_speed_max`` and wheel acceleration
            ``|a| (1 + |kappa| L/2) + v^2 |dkappa/ds| L/2 <= robot.a_max``. As in WPILib, the
            speed limits hold at the knots (at most 5 in and 0.0872 rad apart); between them the
            curvature moves on and ``feasibility(robot)`` may see ratios a little above 1 (about
            1.002 on smooth paths, 1.012 on the tests' worst, more on hairpins; see
            ``wmr_fast.feasibility.WARN_TOLERANCE``). The wheel acceleration holds between knots
            too, except across an interior waypoint of ``(M, 3)`` poses, where WPILib's curvature
            pass leaves the curvature (so ``w_r``) a step (``continuous_curvature=True`` does
            not).
        wheel_speed_max
            Largest wheel speed [m/s]: ``|v| (1 + |kappa| L/2) <= wheel_speed_max`` (needs
            ``robot`` for ``L``), as WPILib's ``DifferentialDriveKinematicsConstraint``; with
            ``robot.wheel_speed_max`` too, the smaller wins.
        start_speed, end_speed
            Speeds at the ends [m/s], ``>= 0`` and within the limits there.
        reversed
            Drive the path backwards: ``v_r < 0``, ``theta_r`` the robot's heading.
        continuous_curvature
            ``(M, 3)`` poses: join the segments with continuous curvature, not as WPILib does.
            WPILib's pass (Sprunk 2008, §4.1.2) gives the chord-weighted mean of the two cubics'
            second derivatives to the segment before each interior waypoint only, and the
            segments' tangents differ in length, so the curvature, and ``w_r``, steps there: a
            step the wheels must take within one ``Ts`` (``feasibility`` reports it as wheel
            acceleration). With ``True`` the same mean is taken per unit of squared parametric
            speed and given to both sides, so both have the same curvature at the waypoint (with
            equal chords it is WPILib's mean on both sides); the wheel-acceleration limit then
            holds across waypoints too. The price: a segment beside a sharp turn bends to meet
            its curvature (on a 4 m straight into a U-turn of 1.5 m radius, 0.08 m off the
            chord against WPILib's 0.03 m; a waypoint more holds it). The path is then not
            WPILib's: keep ``False`` to test gains on a trajectory your robot code generates.
            ``(M, 2)`` points: no effect (their cubic is C2 already).

        Notes
        -----
        The path is cut into knots by WPILib's bisection rule (``|dx| <= 5 in``, ``|dy| <= 0.05
        in``, ``|dtheta| <= 0.0872 rad``), with arc length by Gauss-Legendre quadrature; a forward
        pass (acceleration) and a backward pass (deceleration) give each knot's speed under the
        limits, with constant acceleration in between. Samples at ``t_k = k ts`` up to the end
        (then held) take the arc length from that profile and the pose, heading and curvature
        from the spline itself: ``w_r = v_r kappa`` exactly, no finite differences.
        """

    @staticmethod
    def from_wpilib_json(path: str | os.PathLike[str], ts: float = 0.033) -> Reference:
        """A WPILib trajectory saved as JSON (PathWeaver's ``*.wpilib.json``, or
        ``TrajectoryUtil.toPathweaverJson``), sampled at ``t_k = k ts`` as WPILib's
        ``Trajectory.sample`` interpolates its states (the last held past its end): ``v_r`` its
        velocity, ``w_r = velocity x curvature``, as :meth:`from_wpilib`. Needs no robotpy."""

    @staticmethod
    def from_wpilib(trajectory: Any, ts: float = 0.033) -> Reference:
        """Samples a robotpy-wpimath ``Trajectory`` at ``t_k = k ts`` (its ``sample``; the last
        state held past its end): ``v_r`` its velocity, ``w_r = velocity x curvature``. Needs
        ``robotpy-wpimath`` (an ImportError naming it otherwise)."""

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
        origin: str | None = None,
    ) -> Reference: ...
    def __reduce__(self) -> tuple[Any, ...]: ...
    @property
    def origin(self) -> dict[str, Any] | None:
        """Where the reference came from, or None: for ``from_waypoints`` the waypoints and every
        limit (``{"from": "waypoints", ...}``), for ``from_csv`` the file and its columns
        (``{"from": "csv", ...}``), for ``from_wpilib`` ``{"from": "wpilib", ...}``. Kept by
        pickles and recorded by ``sweep`` in ``map.nc``; not part of the reference's value."""
    def _with_origin(self, origin: str) -> Reference: ...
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
    def t(self) -> npt.NDArray[np.float64]:
        """Sample times ``t_k`` [s], ``(N + 1,)``."""
    @property
    def x(self) -> npt.NDArray[np.float64]:
        """Reference ``x_r`` [m] at each sample, ``(N + 1,)``."""
    @property
    def y(self) -> npt.NDArray[np.float64]:
        """Reference ``y_r`` [m] at each sample, ``(N + 1,)``."""
    @property
    def theta(self) -> npt.NDArray[np.float64]:
        """Reference heading ``theta_r`` [rad] at each sample, ``(N + 1,)``."""
    @property
    def v(self) -> npt.NDArray[np.float64]:
        """Feedforward speed ``v_r`` [m/s] at each sample, ``(N + 1,)``."""
    @property
    def w(self) -> npt.NDArray[np.float64]:
        """Feedforward turn rate ``w_r`` [rad/s] at each sample, ``(N + 1,)``."""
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
        """The default sweep robot (``Robot.from_wheels`` of a small two-wheeled robot).

        ``L = 0.16 m``, ``R = 0.033 m``, ``w_M = 15 rad/s``: ``v_max = 0.495 m/s``,
        ``w_max = 6.19 rad/s``, each wheel at most ``wheel_speed_max = 0.495 m/s``;
        ``a_max = 1 m/s^2``."""
    @staticmethod
    def _from_tuple(
        state: tuple[float, float, float, float, float] | tuple[float, float, float, float],
    ) -> Robot: ...
    def __reduce__(self) -> tuple[Any, ...]: ...
    @property
    def wheel_base(self) -> float:
        """Distance ``L`` between the wheels [m]."""
    @property
    def v_max(self) -> float:
        """Largest tangential speed [m/s] (``inf``: none)."""
    @property
    def w_max(self) -> float:
        """Largest angular speed [rad/s] (``inf``: none)."""
    @property
    def a_max(self) -> float:
        """Largest wheel acceleration [m/s^2] (``inf``: none)."""
    @property
    def wheel_speed_max(self) -> float:
        """Largest wheel speed [m/s]: the saturation keeps ``|v| + |w| L/2`` within it
        (``inf``: none)."""

def simulate(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    initial_poses: npt.NDArray[np.float64],
    *,
    robot: Robot | None = None,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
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
    plant: npt.NDArray[np.float64] | None = None,
    first_sample: int = 0,
) -> dict[str, npt.NDArray[Any]]:
    """The raw batch kernel behind :func:`wmr_fast.simulate`: gains ``(G, 6)`` and poses
    ``(P, 3)`` as contiguous float64. ``grid=True`` runs every gain row against every pose (rollout
    ``b`` is cell ``b // P``, sample ``b % P``); otherwise G and P broadcast, and rollout ``b`` is
    sample ``first_sample + b``. ``plant``: ``(Q, 4)`` rows ``[delay_steps, wheel_base_scale,
    wheel_scale_right, wheel_scale_left]``, one shared or one per rollout (per pose with
    ``grid=True``)."""

def release_record_memory() -> int:
    """Hands the memory of every record no array uses any more back to the OS; returns its
    bytes."""

def record_memory() -> tuple[int, int]:
    """``(idle bytes, limit)`` of the record memory kept for reuse."""

def grid_stats(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    initial_poses: npt.NDArray[np.float64],
    *,
    robot: Robot | None = None,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
    threads: int | None = None,
    position_tol: float = 0.02,
    heading_tol: float = 0.05,
    window: float = 1.0,
    divergence_bound: float = 10.0,
    pose_std: tuple[float, float, float] = ...,
    slip_std: float = 0.0,
    lag_tau: float = 0.0,
    seed: int = 0,
    plant: npt.NDArray[np.float64] | None = None,
) -> dict[str, npt.NDArray[np.float64]]:
    """A map's tile: every gain row of ``(C, 6)`` against every pose of ``(S, 3)`` (sample ``s``
    of each cell starts from pose ``s`` on plant row ``s``, or the one shared row), reduced per row
    to the statistics of :data:`wmr_fast.maps.ROLLOUT_VARS` (``(C,)`` each): medians as
    ``numpy.median``, 95th percentiles as ``numpy.quantile`` (default linear method), a diverged
    scenario as ``inf`` and ``inf`` where an interpolation reaches one
    (:data:`wmr_fast.maps.STATISTICS`)."""

def initial_poses(
    reference: Reference, spread: tuple[float, float, float], seed: int, samples: int
) -> npt.NDArray[np.float64]:
    """Initial poses ``(samples, 3)`` of a map's scenarios: an error ``d`` uniform in
    ``[-spread, spread]`` in the reference's frame at ``t_0`` (along, across, heading), so
    ``q_0 = q_r(0) - (R(theta_r)^T (d1, d2), d3)``; sample ``s`` is drawn from ChaCha8 keyed by
    ``seed`` on stream ``s``, the same whatever else is drawn."""

def plant_scenarios(
    *,
    delay_steps: tuple[int, int],
    wheel_base_scale: tuple[float, float],
    wheel_scale: tuple[float, float],
    seed: int,
    samples: int,
) -> npt.NDArray[np.float64]:
    """The plants of a map's scenarios, ``(samples, 4)`` rows ``[delay_steps, wheel_base_scale,
    wheel_scale_right, wheel_scale_left]``: per scenario an integer delay uniform in ``lo..hi``
    (inclusive), the wheel-base scale and each wheel's scale uniform in ``[lo, hi]``; scenario
    ``s`` from ``(seed, s)`` alone, on a stream of its own."""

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
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
) -> tuple[npt.NDArray[np.complex128], float, int]:
    """Poles ``(N+1, 3)``, the worst real part and the first sample where it occurs."""

def paper_criterion(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
) -> dict[str, Any]:
    """``holds`` and per-sample ``t``, ``bound``, ``ok``, ``frozen_ok``."""

def law_gains(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
) -> npt.NDArray[np.float64]:
    """The law's gain at zero error ``du/de`` at each step, ``(N, 2, 3)``."""

def step_jacobians(
    reference: Reference,
    gains: npt.NDArray[np.float64],
    *,
    law: str = "linear",
    zeta: float = ...,
    g: float = ...,
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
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
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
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
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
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
    b: float = ...,
    q: tuple[float, float, float] = ...,
    r: tuple[float, float] = ...,
    threads: int | None = None,
    delay_steps: int = 0,
) -> dict[str, npt.NDArray[Any]]:
    """Per gain row of ``(C, 6)``: ``frozen_max_real``, ``sampled_spectral_radius``,
    ``paper_ok`` (bool), ``floquet_radius`` (NaN for a non-periodic reference)."""

def feasibility(reference: Reference, robot: Robot) -> list[tuple[str, float, float, float, float]]:
    """Per limit ``(name, ratio, time, need, limit)``: speed, turn_rate, wheel_speed,
    wheel_acceleration (typed by ``wmr_fast.feasibility``)."""
