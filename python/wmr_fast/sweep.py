"""Gain sweeps: Monte-Carlo stability maps over ``(k11, k23)`` or any two of the six gains
(``docs/MODEL.md``, "A stability map").

The grid is cut into tiles of cells; each tile runs every one of its cells against the same ``S``
scenarios in Rust with the GIL released, and is reduced to per-cell statistics at once, so no
rollout is held longer than its tile. Tiles run locally or as tasks on a Dask cluster, and each
finished tile can go to a checkpoint, so an interrupted sweep resumes where it stopped. The linear
verdicts for every cell (a few percent of the work) follow in one pass where the sweep runs. Every
random number is keyed by ``(seed, sample)``: a map is the same to the bit whatever the thread
count, tile size or executor.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import inspect
import json
import math
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, ParamSpec

import numpy as np

from . import _core
from ._arrays import F64, as_f64, check_threads, memory_limit
from ._format import did_you_mean
from ._keywords import suggest_keywords
from ._signs import directed, warn_if_wrong_sign
from ._units import check_units
from .checkpoint import Checkpoint
from .config import LAW_PARAMETERS, Criteria, Law, Noise
from .feasibility import warn_if_infeasible
from .maps import (
    DEFAULT_AXES,
    GAIN_NAMES,
    LINEAR_VARS,
    PLANT_AXES,
    ROLLOUT_VARS,
    STATISTICS,
    MapData,
    check_effort_weight,
    robot_axes,
    robot_row,
)
from .maps import LAW_PARAMETERS as ALL_LAW_PARAMETERS
from .plant import Plant, PlantSpread, delay_limit, plant_table
from .signature import engine_signature
from .simulate import core_options

if TYPE_CHECKING:
    import xarray as xr

__all__ = [
    "sweep",
    "run_sweep",
    "run_tile",
    "linear_cells",
    "TileJob",
    "grid_values",
    "sweep_axes",
]

_P = ParamSpec("_P")

#: Robot-steps a tile aims at when no tile size is given (~0.1 s): big enough to amortise the call,
#: small enough that a checkpoint loses little and a progress bar moves.
TILE_STEPS = 1 << 24
#: The gains a map does not sweep, by default: the paper's ``k22 = 5`` (with the sign the
#: reference's direction needs, -5 in reverse), the others 0. ``k22 = 0`` would leave the
#: lateral loop ``s^2 + k23 s + k22 v_r`` with a pole at 0: no sideways offset dies out on a line.
DEFAULT_BASE_GAINS = ((0.0, 0.0, 0.0), (0.0, 5.0, 0.0))

#: Gain rows per call of the linear analysis (~1 s on one core). The analysis is O(cells), a few
#: percent of the rollouts, so it runs once over the whole grid where the sweep runs, after the
#: tiles: one call balances better over the cores than one per tile, and by then nothing else (the
#: CLI's imports) competes for them. Only the rollouts are tiled, checkpointed and distributed.
LINEAR_ROWS = 1 << 15


@dataclass(frozen=True)
class Group:
    """Cells of a tile that share a law and a robot: the core's options, the cells' indices,
    their plant table and the delay of their linear verdicts."""

    options: dict[str, Any]
    cells: np.ndarray
    plant: F64 | None
    delay_steps: int


@dataclass(frozen=True)
class TileJob:
    """What every tile of one sweep shares (pickled with each Dask task).

    ``plant`` is the core's ``(P, 4)`` plant table (P 1 or the scenarios; None: the ideal
    robot), ``delay_steps`` the delay of the linear verdicts. With ``law_axes`` (names of the
    law's own parameters) a cell's row holds their values after its six gains, then with
    ``plant_axes`` (names of :data:`~wmr_fast.maps.PLANT_AXES`) the robot's: the cell's plant
    is ``plant``'s one row with those set, and its linear verdicts take its own delay."""

    reference: _core.Reference
    poses: F64
    options: dict[str, Any]
    threads: int | None
    plant: F64 | None = None
    delay_steps: int = 0
    law: Law | None = None
    law_axes: tuple[str, ...] = ()
    plant_axes: tuple[str, ...] = ()
    #: The client's :func:`wmr_fast.signature.engine_signature`: a worker whose engine gives
    #: other numbers refuses the tile rather than mix them into the map ("" skips the check).
    engine: str = ""

    def check_engine(self) -> None:
        """Raise ``RuntimeError`` when this process's engine gives other numbers than the one
        that made the job."""
        if self.engine and self.engine != engine_signature():
            raise RuntimeError(
                f"this wmr_fast {_core.__version__} computes other numbers (engine signature"
                f" {engine_signature()}) than the one that started the sweep ({self.engine}):"
                " install the same wheel wherever its tiles run"
            )

    def groups(self, rows: F64) -> list[Group]:
        """The cells of ``rows`` by law and robot: one :class:`Group` per distinct pair, in the
        order they first appear."""
        if not (self.law_axes or self.plant_axes):
            return [Group(self.options, np.arange(rows.shape[0]), self.plant, self.delay_steps)]
        params = rows[:, 6:]
        keys, first, inverse = np.unique(params, axis=0, return_index=True, return_inverse=True)
        out = []
        n_law = len(self.law_axes)
        for g in np.argsort(first):
            key = [float(v) for v in keys[g]]
            opts = self.options
            if self.law_axes:
                assert self.law is not None
                law = self.law.with_params(dict(zip(self.law_axes, key[:n_law], strict=True)))
                opts = {**opts, **law.core_kwargs()}
            plant, delay = self.plant, self.delay_steps
            if self.plant_axes:
                assert plant is not None and plant.shape[0] == 1
                plant = robot_row(plant, dict(zip(self.plant_axes, key[n_law:], strict=True)))
                delay = int(plant[0, 0])
            out.append(Group(opts, np.flatnonzero(inverse.ravel() == g), plant, delay))
        return out


def run_tile(job: TileJob, gains: F64, timings: dict[str, float] | None = None) -> dict[str, F64]:
    """Rollouts of ``gains`` (``(C, 6)``) against the job's scenarios, reduced per cell (the
    variables of :data:`wmr_fast.maps.ROLLOUT_VARS`); adds its seconds to ``timings`` if given."""
    t0 = time.perf_counter()
    job.check_engine()
    cells: dict[str, F64] = {}
    for group in job.groups(gains):
        idx = group.cells
        part = _core.grid_stats(
            job.reference,
            np.ascontiguousarray(gains[idx, :6]),
            job.poses,
            threads=job.threads,
            plant=group.plant,
            **group.options,
        )
        for k, v in part.items():
            cells.setdefault(k, np.empty(gains.shape[0], np.asarray(v).dtype))[idx] = v
    if timings is not None:
        timings["rollouts_s"] = timings.get("rollouts_s", 0.0) + (time.perf_counter() - t0)
    return cells


def linear_cells(job: TileJob, gains: F64) -> dict[str, F64]:
    """The linear verdicts (:data:`wmr_fast.maps.LINEAR_VARS`) for gain rows ``(C, 6)``, in calls
    of at most :data:`LINEAR_ROWS` rows (Ctrl-C is seen between them)."""
    out: dict[str, F64] = {}
    for group in job.groups(gains):
        idx, opts = group.cells, group.options
        rows = gains[idx, :6]
        parts = [
            _core.linear_map(
                job.reference,
                np.ascontiguousarray(rows[a : a + LINEAR_ROWS]),
                **{k: opts[k] for k in ("law", "zeta", "g", "b", "q", "r")},
                threads=job.threads,
                delay_steps=group.delay_steps,
            )
            for a in range(0, rows.shape[0], LINEAR_ROWS)
        ]
        for k in LINEAR_VARS:
            v = np.concatenate([np.asarray(p[k]) for p in parts])
            out.setdefault(k, np.empty(gains.shape[0], v.dtype))[idx] = v
    return out


def grid_values(name: str, values: Any) -> F64:
    """A grid axis: 1-D, non-empty, finite and strictly increasing."""
    a = as_f64(name, values)
    if a.ndim == 0:
        a = a.reshape(1)
    if a.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array of gains, got shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"{name}: the grid is empty")
    steps = np.diff(a)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0))
        raise ValueError(
            f"{name}: must be strictly increasing (sorted, no repeats); "
            f"got {a[i]} then {a[i + 1]} at index {i + 1}"
        )
    return a


