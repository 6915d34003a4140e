"""Linear analysis of the error model (``docs/MODEL.md``), computed by the Rust core.

The linearisation ``e' = A e + B u_B`` and its controllability, the frozen-time poles of the
closed loop ``A_cl = A + B K`` along a reference, the paper's own ``k11`` rule (eqs. 15-17), and
the exact linear verdicts: the spectral radius of the sampled loop's transition over the whole
reference, and the Floquet multipliers of the continuous loop on a periodic reference.

``gains`` is ``K = [[k11, k12, k13], [k21, k22, k23]]`` as ``(2, 3)`` (or its 6 values row-major).
For the ``"scheduled"`` and ``"nonlinear"`` laws every figure uses the law's gain at zero error
``du/de`` at each sample, which depends on ``(v_r, w_r)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from ._arrays import F64, as_f64, check_threads
from ._keywords import suggest_keywords
from .config import Law
from .simulate import _check_reference

__all__ = [
    "FLOQUET_STEPS",
    "RANK_TOL",
    "FrozenPoles",
    "PaperCriterion",
    "closed_loop_matrix",
    "controllability_matrix",
    "controllability_rank",
    "floquet_multipliers",
    "frozen_poles",
    "law_gains",
    "linear_map",
    "linearize",
    "paper_criterion",
    "sampled_spectral_radius",
    "step_jacobians",
]

#: Default relative tolerance of :func:`controllability_rank` (NumPy's ``matrix_rank`` default
#: for a 3x6 matrix, ``6 * eps``).
RANK_TOL: float = _core.RANK_TOL

#: Magnus steps per period of :func:`linear_map`, the default of :func:`floquet_multipliers`.
FLOQUET_STEPS: int = _core.FLOQUET_STEPS

C128 = npt.NDArray[np.complex128]


def _speeds(v_r: Any, w_r: Any) -> tuple[F64, F64, tuple[int, ...]]:
    """``v_r`` and ``w_r`` broadcast together and flattened, with their common shape."""
    v, w = as_f64("v_r", v_r), as_f64("w_r", w_r)
    try:
        shape = np.broadcast_shapes(v.shape, w.shape)
    except ValueError:
        raise ValueError(f"w_r: shape {w.shape} does not broadcast with v_r's {v.shape}") from None
    flat = [np.ascontiguousarray(np.broadcast_to(x, shape).reshape(-1)) for x in (v, w)]
    return flat[0], flat[1], shape


def _gain_row(gains: Any) -> F64:
    k = as_f64("gains", gains)
    if k.shape not in ((2, 3), (6,)):
        raise ValueError(f"gains: expected shape (2, 3) or (6,), got {k.shape}")
    return k.reshape(6)


def _law(law: str | Law) -> dict[str, Any]:
    return Law.coerce(law).core_kwargs()


@suggest_keywords
def linearize(v_r: Any, w_r: Any) -> tuple[F64, F64]:
    """``A`` and ``B`` of the linearised error model (``docs/MODEL.md``, paper eq. 10).

    Parameters
    ----------
    v_r, w_r
        Reference speeds [m/s] and turn rates [rad/s]; any array-likes that broadcast together.

    Returns
    -------
    A : (..., 3, 3) float64
        ``[[0, w_r, 0], [-w_r, 0, v_r], [0, 0, 0]]``.
    B : (..., 3, 2) float64
        ``[[-1, 0], [0, 0], [0, -1]]``.
    """
    v, w, shape = _speeds(v_r, w_r)
    a, b = _core.linearize(v, w)
    return a.reshape(*shape, 3, 3), b.reshape(*shape, 3, 2)


@suggest_keywords
def controllability_matrix(v_r: Any, w_r: Any) -> F64:
    """``[B, AB, A^2 B]`` (paper eq. 11) as ``(..., 3, 6)`` float64."""
    v, w, shape = _speeds(v_r, w_r)
    return _core.controllability_matrix(v, w).reshape(*shape, 3, 6)


@suggest_keywords
def controllability_rank(v_r: Any, w_r: Any, *, tol: float = RANK_TOL) -> npt.NDArray[np.int64]:
    """Rank of :func:`controllability_matrix` by SVD, as ``(...)`` int64.

    Parameters
    ----------
    v_r, w_r
        As in :func:`linearize`.
    tol
        Relative tolerance: a singular value counts when it exceeds ``tol * sigma_max``. The
        default is NumPy's ``matrix_rank`` default. The rank is 3 iff ``(v_r, w_r) != 0``.
    """
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating)):
        raise TypeError(f"tol: expected a real number, got {type(tol).__name__}")
    v, w, shape = _speeds(v_r, w_r)
    return _core.controllability_rank(v, w, tol=float(tol)).reshape(shape)


@suggest_keywords
def closed_loop_matrix(gains: Any, v_r: Any, w_r: Any) -> F64:
    """``A_cl = A + B K`` as ``(..., 3, 3)`` float64.

    ``A_cl = [[-k11, w_r - k12, -k13], [-w_r, 0, v_r], [-k21, -k22, -k23]]``. The paper's eq. 15
    prints the last row as ``+k21 +k22 +k23``, a sign slip (``B``'s second column is
    ``(0, 0, -1)``); this is the correct matrix.

    Parameters
    ----------
    gains
        ``(2, 3)`` or ``(..., 2, 3)``; its batch shape broadcasts with those of ``v_r, w_r``.
    v_r, w_r
        As in :func:`linearize`.
    """
    k = as_f64("gains", gains)
    if k.ndim < 2 or k.shape[-2:] != (2, 3):
        raise ValueError(f"gains: expected shape (2, 3) or (..., 2, 3), got {k.shape}")
    v, w = as_f64("v_r", v_r), as_f64("w_r", w_r)
    try:
        shape = np.broadcast_shapes(k.shape[:-2], v.shape, w.shape)
    except ValueError:
        raise ValueError(
            f"gains: batch shape {k.shape[:-2]} does not broadcast with v_r {v.shape} "
            f"and w_r {w.shape}"
        ) from None
    kk = np.ascontiguousarray(np.broadcast_to(k, (*shape, 2, 3)).reshape(-1, 6))
    vv, ww = (np.ascontiguousarray(np.broadcast_to(x, shape).reshape(-1)) for x in (v, w))
    return _core.closed_loop_matrix(kk, vv, ww).reshape(*shape, 3, 3)


@dataclass(frozen=True)
class FrozenPoles:
    """Frozen-time eigenvalues of ``A_cl(t_k)`` along a reference.

    Attributes
    ----------
    poles : (N+1, 3) complex128
        Per sample, sorted by decreasing real part (then decreasing imaginary part).
    worst_real : float
        The largest real part over all samples (< 0: every frozen pole is stable; this proves
        nothing for the time-varying loop, see :func:`floquet_multipliers`).
    worst_index : int
        The first sample where it occurs; ``worst_time`` is its time [s].
    """

    poles: C128
    worst_real: float
    worst_index: int
    worst_time: float


@suggest_keywords
def frozen_poles(
    gains: Any, reference: _core.Reference, *, law: str | Law = "linear"
) -> FrozenPoles:
    """Eigenvalues of ``A_cl`` frozen at every sample of ``reference``.

    Parameters
    ----------
    gains
        ``K`` as ``(2, 3)``.
    reference
        A :class:`wmr_fast.Reference`.
    law
        ``"linear"``, ``"scheduled"``, ``"nonlinear"`` or a :class:`wmr_fast.Law`.
    """
    ref = _check_reference(reference)
    poles, worst, index = _core.frozen_poles(ref, _gain_row(gains), **_law(law))
    return FrozenPoles(poles, float(worst), int(index), float(ref.t[index]))


@dataclass(frozen=True)
class PaperCriterion:
    """The paper's ``k11`` rule (eqs. 15-17) along a reference, beside the exact frozen answer.

    The paper computes the poles of its eq. 15 (with the sign slip in the last row) by Cardano's
    formula, assumes ``k23 = 0``, calls ``t = sigma2 + sigma3 / sigma2`` the time-varying part and
    asks ``k11 > 3t`` where ``t > 0`` and ``k11 > -3t/2`` where ``t < 0``. This is computed exactly
    so (with MATLAB's principal cube root where the radicand is complex).

    Attributes
    ----------
    holds : bool
        The paper's verdict: its rule holds at every sample.
    t, bound : (N+1,) float64
        The paper's ``t`` and its lower bound on ``k11`` per sample.
    ok : (N+1,) bool
        ``k11 > bound`` per sample.
    frozen_ok : (N+1,) bool
        The exact frozen answer per sample: every eigenvalue of the correct ``A_cl`` (actual
        ``k23``) has a negative real part.
    """

    holds: bool
    t: F64
    bound: F64
    ok: npt.NDArray[np.bool_]
    frozen_ok: npt.NDArray[np.bool_]


@suggest_keywords
def paper_criterion(
    gains: Any, reference: _core.Reference, *, law: str | Law = "linear"
) -> PaperCriterion:
    """The paper's rule on ``k11`` at every sample of ``reference`` (see :class:`PaperCriterion`).

    Parameters are as in :func:`frozen_poles`.
    """
    ref = _check_reference(reference)
    d = _core.paper_criterion(ref, _gain_row(gains), **_law(law))
    return PaperCriterion(
        holds=bool(d["holds"]), t=d["t"], bound=d["bound"], ok=d["ok"], frozen_ok=d["frozen_ok"]
    )


def _delay(delay_steps: Any, ref: _core.Reference) -> int:
    """``delay_steps`` as a whole number of steps in ``0 .. N-1``, or a ValueError naming it."""
    if isinstance(delay_steps, bool) or not isinstance(delay_steps, (int, np.integer)):
        raise ValueError(f"delay_steps: must be a whole number of steps (int), got {delay_steps!r}")
    d = int(delay_steps)
    if d < 0:
        raise ValueError(f"delay_steps: must be >= 0, got {d}")
    if d >= ref.steps:
        raise ValueError(f"delay_steps: must be < {ref.steps} (the reference's steps), got {d}")
    return d


def law_gains(reference: _core.Reference, *, law: str | Law = "linear", gains: Any = None) -> F64:
    """The law's feedback gain at each step, ``(N, 2, 3)``: ``du/de`` at zero error.

    For the linear law it is ``gains`` at every step; for the scheduled law and RAMSETE the
    closed forms at each sample's ``(v_r, w_r)``; for the LTV and LQR laws the gains they act
    with (the exact discrete LQR of the unicycle at ``v_r``, and the backward Riccati recursion
    of the sampled loop). These are the gains to put on a robot that schedules its own.

    Parameters
    ----------
    reference
        The reference the gains are computed along.
    law
        A :class:`wmr_fast.Law` or its name.
    gains
        The given gains ``(2, 3)`` for the laws that read them (default zero).
    """
    ref = _check_reference(reference)
    k = np.zeros(6) if gains is None else _gain_row(gains)
    return _core.law_gains(ref, k, **_law(law))


@suggest_keywords
def step_jacobians(
    gains: Any, reference: _core.Reference, *, law: str | Law = "linear", delay_steps: int = 0
) -> F64:
    """Per-step Jacobians of the sampled loop at zero error, ``(N, 3 + 2d, 3 + 2d)``.

    The step is the control step of ``docs/MODEL.md`` with the limits off: the pose with error
    ``e_k`` against sample ``k``, the law's command, the exact arc for ``Ts``, the error against
    sample ``k + 1``; with
    ``delay_steps = 0`` this is ``d e_{k+1} / d e_k``, ``(N, 3, 3)``. Parameters are as in
    :func:`frozen_poles`, and:

    delay_steps
        Actuation delay ``d`` in whole steps (``0 <= d < N``): the robot drives the
        command computed ``d`` steps earlier. The state is ``x_k = (e_k, du_{k-1}, ...,
        du_{k-d})``, the error and the FIFO of the last ``d`` command deviations
        ``du = (dv, dw)`` (``du_k = G_k e_k``, ``G_k`` the law's gain at zero error), and
        ``e_{k+1} = J0_k e_k + a_k dv_{k-d} + b_k dw_{k-d}``. The feedforward is taken as driven
        on time (its own delay forces the error but does not change its stability).
    """
    ref = _check_reference(reference)
    d = _delay(delay_steps, ref)
    return _core.step_jacobians(ref, _gain_row(gains), delay_steps=d, **_law(law))


@suggest_keywords
def sampled_spectral_radius(
    gains: Any, reference: _core.Reference, *, law: str | Law = "linear", delay_steps: int = 0
) -> float:
    """Spectral radius of ``J_{N-1} ... J_0`` (:func:`step_jacobians`) over the whole reference.

    For a periodic reference sampled over one period this is the exact linear verdict on the
    loop as it runs (sampled every ``Ts``, zero-order hold): < 1 stable, > 1 unstable. It shows
    the boundary ``k Ts = 2`` that continuous-time analysis misses; with ``delay_steps = d`` the
    product of the augmented steps, whose boundary on the ``e1`` channel moves to
    ``k11 Ts = 2 sin(pi / (2 (2d + 1)))`` (1, 0.618, 0.445 for d = 1, 2, 3). The
    product is rescaled as it goes, so only a result beyond float64's range is ``inf`` or 0.
    Parameters are as in :func:`step_jacobians`.
    """
    ref = _check_reference(reference)
    d = _delay(delay_steps, ref)
    return float(_core.sampled_spectral_radius(ref, _gain_row(gains), delay_steps=d, **_law(law)))


@suggest_keywords
def floquet_multipliers(
    gains: Any, reference: _core.Reference, *, law: str | Law = "linear", steps: int = FLOQUET_STEPS
) -> C128:
    """Floquet multipliers of the continuous loop ``e' = A_cl(t) e`` over one period, ``(3,)``.

    The eigenvalues of the monodromy matrix, by decreasing modulus: all inside the unit circle
    iff the linearised continuous loop is asymptotically stable. The monodromy is integrated from
    the analytic feedforward by the sixth-order Magnus method with the exact matrix exponential,
    stable for any gains.

    Parameters
    ----------
    gains, reference, law
        As in :func:`frozen_poles`.
    steps
        Magnus steps per period. The default, also what :func:`linear_map` uses, gives the largest
        multiplier on the book's figure-eight to a relative 3e-11 for gains of order 1, 6e-9
        for ``k11 = 10, k23 = 20``, 1e-6 for ``k11 = 60, k23 = 90``; the error falls as
        ``steps**-6``.

    Raises
    ------
    ValueError
        If ``reference`` is not periodic (only ``figure_eight`` and ``circle`` are), or
        ``steps < 1``.
    """
    ref = _check_reference(reference)
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)):
        raise TypeError(f"steps: expected an int, got {type(steps).__name__}")
    if steps < 1:
        raise ValueError(f"steps: must be >= 1, got {steps}")
    return _core.floquet_multipliers(ref, _gain_row(gains), steps=int(steps), **_law(law))


@suggest_keywords
def linear_map(
    reference: _core.Reference,
    gains: Any,
    *,
    law: str | Law = "linear",
    threads: int | None = None,
    delay_steps: int = 0,
) -> dict[str, npt.NDArray[Any]]:
    """The linear figures for C gain rows on one reference, in parallel.

    Parameters
    ----------
    reference
        A :class:`wmr_fast.Reference`.
    gains
        ``(C, 6)`` rows ``k11 k12 k13 k21 k22 k23`` or ``(C, 2, 3)``.
    law
        As in :func:`frozen_poles`.
    threads
        ``None`` uses every core; the results do not depend on it.
    delay_steps
        Actuation delay in whole steps, as in :func:`step_jacobians`: it moves
        ``"sampled_spectral_radius"`` only (the other figures are continuous-time, without delay).

    Returns
    -------
    dict
        ``(C,)`` arrays: ``"frozen_max_real"`` (as :attr:`FrozenPoles.worst_real`),
        ``"sampled_spectral_radius"``, ``"paper_ok"`` (bool, :attr:`PaperCriterion.holds`) and
        ``"floquet_radius"`` (largest modulus of :func:`floquet_multipliers`; NaN when the
        reference is not periodic).
    """
    ref = _check_reference(reference)
    k = as_f64("gains", gains)
    if k.ndim == 3 and k.shape[1:] == (2, 3):
        k = k.reshape(-1, 6)
    elif not (k.ndim == 2 and k.shape[1] == 6):
        raise ValueError(f"gains: expected shape (C, 6) or (C, 2, 3), got {k.shape}")
    d = _delay(delay_steps, ref)
    return _core.linear_map(ref, k, threads=check_threads(threads), delay_steps=d, **_law(law))
