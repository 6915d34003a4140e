"""One table comparing controllers on the same scenarios: each row is a law (with its gains, for
the linear law) run against every scenario, reduced as a map reduces a cell, plus the feedback
effort from the recorded inputs."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from . import _core
from ._arrays import F64
from ._format import percent
from ._keywords import suggest_keywords
from .config import Criteria, Law, Noise

__all__ = [
    "Contender",
    "PEERS",
    "Row",
    "TABLE_COLUMNS",
    "against_peers",
    "compare",
    "format_table",
    "table_on_scenarios",
]

#: The table's columns: name -> (header, what it is).
TABLE_COLUMNS: dict[str, tuple[str, str]] = {
    "converged_fraction": ("converged", "fraction of scenarios that converged"),
    "diverged_fraction": ("diverged", "fraction of scenarios that diverged"),
    "ise_median": ("ISE med", "median ISE [m^2 s] (a diverged scenario counts as inf)"),
    "ise_p95": ("ISE p95", "95th percentile ISE [m^2 s] (numpy.quantile, linear)"),
    "saturated_fraction_mean": ("saturated", "mean fraction of steps with a limit active"),
    "effort": (
        "effort",
        "mean over scenarios of the feedback's wheel-speed energy Ts sum((v - v_r)^2 + "
        "((w - w_r) L/2)^2) [m^2/s], (v, w) as the body drove (steps after a divergence skipped)",
    ),
}


@dataclass(frozen=True)
class Contender:
    """A controller to compare: a name, a law and, for the linear law, its ``(2, 3)`` gains
    (``None`` for a law that sets its own)."""

    name: str
    law: Law
    gains: list[list[float]] | None = None


@dataclass(frozen=True)
class Row:
    """One row of the table: a contender's statistics over the scenarios (:data:`TABLE_COLUMNS`)
    and each scenario's ISE (``ise``, for pictures; not part of :meth:`as_dict`)."""

    name: str
    law: Law
    gains: list[list[float]] | None
    converged_fraction: float
    diverged_fraction: float
    ise_median: float
    ise_p95: float
    saturated_fraction_mean: float
    effort: float
    ise: F64 = field(repr=False, compare=False)

    def as_dict(self) -> dict[str, Any]:
        """The row as plain JSON-ready values (without the per-scenario ISE)."""
        out: dict[str, Any] = {"name": self.name, "law": asdict(self.law), "gains": self.gains}
        out.update({k: getattr(self, k) for k in TABLE_COLUMNS})
        return out


#: The controllers users already run, at their defaults: the rows beside a user's own.
PEERS = (
    Contender("book scheduled", Law("scheduled")),
    Contender("LTV defaults", Law.ltv()),
    Contender("RAMSETE defaults", Law.ramsete()),
    Contender("LQR", Law.lqr()),
)


def _effort(reference: _core.Reference, inputs: F64, half_base: float) -> float:
    n = reference.steps
    dv = inputs[:, :, 0] - reference.v[:n]
    dw = (inputs[:, :, 1] - reference.w[:n]) * half_base
    per = reference.ts * np.nansum(dv * dv + dw * dw, axis=1)
    return float(per.mean())


def compare(
    reference: _core.Reference,
    contenders: list[Contender],
    poses: F64,
    *,
    plant: F64 | None,
    options: dict[str, Any],
    threads: int | None = None,
) -> list[Row]:
    """Every contender against the same scenarios: initial ``poses (S, 3)``, the core's plant
    table (one row or one per scenario) and the core's ``options`` (robot, criteria, noise,
    seed; the law is each contender's). Each row's statistics are ``_core.grid_stats`` of its
    cell, as in a map; the effort comes from a recorded run of the same rollouts."""
    robot = options["robot"]
    half = (robot.wheel_base if robot is not None else _core.Robot().wheel_base) / 2
    rows = []
    for c in contenders:
        gains = np.zeros((1, 6)) if c.gains is None else np.asarray(c.gains, float).reshape(1, 6)
        opts = {**options, **c.law.core_kwargs()}
        stats = _core.grid_stats(reference, gains, poses, threads=threads, plant=plant, **opts)
        # simulate's rollout b is scenario b (its noise stream and plant row): the same rollouts.
        run = _core.simulate(
            reference, gains, poses, record=True, threads=threads, plant=plant, **opts
        )
        rows.append(
            Row(
                name=c.name,
                law=c.law,
                gains=c.gains,
                converged_fraction=float(stats["converged_fraction"][0]),
                diverged_fraction=float(stats["diverged_fraction"][0]),
                ise_median=float(stats["ise_median"][0]),
                ise_p95=float(stats["ise_p95"][0]),
                saturated_fraction_mean=float(stats["saturated_fraction_mean"][0]),
                effort=_effort(reference, np.asarray(run["inputs"]), half),
                ise=np.asarray(run["ise"], dtype=np.float64),
            )
        )
    return rows