def sweep_axes(
    k11: Any, k23: Any, axes: Any, law: Law | None = None
) -> tuple[tuple[str, str], F64, F64]:
    """The two axes of a sweep, ``((name_x, name_y), x, y)``: the positional ``k11, k23`` or
    ``axes``, a mapping (or sequence of pairs) of two gain names to their values."""
    from collections.abc import Mapping

    if axes is None:
        if k11 is None or k23 is None:
            raise TypeError(
                "k11, k23: give both grids, or axes={name: values, name: values} instead"
            )
        return DEFAULT_AXES, grid_values("k11", k11), grid_values("k23", k23)
    if k11 is not None or k23 is not None:
        raise TypeError("axes: give the positional k11, k23 or axes, not both")
    if isinstance(axes, Mapping):
        pairs = list(axes.items())
    elif isinstance(axes, (list, tuple)) and all(
        isinstance(p, (list, tuple)) and len(p) == 2 for p in axes
    ):
        pairs = [tuple(p) for p in axes]
    else:
        raise TypeError(
            f"axes: expected a dict of two gain names to their values, got {type(axes).__name__}"
        )
    if len(pairs) != 2:
        got = ", ".join(repr(p[0]) for p in pairs)
        raise ValueError(f"axes: expected two axes, got {len(pairs)} ({got})")
    names: list[str] = []
    law = Law() if law is None else law
    own = LAW_PARAMETERS[law.name]
    every = GAIN_NAMES + own + tuple(PLANT_AXES)
    available = (
        ", ".join(GAIN_NAMES)
        + (f", the {law.name!r} law's {', '.join(own)}" if own else "")
        + f" and the robot's {', '.join(PLANT_AXES)}"
    )
    for name, _ in pairs:
        if not isinstance(name, str):
            raise TypeError(f"axes: a name must be a str, got {type(name).__name__} {name!r}")
        if name in ALL_LAW_PARAMETERS and name not in own:
            owners = [n for n, ps in LAW_PARAMETERS.items() if name in ps]
            example = f"Law.{owners[0]}()" if hasattr(Law, owners[0]) else f"Law({owners[0]!r})"
            raise ValueError(
                f"axes: {name!r} is a parameter of the {' and '.join(map(repr, owners))} "
                f"law(s), not of {law.name!r}; pass law=... "
                f"(e.g. {example}); the axes available are {available}"
            )
        if name not in every:
            raise ValueError(
                f"axes: unknown name {name!r}{did_you_mean(name, every)}; the axes available "
                f"are {available}"
            )
        if name in names:
            raise ValueError(f"axes: {name!r} given twice; the two axes must be different")
        wheels = set(PLANT_AXES.get(name, ()))
        if any(wheels & set(PLANT_AXES[n]) for n in robot_axes(names)):
            raise ValueError(
                f"axes: {names[0]!r} and {name!r} both set a wheel's scale; map wheel_scale_right "
                "against wheel_scale_left for the two wheels apart"
            )
        names.append(name)
    x, y = (_axis_values(name, values) for name, values in pairs)
    return (names[0], names[1]), x, y


