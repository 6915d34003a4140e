"""How far the real robot may stray from the one the gains were chosen for: a map over
``(delay_steps, wheel_base_scale)`` with the gains fixed (a map over the robot, ``docs/MODEL.md``),
and, for each delay, the wheel bases for which every scenario converges.

``wmr-fast tune`` runs it on its held-out scenarios after the search (``margins.png`` and
``tuned.json``'s ``margins``); by hand it is the sweep of README's "Margins" step."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._arrays import F64, as_f64
from ._keywords import suggest_keywords
from .config import Criteria, Law, Noise
from .maps import MapData, axis_names
from .plant import Plant, PlantSpread
from .sweep import run_sweep

__all__ = ["margin_axes", "margins", "margins_lines", "margins_record"]

#: Delays past the largest one the gains were chosen for, and the least half-width of the wheel
#: bases (a fraction of the controller's ``L``); the wheel bases span twice the chosen spread.
EXTRA_DELAYS = 3
LEAST_HALF_WIDTH = 0.1
WHEEL_BASES = 5


def margin_axes(
    plant: Plant | None, plant_spread: PlantSpread | None, steps: int
) -> dict[str, F64]:
    """The margins map's axes around the robot(s) the gains were chosen for: every delay from 0
    to the largest one plus :data:`EXTRA_DELAYS` (below the reference's ``steps``), and
    :data:`WHEEL_BASES` wheel-base scales over ``1 ± h``, ``h`` twice the largest deviation
    chosen for and at least :data:`LEAST_HALF_WIDTH`."""
    delays, scales = [0], [1.0]
    if plant is not None:
        delays += [int(d) for d in plant.table[:, 0]]
        scales += [float(s) for s in plant.table[:, 1]]
    if plant_spread is not None:
        delays += list(plant_spread.delay_steps)
        scales += list(plant_spread.wheel_base_scale)
    top = min(max(delays) + EXTRA_DELAYS, steps - 1)
    half = max(LEAST_HALF_WIDTH, 2 * max(abs(s - 1.0) for s in scales))
    return {
        "delay_steps": np.arange(top + 1, dtype=float),
        "wheel_base_scale": np.linspace(1.0 - half, 1.0 + half, WHEEL_BASES),
    }


def _base_plant(plant: Plant | None, plant_spread: PlantSpread | None) -> Plant | None:
    """The margins map's fixed plant: the wheels' scales chosen for (a spread's midpoints; the
    nominal wheels for a plant of one robot per rollout), the delay and wheel base left to the
    axes."""
    if plant is not None and len(plant) == 1:
        scale = (float(plant.table[0, 2]), float(plant.table[0, 3]))
    elif plant_spread is not None:
        lo, hi = plant_spread.wheel_scale
        scale = ((lo + hi) / 2, (lo + hi) / 2)
    else:
        scale = (1.0, 1.0)
    return None if scale == (1.0, 1.0) else Plant(wheel_scale=scale)


@suggest_keywords
def margins(
    reference: _core.Reference,
    gains: Any,
    *,
    law: str | Law = "linear",
    robot: _core.Robot | None = None,
    plant: Plant | None = None,
    plant_spread: PlantSpread | None = None,
    noise: Noise | None = None,
    criteria: Criteria | None = None,
    init_spread: Any = (0.2, 0.2, 0.5),
    samples: int = 1024,
    seed: int = 1,
    threads: int | None = None,
) -> MapData:
    """The map over ``(delay_steps, wheel_base_scale)`` of fixed ``gains`` (``(2, 3)``; a peer
    law's constants come with ``law``) around the robot they were chosen for (``plant`` or
    ``plant_spread``, as given to :func:`~wmr_fast.tune`; axes from :func:`margin_axes`).

    Each cell runs one robot on the same ``samples`` scenarios (by default 1024 from seed 1, the
    held-out scenarios of :func:`~wmr_fast.tune`); the wheels' scales stay at the ones chosen
    for (a spread's midpoints). :func:`margins_lines` reads it."""
    axes = margin_axes(plant, plant_spread, reference.steps)
    k = as_f64("gains", gains)
    if k.shape != (2, 3):
        raise ValueError(f"gains: expected shape (2, 3), got {k.shape}")
    return run_sweep(
        reference, axes=axes, base_gains=k, law=law, robot=robot,
        plant=_base_plant(plant, plant_spread), noise=noise, criteria=criteria,
        init_spread=init_spread, samples=samples, seed=seed, threads=threads, progress=False,
    )  # fmt: skip


def margins_lines(ds: MapData) -> list[str]:
    """Per delay of a :func:`margins` map, the wheel-base scales at which every scenario
    converges (a range where they are consecutive on the axis), or "none"."""
    conv = np.asarray(ds["converged_fraction"])
    if axis_names(ds) != ("delay_steps", "wheel_base_scale"):
        conv = conv.T
    delays = np.asarray(ds["delay_steps"])
    scales = np.asarray(ds["wheel_base_scale"])
    out = []
    for i, d in enumerate(delays):
        held = np.nonzero(conv[i] == 1.0)[0]
        if held.size == 0:
            text = "none"
        elif held.size == scales.size:
            text = f"every wheel base from ×{scales[0]:.3g} to ×{scales[-1]:.3g}"
        elif held[-1] - held[0] + 1 == held.size and held.size > 1:
            text = f"wheel base ×{scales[held[0]]:.3g} to ×{scales[held[-1]]:.3g}"
        else:
            text = "wheel base " + ", ".join(f"×{s:.3g}" for s in scales[held])
        out.append(f"delay {int(d)} step{'' if d == 1 else 's'}: {text}")
    return out


def margins_record(ds: MapData) -> dict[str, Any]:
    """A :func:`margins` map as JSON-ready values (``tuned.json``'s and ``compare.json``'s
    ``margins``): its axes, the converged fraction per (delay, wheel base) and
    :func:`margins_lines`."""
    return {
        "delay_steps": np.asarray(ds["delay_steps"]).tolist(),
        "wheel_base_scale": np.asarray(ds["wheel_base_scale"]).tolist(),
        "converged_fraction": np.asarray(ds["converged_fraction"]).tolist(),
        "every_scenario_converges": margins_lines(ds),
    }