def format_table(rows: list[Row]) -> str:
    """The table as aligned text, one line per row."""
    width = max(len(r.name) for r in rows)
    head = f"{'':<{width}}  " + "  ".join(f"{h:>9}" for h, _ in TABLE_COLUMNS.values())
    lines = [head]
    for r in rows:
        cells = [
            percent(r.converged_fraction, 1, 8),
            percent(r.diverged_fraction, 1, 8),
            f"{r.ise_median:9.4g}",
            f"{r.ise_p95:9.4g}",
            percent(r.saturated_fraction_mean, 1, 8),
            f"{r.effort:9.4g}",
        ]
        lines.append(f"{r.name:<{width}}  " + "  ".join(cells))
    return "\n".join(lines)


@suggest_keywords
def against_peers(
    reference: _core.Reference,
    gains: Any = None,
    *,
    law: str | Law = "linear",
    name: str = "yours",
    robot: _core.Robot | None = None,
    plant: Any = None,
    plant_spread: Any = None,
    noise: Noise | None = None,
    criteria: Criteria | None = None,
    init_spread: Any = (0.2, 0.2, 0.5),
    samples: int = 1024,
    seed: int = 0,
    threads: int | None = None,
) -> list[Row]:
    """A controller of your own beside the ones users already run (:data:`PEERS`: the book's
    scheduled law, WPILib's LTV and RAMSETE controllers at their defaults, the time-varying
    LQR), each on the same ``samples`` scenarios: initial errors from ``seed`` as a map draws
    them (``init_spread``), the same robot, plant or plant spread, noise and criteria.

    ``gains`` (``(2, 3)``) are the linear law's; a law that sets its own gains (``law=``
    ``Law.ramsete(b=...)``, ...) takes none. The first row is yours (``name``), then the peers;
    :func:`format_table` prints them, :func:`wmr_fast.maps.score_order` ranks them as a map
    ranks its cells."""
    from ._arrays import as_f64, check_threads
    from ._signs import warn_if_wrong_sign
    from ._units import check_units
    from .feasibility import warn_if_infeasible
    from .simulate import core_options
    from .sweep import _int, _spread

    law = Law.coerce(law)
    if law.uses_gains:
        if gains is None:
            raise ValueError(f"gains: the {law.name} law needs (2, 3) gains, got None")
        k = as_f64("gains", gains)
        if k.shape != (2, 3):
            raise ValueError(f"gains: the {law.name} law needs (2, 3) gains, got shape {k.shape}")
        mine = Contender(name, law, k.tolist())
    elif gains is not None:
        raise ValueError(f"gains: the {law.name} law sets its own gains; give none")
    else:
        mine = Contender(name, law)
    n = _int("samples", samples, 1, 10_000_000)
    threads = check_threads(threads)
    spread = _spread(init_spread)
    opts = core_options(robot=robot, law=law, criteria=criteria, noise=noise, seed=seed)
    # The checks a sweep makes of the same inputs: units, what the robot can drive, k22's sign.
    check_units(reference=reference, robot=robot, spread=spread, noise=opts, criteria=opts)
    warn_if_infeasible(reference, opts["robot"])
    if mine.gains is not None:
        warn_if_wrong_sign(reference, mine.gains[1][1], law)
    return table_on_scenarios(
        reference, [mine, *PEERS], spread, n, plant, plant_spread, opts, threads
    )


def table_on_scenarios(
    reference: _core.Reference,
    contenders: list[Contender],
    init_spread: tuple[float, float, float],
    samples: int,
    plant: Any,
    plant_spread: Any,
    options: dict[str, Any],
    threads: int | None,
) -> list[Row]:
    """:func:`compare` on ``samples`` scenarios drawn as a map draws them from
    ``options["seed"]``: initial errors within ``init_spread``, the plant (or one robot per
    scenario from ``plant_spread``). Inputs already checked (:func:`against_peers`,
    :func:`wmr_fast.tune`)."""
    from .sweep import _sweep_plant

    seed = options["seed"]
    return compare(
        reference,
        contenders,
        _core.initial_poses(reference, init_spread, seed, samples),
        plant=_sweep_plant(plant, plant_spread, reference, samples, seed),
        options=options,
        threads=threads,
    )