def _axis_values(name: str, values: Any) -> F64:
    """An axis's values, checked for what it names: a robot's delay in whole steps >= 0, its
    scales > 0."""
    a = grid_values(f"axes[{name!r}]", values)
    if name == "delay_steps" and ((a < 0).any() or (a != np.round(a)).any()):
        bad = float(a[(a < 0) | (a != np.round(a))][0])
        raise ValueError(f"axes['delay_steps']: must be whole numbers of steps >= 0, got {bad:g}")
    if name in PLANT_AXES and name != "delay_steps" and (a <= 0).any():
        raise ValueError(f"axes[{name!r}]: a scale must be > 0, got {float(a[a <= 0][0]):g}")
    return a


def _int(name: str, x: Any, lo: int, hi: int) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise TypeError(f"{name}: expected an int, got {type(x).__name__} {x!r}")
    if not lo <= x <= hi:
        raise ValueError(f"{name}: must be in [{lo}, {hi}], got {x}")
    return int(x)


def _spread(init_spread: Any) -> tuple[float, float, float]:
    s = as_f64("init_spread", init_spread)
    if s.shape != (3,):
        raise ValueError(f"init_spread: expected 3 values (along, across, heading), got {s.shape}")
    if (s < 0).any():
        raise ValueError(f"init_spread: must be >= 0, got {s.tolist()}")
    return (float(s[0]), float(s[1]), float(s[2]))


