"""``simulate``: a batch of closed-loop rollouts (``docs/MODEL.md``) run by the Rust core."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from ._arrays import F64, as_f64, check_threads, memory_limit
from ._keywords import suggest_keywords
from ._signs import warn_if_wrong_sign
from ._units import check_units
from .config import LAW_PARAMETERS, Criteria, Law, Noise
from .feasibility import warn_if_infeasible
from .plant import Plant, plant_table

__all__ = ["SimulationResult", "simulate", "normalize_batch", "release_record_memory"]


@dataclass(frozen=True)
class SimulationResult:
    """Per-rollout metrics of a batch of B rollouts.

    Attributes
    ----------
    ise : (B,) float64
        ``sum_k Ts * |e_k|^2`` over ``k = 0..N-1``; ``inf`` for a diverged rollout.
    final_error : (B, 3) float64
        ``e_N`` in the robot's frame; for a diverged rollout the last finite error.
    diverged, converged : (B,) bool
        See :class:`wmr_fast.Criteria`.
    settling_time : (B,) float64
        Time from the start after which the error stays within tolerance; ``inf`` if never.
    saturated_fraction : (B,) float64
        Fraction of steps in which the velocity saturation or an acceleration limit acted.
    poses : (B, N+1, 3) float64 or None
        With ``record=True``: the robot's poses (NaN after a divergence).
    inputs : (B, N, 2) float64 or None
        With ``record=True``: the ``(v, w)`` the robot drove with, after the limits.
    """

    ise: F64
    final_error: F64
    diverged: npt.NDArray[np.bool_]
    converged: npt.NDArray[np.bool_]
    settling_time: F64
    saturated_fraction: F64
    poses: F64 | None = None
    inputs: F64 | None = None

    def __len__(self) -> int:
        return int(self.ise.shape[0])


def normalize_batch(gains: Any, initial_poses: Any) -> tuple[F64, F64]:
    """Gains as ``(G, 6)`` and poses as ``(P, 3)`` float64, with G and P 1 or the batch size."""
    k = as_f64("gains", gains)
    if k.shape == (2, 3):
        k = k.reshape(1, 6)
    elif k.ndim == 3 and k.shape[1:] == (2, 3):
        k = k.reshape(-1, 6)
    else:
        raise ValueError(f"gains: expected shape (2, 3) or (B, 2, 3), got {k.shape}")
    p = as_f64("initial_poses", initial_poses)
    if p.shape == (3,):
        p = p.reshape(1, 3)
    elif not (p.ndim == 2 and p.shape[1] == 3):
        raise ValueError(f"initial_poses: expected shape (3,) or (B, 3), got {p.shape}")
    if k.shape[0] == 0:
        raise ValueError("gains: the batch is empty")
    if p.shape[0] == 0:
        raise ValueError("initial_poses: the batch is empty")
    if k.shape[0] != p.shape[0] and 1 not in (k.shape[0], p.shape[0]):
        raise ValueError(
            f"gains: batch of {k.shape[0]} does not match initial_poses' batch of {p.shape[0]}"
        )
    return k, p


def _check_reference(reference: object) -> _core.Reference:
    if not isinstance(reference, _core.Reference):
        raise TypeError(f"reference: expected a wmr_fast.Reference, got {type(reference).__name__}")
    return reference


def _check_robot(robot: object) -> _core.Robot | None:
    if robot is not None and not isinstance(robot, _core.Robot):
        raise TypeError(f"robot: expected a wmr_fast.Robot or None, got {type(robot).__name__}")
    return robot


def _law_options(law: Law, criteria: Criteria, noise: Noise) -> dict[str, Any]:
    return {
        **law.core_kwargs(),
        "position_tol": criteria.position_tol,
        "heading_tol": criteria.heading_tol,
        "window": criteria.window,
        "divergence_bound": criteria.divergence_bound,
        "pose_std": noise.pose_std,
        "slip_std": noise.slip_std,
        "lag_tau": noise.lag_tau,
    }


# Built once: constructing and checking them cost more than a small simulation.
_BY_NAME = {name: Law(name) for name in LAW_PARAMETERS}
_DEFAULT_CRITERIA = Criteria()
_DEFAULT_NOISE = Noise()
#: A law by name with the default criteria and noise (every option of a plain call), converted.
_DEFAULT_OPTIONS = {
    name: _law_options(law, _DEFAULT_CRITERIA, _DEFAULT_NOISE) for name, law in _BY_NAME.items()
}


def core_options(
    *,
    robot: _core.Robot | None,
    law: str | Law,
    criteria: Criteria | None,
    noise: Noise | None,
    seed: int,
) -> dict[str, Any]:
    """Keyword arguments of ``_core.simulate`` for these options (checked)."""
    fixed = _DEFAULT_OPTIONS.get(law) if isinstance(law, str) else None
    if fixed is None or criteria is not None or noise is not None:
        law = _BY_NAME.get(law) or Law.coerce(law) if isinstance(law, str) else Law.coerce(law)
        criteria = _DEFAULT_CRITERIA if criteria is None else criteria
        noise = _DEFAULT_NOISE if noise is None else noise
        if not isinstance(criteria, Criteria):
            raise TypeError(f"criteria: expected a Criteria, got {type(criteria).__name__}")
        if not isinstance(noise, Noise):
            raise TypeError(f"noise: expected a Noise, got {type(noise).__name__}")
        fixed = _law_options(law, criteria, noise)
    return {"robot": _check_robot(robot), **fixed, "seed": _u64("seed", seed)}


def _u64(name: str, x: Any) -> int:
    """An int in ``[0, 2**64)`` (a seed, a sample index), checked."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise TypeError(f"{name}: expected an int, got {type(x).__name__}")
    if not 0 <= x < 2**64:
        raise ValueError(f"{name}: must be in [0, 2**64), got {x}")
    return int(x)


