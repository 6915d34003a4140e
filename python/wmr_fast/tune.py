"""Robust tuning (``docs/MODEL.md``, "Robust tuning"): CMA-ES over the linear law's gains (or a
peer law's constants) against the same Monte-Carlo scenarios a map runs, then one table against
the baselines on fresh scenarios.

Each generation's whole population of gains runs in one Rust call (every candidate against every
training scenario: common random numbers, so candidates differ only by their gains), or in one
round of Dask tasks that split it; either way each rollout is the same to the bit. The search is
seeded from ``seed``: the same inputs give the same result.
"""

from __future__ import annotations

import math
import pickle
import time
import uuid
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from ._arrays import F64, as_f64, check_threads
from ._format import did_you_mean, percent
from ._keywords import suggest_keywords
from .checkpoint import atomic_write_bytes
from .compare import PEERS, Contender, Row, format_table, table_on_scenarios
from .config import LAW_PARAMETERS, Criteria, Law, Noise
from .maps import (
    GAIN_NAMES,
    best_cell,
    best_cell_warnings,
    best_gains,
    check_effort_weight,
    feasibility_caution,
    score_order,
)
from .plant import Plant, PlantSpread
from .signature import engine_signature
from .simulate import core_options
from .sweep import TileJob, _fingerprint, _int, _progress, _spread, _sweep_plant, run_sweep

__all__ = [
    "DEFAULT_BUDGET",
    "DEFAULT_PARAMS",
    "Generation",
    "TuneResult",
    "objective",
    "run_population",
    "tail_ise",
    "tune",
]

#: The gains tuned by default: all six (the cross gains k12, k13, k21 buy a few percent of tail
#: ISE on the figure-eight with delay; a tuner restricted to the map's axes would only redo it).
DEFAULT_PARAMS = GAIN_NAMES
#: Gains searched in log space of their magnitude, keeping their start's sign (k22 takes the
#: sign of v_r); the others, which may take either sign, linearly in their own units.
LOG_GAINS = ("k11", "k22", "k23")
#: Bounds of the search: log gains within [1e-3, 1e3], the others within ±1e3.
LOG_BOUNDS = (1e-3, 1e3)
LINEAR_BOUND = 1e3
#: CMA-ES's initial step: a factor e^0.5 ≈ 1.65 on a log gain, ±0.5 on a linear one.
SIGMA0 = 0.5
#: The search has converged when its steps are below this (0.1 % of a log gain, 0.001 of a
#: linear one): finer digits of a gain change no figure the table prints.
TOLX = 1e-3
#: Candidates evaluated at most by default (the start included); CMA-ES usually converges first
#: (928 evaluations on the figure-eight with delay, 128 scenarios: under 3 s of rollouts).
DEFAULT_BUDGET = 3000
#: The share of the training scenarios whose mean ISE is the objective's second key.
TAIL = 0.10
#: The held-out scenarios are drawn from ``seed + VALIDATION_SEED_OFFSET`` (mod 2**64).
VALIDATION_SEED_OFFSET = 1
#: Held-out scenarios per training scenario, by default.
VALIDATION_FACTOR = 8
#: With a checkpoint, the search's state is written at most this often [s] (and after its last
#: generation): a kill loses at most this much of the search, and a fast search is not slowed
#: by a write (an fsync) per generation.
STATE_INTERVAL = 0.5
#: The map of the table's "map best cell" row: ``wmr-fast sweep``'s default grid (and gains:
#: :data:`wmr_fast.sweep.DEFAULT_BASE_GAINS`).
MAP_AXIS = np.geomspace(0.5, 80.0, 48)


@dataclass(frozen=True)
class Generation:
    """One generation of the search.

    Attributes
    ----------
    evaluations
        Candidate gains evaluated so far (the start included).
    best
        The best objective of this generation's candidates.
    best_so_far
        The best objective so far; ``unconverged``, ``tail_ise`` and ``saturated`` are its
        candidate's training figures.
    unconverged
        Training scenarios that did not converge.
    tail_ise
        Mean ISE of the worst :data:`TAIL` of the training scenarios [m^2 s].
    saturated
        Mean fraction of steps with a limit active.
    sigma
        CMA-ES's step size after the generation.
    """

    evaluations: int
    best: float
    best_so_far: float
    unconverged: int
    tail_ise: float
    saturated: float
    sigma: float


@dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` found, and how it compares on fresh scenarios.

    Attributes
    ----------
    gains : (2, 3) float64
        ``K`` to paste (the untuned entries as in ``start``); zeros for a law that sets its
        own gains.
    law
        The law the gains are for (:class:`wmr_fast.Law`), with the tuned constants when they
        were tuned.
    history
        One :class:`Generation` per generation.
    table
        The comparison on the held-out scenarios (:class:`wmr_fast.compare.Row`, first the
        tuned gains); :meth:`table_text` formats it.
    objective
        The tuned gains' training objective (:func:`objective`).
    start : (2, 3) float64
        Where the search started (the map's best cell unless given).
    params
        The gains tuned.
    seed, validation_seed
        The training and held-out scenarios' seeds.
    samples, validation_samples
        Training and held-out scenarios.
    evaluations
        Candidate gains evaluated.
    timings
        Seconds: ``map_s``, ``search_s``, ``validation_s``, ``total_s``.
    warnings
        What to know before pasting the gains, one sentence each: the tuned gains did not
        bring every held-out scenario home (or none), and the map's own cautions.
    """

    gains: F64
    law: Law
    history: list[Generation]
    table: list[Row]
    objective: float
    start: F64
    params: tuple[str, ...]
    seed: int
    validation_seed: int
    samples: int
    validation_samples: int
    evaluations: int
    timings: dict[str, float]
    warnings: list[str]

    def table_text(self) -> str:
        """The comparison table as aligned text."""
        return format_table(self.table)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values (``table`` without the per-scenario ISE)."""
        return {
            "law": asdict(self.law),
            "gains": self.gains.tolist(),
            "params": list(self.params),
            "start": self.start.tolist(),
            "objective": self.objective,
            "seed": self.seed,
            "validation_seed": self.validation_seed,
            "samples": self.samples,
            "validation_samples": self.validation_samples,
            "evaluations": self.evaluations,
            "history": [asdict(g) for g in self.history],
            "table": [r.as_dict() for r in self.table],
            "timings": self.timings,
            "warnings": self.warnings,
        }


def objective(converged: Any, ise: Any, saturated: Any, effort_weight: float = 0.0) -> F64:
    """The tuning objective of ``C`` candidates from their rollouts' ``(C, S)`` ``converged``,
    ``ise`` and ``saturated`` (fraction of steps at a limit); smaller is better.

    Lexicographic, as one number: ``n + c / (1 + c)`` with ``n`` the scenarios not converged and
    ``c = tail + effort_weight * mean(saturated)``, ``tail`` the mean ISE of the worst
    :data:`TAIL` (10 %, at least one) of the scenarios (``inf`` with a diverged one; then
    ``c / (1 + c)`` is 1). As ``c / (1 + c) < 1``, one more converged scenario always wins,
    whatever the ISE; among equals the smaller ``c`` wins.

    The tail mean stands for the 95th percentile, which the table reports: over 128 training
    scenarios the interpolated p95 rests on about six of them, and gains tuned on it fit those
    six (on 4096 fresh scenarios of the figure-eight with delay they were worse than the map's
    best cell for three training seeds of four); the mean of the worst 13 is smoother in the
    gains and generalises (better than the map's cell for three seeds, by 2-3.5 %, and
    0.2 % worse for the fourth; ``benches/README.md``).
    """
    conv = np.asarray(converged, dtype=bool)
    sat = np.asarray(saturated, dtype=np.float64)
    cost = tail_ise(ise) + effort_weight * sat.mean(axis=1)
    finite = np.isfinite(cost)
    share = np.ones_like(cost)
    share[finite] = cost[finite] / (1.0 + cost[finite])
    out: F64 = (conv.shape[1] - conv.sum(axis=1)).astype(np.float64) + share
    return out


def tail_ise(ise: Any) -> F64:
    """Per row of ``(C, S)`` ISEs, the mean of the worst :data:`TAIL` (at least one) [m^2 s]."""
    e = np.asarray(ise, dtype=np.float64)
    s = e.shape[1]
    k = max(1, math.ceil(TAIL * s))
    out: F64 = np.sort(e, axis=1)[:, s - k :].mean(axis=1)
    return out


def run_population(job: TileJob, gains: F64) -> dict[str, F64]:
    """Rollouts of candidate rows ``(C, 6)`` (with ``job.law_axes``, the law's constants after
    the gains) against the job's ``S`` scenarios, one Rust call per distinct law:
    ``converged``, ``ise`` and ``saturated_fraction``, each ``(C, S)``."""
    job.check_engine()
    keys = ("converged", "ise", "saturated_fraction")
    res: dict[str, F64] = {}
    for group in job.groups(gains):
        idx = group.cells
        out = _core.simulate(
            job.reference, np.ascontiguousarray(gains[idx, :6]), job.poses, grid=True,
            threads=job.threads, plant=group.plant, **group.options,
        )  # fmt: skip
        for k in keys:
            v = np.asarray(out[k]).reshape(idx.size, job.poses.shape[0])
            res.setdefault(k, np.empty((gains.shape[0], v.shape[1]), v.dtype))[idx] = v
    return res


def _evaluate(executor: Any, job: TileJob, gains: F64, key: str) -> dict[str, F64]:
    """:func:`run_population` here, or split over a Dask cluster's threads (the same bits: each
    rollout depends only on its gains and scenario)."""
    if executor is None:
        return run_population(job, gains)
    slots = max(1, min(gains.shape[0], sum(executor.nthreads().values())))
    parts = np.array_split(gains, slots)
    futures = [
        executor.submit(run_population, job, part, key=f"{key}-{i}", retries=3)
        for i, part in enumerate(parts)
    ]
    try:
        got = executor.gather(futures)
    except BaseException:
        executor.cancel(futures)
        raise
    return {k: np.concatenate([g[k] for g in got]) for k in got[0]}


def _params(params: Any) -> tuple[str, ...]:
    return _names(
        params,
        GAIN_NAMES,
        DEFAULT_PARAMS,
        example="a list of gain names such as ['k11', 'k22', 'k23']",
        empty="give at least one gain to tune",
        unknown=lambda name, hint: (
            f"unknown gain {name!r}{hint}; the linear law's gains are {', '.join(GAIN_NAMES)}"
        ),
    )


def _law_params(law: Law, params: Any) -> tuple[str, ...]:
    """The constants of ``law`` to tune (default all of them)."""
    own = LAW_PARAMETERS[law.name]
    return _names(
        params,
        own,
        own,
        example=f"a list of the {law.name!r} law's constants such as {list(own)}",
        empty="give at least one constant to tune",
        unknown=lambda name, hint: (
            f"{name!r} is not a {'gain' if name in GAIN_NAMES else 'constant'} the "
            f"{law.name!r} law tunes{hint}; its constants are {', '.join(own)}"
        ),
    )


def _names(
    params: Any,
    allowed: tuple[str, ...],
    default: tuple[str, ...],
    *,
    example: str,
    empty: str,
    unknown: Any,
) -> tuple[str, ...]:
    """``params`` checked: distinct names of ``allowed`` (``default`` when None)."""
    if params is None:
        return default
    if isinstance(params, str) or not isinstance(params, (list, tuple)):
        raise TypeError(f"params: expected {example}, got {type(params).__name__} {params!r}")
    if not params:
        raise ValueError(f"params: {empty}")
    out: list[str] = []
    for name in params:
        if not isinstance(name, str):
            raise TypeError(f"params: a name must be a str, got {type(name).__name__} {name!r}")
        if name not in allowed:
            raise ValueError(f"params: {unknown(name, did_you_mean(name, allowed))}")
        if name in out:
            raise ValueError(f"params: {name!r} given twice")
        out.append(name)
    return tuple(out)


def _budget(budget: Any) -> int:
    if budget is None:
        return DEFAULT_BUDGET
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)):
        raise TypeError(
            f"budget: expected an int number of evaluations, got {type(budget).__name__} {budget!r}"
        )
    if budget < 1:
        raise ValueError(f"budget: must be >= 1 evaluation, got {budget}")
    return int(budget)


class _Space:
    """The search space: the log of the magnitude of k11, k22, k23, each keeping its start's
    sign (k22 < 0 drives in reverse: wmr_fast._signs), the others as they are."""

    def __init__(self, params: tuple[str, ...], start: F64) -> None:
        self.names = params
        self.index = [GAIN_NAMES.index(p) for p in params]
        self.log = np.array([p in LOG_GAINS for p in params])
        self.start = start.reshape(6)
        for p, i in zip(params, self.index, strict=True):
            lo, hi = LOG_BOUNDS if p in LOG_GAINS else (-LINEAR_BOUND, LINEAR_BOUND)
            if not lo <= (abs(self.start[i]) if p in LOG_GAINS else self.start[i]) <= hi:
                within = "nonzero (searched in log space) with |value| " if p in LOG_GAINS else ""
                raise ValueError(
                    f"start: {p} must be {within}within [{lo:g}, {hi:g}] to be tuned, got "
                    f"{self.start[i]:g}"
                )
        self.sign = np.where(self.log, np.sign(self.start[self.index]), 1.0)
        low = [math.log(LOG_BOUNDS[0]) if g else -LINEAR_BOUND for g in self.log]
        high = [math.log(LOG_BOUNDS[1]) if g else LINEAR_BOUND for g in self.log]
        self.bounds = [low, high]

    def encode(self) -> list[float]:
        x = self.start[self.index]
        return [math.log(abs(v)) if g else float(v) for v, g in zip(x, self.log, strict=True)]

    def decode(self, xs: Any) -> F64:
        x = np.asarray(xs, dtype=np.float64).reshape(-1, len(self.index))
        g = np.repeat(self.start.reshape(1, 6), x.shape[0], axis=0)
        g[:, self.index] = np.where(self.log, self.sign * np.exp(x), x)
        return g

    def at_bounds(self, found: Any) -> list[str]:
        """The tuned gains that lie on the search's bounds."""
        out = []
        for p, i, g in zip(self.names, self.index, self.log, strict=True):
            v = float(found[i])
            lo, hi = LOG_BOUNDS
            edge = (
                not lo * (1 + 1e-6) < abs(v) < hi * (1 - 1e-6)
                if g
                else abs(v) >= LINEAR_BOUND * (1 - 1e-6)
            )
            if edge:
                out.append(f"{p} = {v:.6g}")
        return out

    def candidates(self, xs: Any, with_start: bool) -> list[Any]:
        rows = list(self.decode(xs))
        return [self.start.copy(), *rows] if with_start else rows

    def run(self, executor: Any, job: TileJob, cands: list[Any], key: str) -> dict[str, F64]:
        """Every candidate row in one Rust call (or one round of Dask tasks)."""
        return _evaluate(executor, job, np.vstack(cands), key)


#: Bounds of a law constant's search (log space); RAMSETE's zeta must stay below 1.
LAW_BOUNDS = {("ramsete", "zeta"): (1e-3, 0.999)}


class _LawSpace:
    """The search space of a law's own constants (all positive): their logs. The constants are
    per Rust call, not per gain row, so each candidate is its own call (a generation's calls go
    to a Dask cluster at once)."""

    def __init__(self, law: Law, params: tuple[str, ...]) -> None:
        self.law, self.names = law, params
        value = law.params()
        low, high = [], []
        for p in params:
            lo, hi = LAW_BOUNDS.get((law.name, p), LOG_BOUNDS)
            if not lo <= value[p] <= hi:
                raise ValueError(
                    f"law: {p} = {value[p]:g} must be within [{lo:g}, {hi:g}] to be tuned"
                )
            low.append(math.log(lo))
            high.append(math.log(hi))
        self.bounds = [low, high]

    def encode(self) -> list[float]:
        value = self.law.params()
        return [math.log(value[p]) for p in self.names]

    def at_bounds(self, found: Any) -> list[str]:
        """The tuned constants that lie on the search's bounds."""
        value = found.params()
        out = []
        for p in self.names:
            lo, hi = LAW_BOUNDS.get((self.law.name, p), LOG_BOUNDS)
            if not lo * (1 + 1e-6) < value[p] < hi * (1 - 1e-6):
                out.append(f"{p} = {value[p]:.6g}")
        return out

    def candidates(self, xs: Any, with_start: bool) -> list[Any]:
        laws = []
        for x in xs:
            laws.append(self.law.with_params(dict(zip(self.names, map(math.exp, x), strict=True))))
        return [self.law, *laws] if with_start else laws

    def run(self, executor: Any, job: TileJob, cands: list[Any], key: str) -> dict[str, F64]:
        """Every candidate as a row of its constants (its gains are not read), one Rust call
        per candidate (:meth:`TileJob.groups`)."""
        rows = np.array([[0.0] * 6 + [law.params()[p] for p in self.names] for law in cands])
        return _evaluate(executor, replace(job, law=self.law, law_axes=self.names), rows, key)


def _cma_seed(seed: int) -> np.random.Generator:
    # CMA-ES's normals from its own generator: no global NumPy state is read or changed.
    return np.random.default_rng(np.random.SeedSequence([seed, 0x7475_6E65]))


@suggest_keywords
def tune(
    reference: _core.Reference,
    *,
    law: str | Law = "linear",
    params: Any = None,
    robot: _core.Robot | None = None,
    plant: Plant | None = None,
    plant_spread: PlantSpread | None = None,
    noise: Noise | None = None,
    init_spread: Any = (0.2, 0.2, 0.5),
    samples: int = 128,
    seed: int = 0,
    budget: int | None = None,
    executor: Any = None,
    progress: bool | None = None,
    effort_weight: float = 0.0,
    start: Any = None,
    criteria: Criteria | None = None,
    threads: int | None = None,
    validation_samples: int | None = None,
    checkpoint: str | None = None,
    resume: bool = True,
) -> TuneResult:
    """Robust gains for the linear law by CMA-ES against Monte-Carlo scenarios, and a table
    comparing them with the baselines on fresh scenarios.

    First the default ``(k11, k23)`` map of the same problem (:func:`wmr_fast.run_sweep` with
    ``wmr-fast sweep``'s grid, 48 x 48 from 0.5 to 80, ``k22 = 5``) on the training scenarios;
    its best cell is the start. Then CMA-ES (the ``cma`` package) over ``params``, each
    generation's population in one Rust call against the same training scenarios, minimising
    :func:`objective`: the fewest scenarios not converged, then the smallest tail ISE (plus
    ``effort_weight`` times the saturated fraction). The result is the best candidate
    evaluated (the start included). Last, every row of the table runs on the same held-out
    scenarios: the tuned gains, the map's best cell, the book's scheduled law, WPILib's LTV
    and RAMSETE controllers with their defaults and the time-varying LQR (WPILib's LTV
    weights).

    Parameters
    ----------
    reference
        The reference to track.
    law
        ``"linear"`` (or ``Law("linear")``): its gains are tuned. A law that sets its own gains
        (``Law("scheduled")``, :meth:`Law.ramsete <wmr_fast.Law.ramsete>`, ``Law.ltv()``,
        ``Law.lqr()``): its constants are tuned instead (``zeta, g``; ``b, zeta``;
        ``q1 q2 q3 r1 r2``), in log space from the values it is given. Their constants are per
        Rust call, so each candidate is a call of its own (a generation's calls go to a Dask
        cluster at once). ``"nonlinear"`` is not tunable.
    params
        The linear law's gains to tune, names from ``k11 k12 k13 k21 k22 k23`` (default all
        six); ``k11, k22, k23`` are searched in log space of their magnitude, keeping
        ``start``'s sign (so must be nonzero there: ``k22 < 0`` for a reference driven in
        reverse, which the default map's ``k22 = -5`` starts from), the others linearly. The
        rest keep ``start``'s values. For another law: a subset of its constants (default
        all).
    robot
        The robot's limits (``None``: no limits), as in :func:`wmr_fast.sweep`.
    plant, plant_spread
        The real robot (:class:`wmr_fast.Plant`) or a population of robots drawn per scenario
        (:class:`wmr_fast.PlantSpread`), as in :func:`wmr_fast.sweep`.
    noise
        Disturbances per scenario (:class:`wmr_fast.Noise`).
    init_spread
        Half-widths of the uniform initial error (along [m], across [m], heading [rad]).
    samples
        Training scenarios (also the map's).
    seed
        Key of the training scenarios and of the search; the held-out scenarios use
        ``seed + 1`` (mod 2**64).
    budget
        The most candidate gains evaluated, the start included (default
        :data:`DEFAULT_BUDGET`); the search stops before a generation that would pass it, or
        when CMA-ES converges (its steps below :data:`TOLX`, or its own criteria). Evaluations,
        not seconds, so that a seed gives the same gains on any machine.
    executor
        A ``dask.distributed.Client``: the map's tiles and each generation's population (split
        over the cluster's threads) run on its cluster; the result is the same to the bit.
    progress
        Progress bars on stderr: ``None`` when stderr is a terminal.
    effort_weight
        Weight ``w >= 0`` of the saturated fraction in the objective (and in the map's score).
    start
        ``(2, 3)`` gains to start from instead of the map's best cell (the map still runs, for
        the table); the linear law only.
    criteria
        Convergence and divergence criteria (:class:`wmr_fast.Criteria`).
    threads
        Threads per Rust call (``None``: every core); the result does not depend on it.
    validation_samples
        Held-out scenarios (default 8 x ``samples``): enough that the table's differences are
        the gains', not the draw's.
    checkpoint
        A folder for what a run has finished: the starting map's tiles (``map/``) and the
        search's state (``search.pkl``, at most :data:`STATE_INTERVAL` s old). A rerun with the
        same inputs and folder goes on from them and gives the same result to the bit. A map
        of other inputs is refused, as by :func:`wmr_fast.run_sweep` (``resume=False`` starts
        afresh); a search of other inputs (budget, params, start) over the same map starts
        afresh. The state is a pickle: load no folder you did not write.
    resume
        With a checkpoint: keep what it holds (``False`` starts afresh).

    Returns
    -------
    TuneResult
        For a law that sets its own gains, ``law`` carries the tuned constants and ``gains``
        (and ``start``) are zeros.

    Raises
    ------
    ValueError, TypeError
        Naming the argument and the value: an unknown or repeated name in ``params``, the
        nonlinear law, ``budget < 1``, ``samples < 1``, a bad spread, ...
    """
    t0 = time.perf_counter()
    law = Law.coerce(law)
    if law.name == "nonlinear":
        raise ValueError(
            "law: the 'nonlinear' law is not tunable; tune the 'linear' law's gains or the "
            "constants of 'scheduled', 'ramsete', 'ltv' or 'lqr'"
        )
    names = _params(params) if law.uses_gains else _law_params(law, params)
    evals_max = _budget(budget)
    n_samples = _int("samples", samples, 1, 10_000_000)
    n_valid = (
        VALIDATION_FACTOR * n_samples
        if validation_samples is None
        else _int("validation_samples", validation_samples, 1, 10_000_000)
    )
    weight = check_effort_weight(effort_weight)
    first = None if start is None else as_f64("start", start)
    if first is not None and first.shape != (2, 3):
        raise ValueError(f"start: expected shape (2, 3), got {first.shape}")
    if first is not None and not law.uses_gains:
        raise ValueError(
            f"start: only for the linear law's gains; the {law.name!r} law's constants start "
            "from the law given"
        )
    if first is not None:
        _Space(names, first)  # its range is checked before the map runs
    law_space = None if law.uses_gains else _LawSpace(law, names)
    threads = check_threads(threads)
    spread = _spread(init_spread)
    opts = core_options(robot=robot, law=law, criteria=criteria, noise=noise, seed=seed)
    vseed = (opts["seed"] + VALIDATION_SEED_OFFSET) % 2**64

    folder = None if checkpoint is None else Path(checkpoint)
    ds = run_sweep(
        reference, MAP_AXIS, MAP_AXIS, samples=n_samples, seed=seed,
        robot=robot, law=Law("linear"), init_spread=spread, noise=noise, threads=threads,
        executor=executor, progress=progress, criteria=criteria, plant=plant,
        plant_spread=plant_spread, effort_weight=weight,
        checkpoint=None if folder is None else str(folder / "map"), resume=resume,
    )  # fmt: skip
    best = best_cell(ds)
    map_gains = best_gains(ds, best)
    # The map's own cautions, without its advice to widen a sweep's flags: the search below is
    # not bounded by the map's grid.
    infeasible = feasibility_caution(ds)  # the problem's, not the map's: said apart, first
    cautions = [
        f"the starting map: {text.split('; try a wider range')[0]}"
        for text in best_cell_warnings(ds, best)
        if text != infeasible
    ]
    t_map = time.perf_counter()

    space = law_space or _Space(
        names, np.asarray(map_gains if first is None else first, dtype=np.float64)
    )
    job = TileJob(
        reference=reference,
        poses=_core.initial_poses(reference, spread, opts["seed"], n_samples),
        options=opts,
        threads=threads,
        plant=_sweep_plant(plant, plant_spread, reference, n_samples, opts["seed"]),
        engine=engine_signature(),
    )
    state = None
    if folder is not None:
        # What the search depends on: the map (its recorded inputs), the space and the budget.
        attrs = {k: v for k, v in ds.attrs.items() if k != "timings"}
        key = {"map": attrs, "law": asdict(law), "names": list(names), "x0": space.encode(),
               "bounds": space.bounds, "budget": evals_max, "weight": weight,
               "engine": engine_signature(), "version": _core.__version__}  # fmt: skip
        state = _SearchState(folder / "search.pkl", _fingerprint(key, []), resume)
    found, score, history, evals = _search(job, space, evals_max, weight, executor, progress, state)
    t_search = time.perf_counter()

    if isinstance(found, Law):  # a law's constants: no gains of its own to paste
        tuned_law, tuned, start_gains = found, np.zeros((2, 3)), np.zeros((2, 3))
    else:
        tuned_law, tuned = law, found.reshape(2, 3)
        start_gains = space.start.reshape(2, 3).copy()  # type: ignore[union-attr]
    contenders = [
        Contender("tuned", tuned_law, tuned.tolist() if law.uses_gains else None),
        Contender("map best cell", Law("linear"), map_gains),
        *PEERS,
    ]
    table = table_on_scenarios(
        reference, contenders, spread, n_valid, plant, plant_spread, {**opts, "seed": vseed},
        threads,
    )  # fmt: skip
    t_end = time.perf_counter()
    edge = space.at_bounds(found)
    if edge:
        cautions.insert(
            0,
            f"{', '.join(edge)} lies on the search's bounds: the best may be beyond them "
            '(docs/MODEL.md, "Robust tuning")',
        )
    held = table[0].converged_fraction
    if held < 1.0:
        cautions.insert(
            0,
            "no held-out scenario converged with the tuned gains: they are only the least bad; "
            "slow the reference, or change the robot's limits or the spread"
            if held == 0.0
            else f"the tuned gains converged in {percent(held, 1)} of the held-out scenarios, "
            "not in all",
        )

    ahead = ahead_caution(table, n_valid, weight)
    if ahead:
        cautions.append(ahead)
    if infeasible:
        cautions.insert(0, infeasible)
    return TuneResult(
        gains=tuned,
        law=tuned_law,
        history=history,
        table=table,
        objective=score,
        start=start_gains,
        params=names,
        seed=int(opts["seed"]),
        validation_seed=vseed,
        samples=n_samples,
        validation_samples=n_valid,
        evaluations=evals,
        timings={
            "map_s": t_map - t0,
            "search_s": t_search - t_map,
            "validation_s": t_end - t_search,
            "total_s": t_end - t0,
        },
        warnings=cautions,
    )


def ahead_caution(
    table: list[Row],
    scenarios: int,
    weight: float = 0.0,
    first_row: str = "the tuned gains",
    where: str = "on the held-out scenarios ",
) -> str | None:
    """The caution when a row of the held-out ``table`` ranks ahead of its first (``first_row``:
    the tuned gains, or a user's own; ``where`` starts the sentence), as the map ranks its
    cells (the most converged first, then the smallest
    ``ise_p95 + weight * saturated_fraction_mean``); ``None`` when none does.
    The search fits its training scenarios, and on ``scenarios`` fresh ones another row may
    come out ahead."""

    stats = {
        name: np.array([getattr(r, name) for r in table])
        for name in ("converged_fraction", "ise_p95", "saturated_fraction_mean")
    }
    first = int(score_order(stats, weight)[0])  # a stable sort: the tuned row wins a tie
    if first == 0:
        return None
    t, b = table[0], table[first]
    trade = b.converged_fraction > t.converged_fraction and t.ise_p95 < b.ise_p95
    return (
        f"{where}'{b.name}' ranks ahead of {first_row} (converged in "
        f"{round(b.converged_fraction * scenarios)} against "
        f"{round(t.converged_fraction * scenarios)} of {scenarios}, ISE p95 {b.ise_p95:.3g} "
        f"against {t.ise_p95:.3g}): "
        + (
            f"{first_row} trade those scenarios for a smaller ISE; by the map's ranking "
            "(the most converged first) the safer ones to paste are "
            if trade
            else "the better ones to paste here are "
        )
        + f"'{b.name}'"
    )


class _Normals:
    """CMA-ES's normals, from a Generator of the search's own (``seed``): a picklable callable,
    where a lambda is not, so that a checkpoint can hold the whole search."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> Any:
        return self.rng.standard_normal(shape)


class _SearchState:
    """The search's state in a checkpoint folder: CMA-ES (its generator inside) and the
    bookkeeping after a generation, written atomically, under the search's fingerprint."""

    def __init__(self, path: Path, fingerprint: str, resume: bool) -> None:
        self.path, self.fingerprint, self.resume = path, fingerprint, resume
        self._written = -math.inf

    def load(self) -> dict[str, Any] | None:
        """The saved state of this search, or None (absent, another search's, unreadable)."""
        if not self.resume:
            return None
        try:
            saved = pickle.loads(self.path.read_bytes())  # noqa: S301 (the run's own file)
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
            return None
        ok = isinstance(saved, dict) and saved.get("fingerprint") == self.fingerprint
        return saved if ok else None

    def save(self, values: dict[str, Any], *, last: bool) -> None:
        now = time.monotonic()
        if last or now - self._written >= STATE_INTERVAL:
            data = pickle.dumps({"fingerprint": self.fingerprint, **values})
            atomic_write_bytes(self.path, data)
            self._written = now


def _search(
    job: TileJob,
    space: _Space | _LawSpace,
    budget: int,
    weight: float,
    executor: Any,
    progress: bool | None,
    state: _SearchState | None = None,
) -> tuple[Any, float, list[Generation], int]:
    """CMA-ES from the space's start: the best candidate evaluated (a gains row, or a law),
    its objective, the history and the evaluations spent. With ``state``, from where a
    killed run of the same search stopped, and saved as it goes."""
    import cma

    saved = None if state is None else state.load()
    if saved is None:
        x0 = space.encode()
        es = cma.CMAEvolutionStrategy(
            x0,
            SIGMA0,
            {
                "bounds": space.bounds,
                # pycma caps a step at a third of the bounds' range, and in one dimension that
                # cap raises ("not yet initialized (dimension needed)", cma 4.x) once a search
                # runs toward a bound: one gain is searched without it, inside its bounds.
                **({"maxstd": math.inf} if len(x0) == 1 else {}),
                "tolx": TOLX,
                "randn": _Normals(_cma_seed(int(job.options["seed"]))),
                "seed": math.nan,  # cma would otherwise seed (and use) NumPy's global generator
                "verbose": -9,
                "verb_log": 0,
                "verb_disp": 0,
            },
        )
        history: list[Generation] = []
        best: Any = None
        best_f, best_stats = math.inf, (0, math.inf, 0.0)
        evals = 0
    else:
        es, history, best = saved["es"], saved["history"], saved["best"]
        best_f, best_stats, evals = saved["best_f"], saved["best_stats"], saved["evals"]
    key = f"wmr-fast-tune-{uuid.uuid4().hex}"

    def locals_state() -> dict[str, Any]:
        return {"es": es, "history": history, "best": best, "best_f": best_f,
                "best_stats": best_stats, "evals": evals}  # fmt: skip

    with _progress(progress, budget, evals, "tune", "evaluations") as advance:
        while True:
            first = not evals  # the start rides along in the first call
            room = evals + first + es.popsize <= budget
            if not first and (not room or es.stop()):
                break
            xs = es.ask() if room else []
            cands = space.candidates(xs, first)
            out = space.run(executor, job, cands, f"{key}-{len(history)}")
            f = objective(out["converged"], out["ise"], out["saturated_fraction"], weight)
            i = int(np.argmin(f))
            if f[i] < best_f:
                best, best_f = cands[i], float(f[i])
                best_stats = (
                    int((~out["converged"][i]).sum()),
                    float(tail_ise(out["ise"][i : i + 1])[0]),
                    float(out["saturated_fraction"][i].mean()),
                )
            if xs:
                es.tell(xs, f[-len(xs) :].tolist())
            evals += len(cands)
            if advance:
                advance(len(cands))
            history.append(
                Generation(evals, float(f.min()), best_f, *best_stats, sigma=float(es.sigma))
            )
            if state is not None:
                state.save(locals_state(), last=False)
            if not xs:
                break
    if state is not None:
        state.save(locals_state(), last=True)
    return best, best_f, history, evals