def _reference_state(ref: _core.Reference) -> dict[str, Any]:
    return {
        "kind": ref.kind,
        "params": dict(ref.params),
        "ts": ref.ts,
        "steps": ref.steps,
        "direction": ref.direction,
        "period": ref.period,
        # Where the samples came from (waypoints and their limits, a CSV file), if known.
        "origin": ref.origin,
    }


def _robot_state(robot: _core.Robot | None) -> dict[str, float] | None:
    if robot is None:
        return None
    return {
        "wheel_base": robot.wheel_base,
        "v_max": robot.v_max,
        "w_max": robot.w_max,
        "a_max": robot.a_max,
        "wheel_speed_max": robot.wheel_speed_max,
    }


def _plant_state(plant: Plant | None, spread: PlantSpread | None) -> dict[str, Any] | None:
    if spread is not None:
        return {
            "kind": "spread",
            "delay_steps": list(spread.delay_steps),
            "wheel_base_scale": list(spread.wheel_base_scale),
            "wheel_scale": list(spread.wheel_scale),
        }
    if plant is None:
        return None
    if len(plant) == 1:
        row = plant.table[0]
        return {
            "kind": "fixed",
            "delay_steps": int(row[0]),
            "wheel_base_scale": float(row[1]),
            "wheel_scale": [float(row[2]), float(row[3])],
        }
    return {"kind": "per scenario (the variables delay_steps, wheel_base_scale, wheel_scale)"}


def _sweep_plant(
    plant: Any, spread: Any, reference: _core.Reference, samples: int, seed: int
) -> F64 | None:
    """The core's plant table of a sweep: a fixed Plant (shared or one per scenario) or a
    spread drawn per scenario from ``(seed, sample)``; None for the ideal robot."""
    if spread is None:
        return plant_table(plant, reference, samples)
    if plant is not None:
        raise ValueError("plant_spread: give a plant or a plant_spread, not both")
    if not isinstance(spread, PlantSpread):
        raise TypeError(
            f"plant_spread: expected a wmr_fast.PlantSpread or None, got {type(spread).__name__}"
        )
    # The spread's bounds, low and high: its largest delay and each scale's extremes.
    bounds = np.array(
        [
            [spread.delay_steps[i], spread.wheel_base_scale[i], *(spread.wheel_scale[i],) * 2]
            for i in (0, 1)
        ],
        dtype=np.float64,
    )
    delay_limit(bounds, reference)
    return spread.draw(seed, samples)


def _axes_plant(
    plant: Any,
    spread: Any,
    plant_axes: tuple[str, ...],
    values: tuple[F64, F64],
    names: tuple[str, str],
    reference: _core.Reference,
) -> F64:
    """The one-row plant table a map over the robot starts each cell from: ``plant``'s (one
    fixed robot) or the ideal one, checked with the axes' extremes (a delay below the
    reference's steps; the unit warnings)."""
    if spread is not None:
        raise ValueError(
            f"plant_spread: a map over the robot's {' and '.join(plant_axes)} takes one fixed "
            "plant=Plant(...) for the robot's other parameters, not a spread"
        )
    if isinstance(plant, Plant) and len(plant) != 1:
        raise ValueError(
            "plant: a map over the robot takes one Plant for every scenario, not one per scenario"
        )
    given = plant_table(plant, reference, 1)
    ideal = Plant().table
    base = ideal if given is None else given
    for name in plant_axes:  # an axis and the fixed plant must not both set one parameter
        cols = list(PLANT_AXES[name])
        if (base[0, cols] != ideal[0, cols]).any():
            raise ValueError(
                f"plant: it sets {name.removesuffix('_right').removesuffix('_left')} "
                f"({', '.join(f'{v:g}' for v in base[0, cols])}), which the axis {name!r} "
                "varies; give it once"
            )
    lo = robot_row(base, {n: a[0] for n, a in zip(names, values, strict=True)})
    hi = robot_row(base, {n: a[-1] for n, a in zip(names, values, strict=True)})
    delay_limit(np.vstack([lo, hi]), reference)
    return np.ascontiguousarray(base, dtype=np.float64)