@suggest_keywords
def simulate(
    reference: _core.Reference,
    gains: Any,
    initial_poses: Any,
    *,
    robot: _core.Robot | None = None,
    law: str | Law = "linear",
    record: bool = False,
    threads: int | None = None,
    criteria: Criteria | None = None,
    noise: Noise | None = None,
    seed: int = 0,
    plant: Plant | None = None,
    first_sample: int = 0,
) -> SimulationResult:
    """Run B closed-loop rollouts along ``reference`` (``docs/MODEL.md``, "One control step").

    Parameters
    ----------
    reference
        The reference to track (:class:`wmr_fast.Reference`).
    gains
        ``K`` as ``(2, 3)`` (shared) or ``(B, 2, 3)`` (one per rollout); any array-like.
    initial_poses
        Start poses ``(x, y, theta)`` as ``(3,)`` or ``(B, 3)``.
    robot
        Limits of the robot; ``None`` means no limits.
    law
        ``"linear"``, ``"scheduled"``, ``"nonlinear"`` or a :class:`wmr_fast.Law`.
    record
        Also return the poses ``(B, N+1, 3)`` and driven inputs ``(B, N, 2)``. Their memory
        is kept for the next record when both arrays have died (no page faults: a repeated
        record is several times cheaper); :func:`release_record_memory` hands it back.
    threads
        ``None`` uses every core, ``1`` runs serially (at most 1024); results are bit-identical
        for any count.
    criteria
        Convergence and divergence criteria (:class:`wmr_fast.Criteria`).
    noise, seed
        Disturbances (:class:`wmr_fast.Noise`), drawn from streams keyed by
        ``(seed, first_sample + b)`` for rollout ``b``.
    first_sample
        The sample (noise streams) of the first rollout. A sweep's scenario ``s`` is sample
        ``s`` in every cell: ``simulate(ref, K, m.initial_pose[s], noise=..., seed=...,
        first_sample=s)`` reruns it to the bit.
    plant
        The real robot against the controller's model (:class:`wmr_fast.Plant`): actuation
        delay and wheel-base and wheel-radius mismatch, shared or one per rollout; ``None`` is
        the ideal robot. With ``record=True`` the ``inputs`` are the ``(v, w)`` the body moved
        with (after the delay, the limits, the lag and the mismatch).

    Returns
    -------
    SimulationResult

    Warns
    -----
    FeasibilityWarning
        When the reference needs more of some limit of ``robot`` than it has
        (:func:`wmr_fast.feasibility`); the run goes on, saturated.
    """
    ref = _check_reference(reference)
    if not isinstance(record, (bool, np.bool_)):
        raise TypeError(f"record: expected a bool, got {type(record).__name__}")
    k, p = normalize_batch(gains, initial_poses)
    opts = core_options(robot=robot, law=law, criteria=criteria, noise=noise, seed=seed)
    check_units(reference=ref, robot=opts["robot"], poses=p, noise=opts, criteria=opts)
    warn_if_infeasible(ref, opts["robot"])
    warn_if_wrong_sign(ref, k[:, 4], law)  # k22 of each (B, 6) row
    table = plant_table(plant, ref, max(k.shape[0], p.shape[0]))
    out = _core.simulate(
        ref,
        k,
        p,
        record=bool(record),
        threads=check_threads(threads),
        record_limit=memory_limit(),
        plant=table,
        first_sample=_u64("first_sample", first_sample),
        **opts,
    )
    return SimulationResult(**out)


def release_record_memory() -> int:
    """Hand back to the OS the memory that records no longer use; returns its bytes.

    The arrays of ``simulate(..., record=True)`` live in memory that, once the last array on it
    has died, is kept for the next record of a similar size: writing into memory already mapped
    spares the first touch of every page, which is most of a fresh record's cost. At most
    ``min(4 GiB, a quarter of the physical memory)`` is kept (the oldest goes first); call this
    after the last record of a session, or before a memory-hungry step, to free it now. Records
    still referenced are not touched.
    """
    return _core.release_record_memory()