def _fingerprint(inputs: dict[str, Any], arrays: list[F64]) -> str:
    h = hashlib.sha256(json.dumps(inputs, sort_keys=True, default=str).encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@contextlib.contextmanager
def _progress(
    enabled: bool | None, total: int, done: int, label: str = "sweep", unit: str = "tiles"
) -> Iterator[Any]:
    """A rich progress bar on stderr (``None``: when stderr is a terminal); yields ``advance(n=1)``
    or None when off."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(
        TextColumn(label),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(unit),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task(label, total=total, completed=done)
        yield lambda n=1: bar.advance(task, n)


@suggest_keywords
def run_sweep(
    reference: _core.Reference,
    k11: Any = None,
    k23: Any = None,
    *,
    axes: Any = None,
    samples: int = 128,
    seed: int = 0,
    base_gains: Any = None,
    robot: _core.Robot | None = None,
    law: str | Law = "linear",
    init_spread: Any = (0.2, 0.2, 0.5),
    noise: Noise | None = None,
    threads: int | None = None,
    executor: Any = None,
    checkpoint: str | None = None,
    progress: bool | None = None,
    criteria: Criteria | None = None,
    tile_cells: int | None = None,
    resume: bool = True,
    plant: Plant | None = None,
    plant_spread: PlantSpread | None = None,
    effort_weight: float = 0.0,
) -> MapData:
    """A Monte-Carlo stability map over ``(k11, k23)`` or any two gains, as plain arrays
    (:func:`sweep` labels it).

    Parameters
    ----------
    reference
        The reference to track.
    k11, k23
        The grid axes: 1-D, finite, strictly increasing.
    axes
        Instead of ``k11, k23``: two gains and their grids, ``{"k22": values, "k23": values}``
        (names from ``k11 k12 k13 k21 k22 k23``; the first is the map's first dimension). The
        other four gains come from ``base_gains``. A name may also be one of the law's own
        constants (``b``, ``zeta``, ...) or the robot's (:data:`wmr_fast.maps.PLANT_AXES`):
        ``delay_steps`` (whole steps), ``wheel_base_scale``, ``wheel_scale`` (both wheels),
        ``wheel_scale_right``, ``wheel_scale_left``; each cell then runs that robot (the rest
        from ``plant``, one fixed Plant), its linear verdicts take its delay, and the best cell
        is the best choice at its worst robot (:func:`wmr_fast.maps.best_cell`).
    samples
        Scenarios per cell ``S``; every cell runs the same ones (common random numbers).
    seed
        Key of the counter-based scenario streams.
    base_gains
        ``(2, 3)`` gains for the entries not swept; the axes overwrite theirs. Default
        :data:`DEFAULT_BASE_GAINS`: ``k22 = 5`` (``-5`` on a reference driven in reverse), the
        others 0, as ``wmr-fast sweep``.
    robot
        The robot's limits; ``None`` means no limits, as in :func:`wmr_fast.simulate`.
    law
        A law name or :class:`wmr_fast.Law`; ``"scheduled"`` ignores the gains and is refused.
    init_spread
        Half-widths of the uniform initial error (along [m], across [m], heading [rad]) in the
        reference's frame at ``t_0``.
    noise
        Disturbances per scenario (:class:`wmr_fast.Noise`), off by default.
    threads
        Threads per tile (``None``: every core); the map does not depend on it.
    executor
        A ``dask.distributed.Client``: tiles run as tasks on its cluster.
    checkpoint
        A folder for finished tiles; a rerun with the same inputs and folder skips them.
    progress
        A progress bar on stderr: ``None`` when stderr is a terminal, ``True``/``False`` to force.
    criteria
        Convergence and divergence criteria (:class:`wmr_fast.Criteria`).
    tile_cells
        Cells per tile (default: about ``2**24`` robot-steps per tile).
    resume
        With a checkpoint: keep its finished tiles (``False`` starts afresh).
    plant
        A fixed real robot (:class:`wmr_fast.Plant`: delay, wheel-base and wheel-radius
        mismatch), shared by every scenario or one per scenario (``S`` values).
    plant_spread
        A population of robots instead (:class:`wmr_fast.PlantSpread`): each scenario draws its
        own plant from ``(seed, sample)``, the same in every cell. The linear verdicts take the
        largest delay of the plants (the worst case); they do not see the scales.
    effort_weight
        The weight ``w >= 0`` of the effort term in the best cell's score
        (:func:`wmr_fast.maps.best_cell`): among the cells with the largest converged fraction,
        the smallest ``ise_p95 + w * saturated_fraction_mean``. Recorded as the map's
        ``effort_weight`` attribute; it changes no cell.

    Returns
    -------
    MapData
        On the axes (``(k11, k23)`` by default): the variables of
        :data:`wmr_fast.maps.ROLLOUT_VARS` and :data:`wmr_fast.maps.LINEAR_VARS`;
        ``initial_pose (sample, 3)`` (with a plant also
        ``delay_steps (sample,)``, ``wheel_base_scale (sample,)``, ``wheel_scale (sample, 2)``:
        ``simulate(..., plant=Plant(those))`` re-runs any cell), the reference's samples, and
        attributes recording every input. ``.to_dataset()`` labels it, ``.to_netcdf(path)``
        writes it.

    Warns
    -----
    FeasibilityWarning
        When the reference needs more of some limit of ``robot`` than it has
        (:func:`wmr_fast.feasibility`); the sweep goes on.
    """
    t_start = time.perf_counter()
    if not isinstance(reference, _core.Reference):
        raise TypeError(f"reference: expected a wmr_fast.Reference, got {type(reference).__name__}")
    law = Law.coerce(law)
    names, g11, g23 = sweep_axes(k11, k23, axes, law)
    weight = check_effort_weight(effort_weight)
    over = f"({names[0]}, {names[1]})"
    n_samples = _int("samples", samples, 1, 10_000_000)
    law_axes = tuple(n for n in names if n not in GAIN_NAMES and n not in PLANT_AXES)
    plant_axes = tuple(robot_axes(names))
    if not law.uses_gains and any(n in GAIN_NAMES for n in names):
        raise ValueError(
            f"law: {law.name!r} sets its own gains, so a {over} map means nothing; map its own "
            f"parameters {LAW_PARAMETERS[law.name]} instead (axes=...)"
        )
    if base_gains is None:
        base = np.array(DEFAULT_BASE_GAINS)
        base[1, 1] = directed(base[1, 1], reference)
    else:
        base = as_f64("base_gains", base_gains)
    if base.shape != (2, 3):
        raise ValueError(f"base_gains: expected shape (2, 3), got {base.shape}")
    spread = _spread(init_spread)
    threads = check_threads(threads)
    opts = core_options(robot=robot, law=law, criteria=criteria, noise=noise, seed=seed)
    check_units(reference=reference, robot=robot, spread=spread, noise=opts, criteria=opts)
    infeasible = warn_if_infeasible(reference, opts["robot"])
    k22 = g11 if names[0] == "k22" else g23 if names[1] == "k22" else base[1, 1]
    warn_if_wrong_sign(reference, k22, law)
    n_cells = g11.size * g23.size
    steps = reference.steps
    if tile_cells is None:
        tile_cells = max(1, TILE_STEPS // (n_samples * steps))
    tile_cells = min(_int("tile_cells", tile_cells, 1, 2**40), n_cells)
    per_rollout = 7 * 8  # the kernel's per-rollout outputs of one tile, bytes
    need = tile_cells * n_samples * per_rollout + n_cells * 16 * 8
    if need > memory_limit():
        raise ValueError(
            f"samples: a sweep of {n_cells} cells x {n_samples} samples needs about {need} bytes"
            f" per tile, more than the limit of {memory_limit()}"
        )
    if executor is not None and not (hasattr(executor, "submit") and hasattr(executor, "scatter")):
        raise TypeError(
            f"executor: expected a dask.distributed.Client, got {type(executor).__name__}"
        )

    poses = _core.initial_poses(reference, spread, opts["seed"], n_samples)
    table: F64 | None
    if plant_axes:
        table = _axes_plant(plant, plant_spread, plant_axes, (g11, g23), names, reference)
        delays = [a.max() for n, a in zip(names, (g11, g23), strict=True) if n == "delay_steps"]
        lin_delay = int(max([table[0, 0], *delays]))  # the attribute: the largest
    else:
        table = _sweep_plant(plant, plant_spread, reference, n_samples, opts["seed"])
        lin_delay = 0 if table is None else int(table[:, 0].max())
    # A cell's six gains, then the values of the law's parameters and the robot's on the axes.
    extra = (*law_axes, *plant_axes)
    gains = np.tile(np.append(base.reshape(6), np.zeros(len(extra))), (n_cells, 1))
    column = {n: GAIN_NAMES.index(n) if n in GAIN_NAMES else 6 + extra.index(n) for n in names}
    gains[:, column[names[0]]] = np.repeat(g11, g23.size)
    gains[:, column[names[1]]] = np.tile(g23, g11.size)

    inputs = {
        "version": _core.__version__,
        # What the numbers are, not only the version: a checkpoint of other bits is not reused.
        "engine": engine_signature(),
        "reference": _reference_state(reference),
        "robot": _robot_state(robot),
        "law": asdict(law),
        "criteria": asdict(criteria or Criteria()),
        "noise": asdict(noise or Noise()),
        "seed": opts["seed"],
        "samples": n_samples,
        "init_spread": list(spread),
        "base_gains": base.tolist(),
        "plant": _plant_state(plant, plant_spread),
        "linear_delay_steps": lin_delay,
    }
    # The axes' names when not the classic ones (the classic map keeps its fingerprint).
    named = {} if names == DEFAULT_AXES else {"axes": list(names)}
    fp = _fingerprint(
        # The statistics' definition too: a checkpoint of an older definition is not reused.
        {**inputs, **named, "tile_cells": tile_cells, "statistics": STATISTICS},
        [g11, g23, reference.x, reference.y, reference.theta, reference.v, reference.w]
        + ([] if table is None else [table]),
    )
    store = None if checkpoint is None else Checkpoint(checkpoint, fp, resume=resume)

    tiles = [
        (t, t * tile_cells, min((t + 1) * tile_cells, n_cells))
        for t in range(math.ceil(n_cells / tile_cells))
    ]
    results: dict[int, dict[str, F64]] = {}
    if store is not None:
        for t, a, b in tiles:
            got = store.load(t)
            if got is not None and all(k in got and got[k].shape == (b - a,) for k in ROLLOUT_VARS):
                results[t] = {k: got[k] for k in ROLLOUT_VARS}
    pending = [tile for tile in tiles if tile[0] not in results]
    job = TileJob(
        reference=reference,
        poses=poses,
        options=opts,
        threads=threads,
        plant=table,
        delay_steps=lin_delay,
        law=law,
        law_axes=law_axes,
        plant_axes=plant_axes,
        engine=inputs["engine"],
    )

    def finish(t: int, cells: dict[str, F64]) -> None:
        results[t] = cells
        if store is not None:
            store.save_later(t, cells)  # written while the next tile runs

    parts: dict[str, float] = {}  # seconds in the Rust calls, when the tiles run here
    t_roll = time.perf_counter()
    try:
        with _progress(progress, len(tiles), len(tiles) - len(pending)) as advance:
            if executor is None:
                for t, a, b in pending:
                    finish(t, run_tile(job, gains[a:b], parts))
                    if advance:
                        advance()
            else:
                _run_dask(executor, job, gains, pending, fp, finish, advance)
    except BaseException:
        if store is not None:
            store.flush(check=False)  # every finished tile is on disk, even after a Ctrl-C
        raise
    if store is not None:
        store.flush()
    t_done = time.perf_counter()

    cells = {n: np.concatenate([results[t][n] for t, _, _ in tiles]) for n in ROLLOUT_VARS}
    cells.update(linear_cells(job, gains))
    t_lin = time.perf_counter()
    attrs: dict[str, Any] = {k: json.dumps(v) for k, v in inputs.items()}
    attrs.update(
        seed=int(opts["seed"]),
        samples=n_samples,
        steps=steps,
        ts=reference.ts,
        fingerprint=fp,
        title=f"wmr_fast Monte-Carlo stability map over {over}",
        statistics=STATISTICS,
        axes=json.dumps(list(names)),
        effort_weight=weight,
        # For the picture's subtitle: what a map of the same path at another speed differs by.
        reference_speed=float(np.abs(reference.v).max()),
    )
    if infeasible:  # for the map's cautions when it is read later (report, summary.json)
        attrs["infeasible"] = infeasible
    if "delay_steps" in names:
        attrs["linear_delay_comment"] = (
            "the linear verdicts are computed with each cell's delay_steps; they do not see the "
            "wheel-base or wheel-radius scales"
        )
    elif lin_delay:
        worst = (
            " (the largest of the scenarios' delays: the worst case)"
            if (table is not None and table.shape[0] > 1 and (table[:, 0] != lin_delay).any())
            else ""
        )
        attrs["linear_delay_comment"] = (
            f"the linear verdicts are computed with {lin_delay} step(s) of actuation delay{worst};"
            " they do not see the wheel-base or wheel-radius scales"
        )
    attrs["timings"] = json.dumps(
        {
            "setup_s": t_roll - t_start,
            "tiles_s": t_done - t_roll,
            "tiles_run": len(pending),
            "tiles_total": len(tiles),
            "robot_steps": n_cells * n_samples * steps,
            # Those this run computed (the rest came from the checkpoint).
            "robot_steps_run": sum(b - a for _, a, b in pending) * n_samples * steps,
            "analysis_s": t_lin - t_done,
            "sweep_s": t_lin - t_start,
            **parts,
        }
    )
    samples_of = {
        "reference_x": reference.x,
        "reference_y": reference.y,
        "reference_theta": reference.theta,
        "reference_v": reference.v,
        "reference_w": reference.w,
    }
    # On a map over the robot the plant is the cell's (the axes and the "plant" attribute).
    scenario_plant = (
        None if table is None or plant_axes else np.broadcast_to(table, (n_samples, 4)).copy()
    )
    return MapData.from_cells(
        g11, g23, cells, poses, reference.t, samples_of, attrs, plant=scenario_plant, names=names
    )


def _labelled(run: Callable[_P, MapData]) -> Callable[_P, xr.Dataset]:
    @functools.wraps(run)
    def sweep(*args: _P.args, **kwargs: _P.kwargs) -> xr.Dataset:
        return run(*args, **kwargs).to_dataset()

    sweep.__name__ = sweep.__qualname__ = "sweep"
    sig = inspect.signature(run).replace(return_annotation="xr.Dataset")
    sweep.__signature__ = sig  # type: ignore[attr-defined]
    sweep.__doc__ = (
        "A Monte-Carlo stability map over ``(k11, k23)`` (or ``axes=``) as an "
        ":class:`xarray.Dataset`: "
        ":func:`run_sweep` with the same arguments, labelled (see there)."
    )
    return sweep


#: :func:`run_sweep`, returning the labelled :class:`xarray.Dataset`.
sweep = suggest_keywords(_labelled(run_sweep))


def _run_dask(
    client: Any,
    job: TileJob,
    gains: F64,
    pending: list[tuple[int, int, int]],
    fp: str,
    finish: Any,
    advance: Any,
) -> None:
    from dask.distributed import as_completed

    # The job travels inside each task rather than scattered once: a scattered value dies with
    # its worker, while a task's own arguments let the scheduler rerun it anywhere.
    futures = {
        client.submit(run_tile, job, gains[a:b], key=f"wmr-fast-tile-{fp[:16]}-{t}", retries=3): t
        for t, a, b in pending
    }
    try:
        for fut in as_completed(futures):
            finish(futures[fut], fut.result())
            if advance:
                advance()
    except BaseException:
        client.cancel(list(futures))
        raise
