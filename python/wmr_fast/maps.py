"""Reductions of a tile's rollouts into per-cell statistics, the labelled map, and the robustness
ranking that picks the best gains."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ._arrays import F64

__all__ = ["ROLLOUT_VARS", "LINEAR_VARS", "reduce_tile", "to_dataset", "best_cell"]

#: Per-cell statistics of the nonlinear rollouts (SPEC §8).
ROLLOUT_VARS: dict[str, str] = {
    "converged_fraction": "fraction of scenarios that converged",
    "diverged_fraction": "fraction of scenarios that diverged",
    "ise_median": "median ISE [m^2 s] (inf counts a diverged scenario)",
    "ise_p95": "95th percentile ISE [m^2 s]",
    "final_error_median": "median final position error hypot(e1, e2) [m] (inf if diverged)",
    "final_error_p95": "95th percentile final position error [m]",
    "final_heading_error_median": "median |e3| at the end [rad] (inf if diverged)",
    "settling_time_median": "median settling time [s] (inf: never settled)",
    "settling_time_p95": "95th percentile settling time [s]",
    "saturated_fraction_mean": "mean fraction of steps with a limit active",
}

#: Linear verdicts for the same gains (see wmr_fast.analysis).
LINEAR_VARS: dict[str, str] = {
    "frozen_max_real": "largest real part of the frozen-time closed-loop poles [1/s]",
    "sampled_spectral_radius": "spectral radius of the sampled loop's transition over the run",
    "floquet_radius": "largest Floquet multiplier modulus (continuous time; NaN: not periodic)",
    "paper_ok": "the paper's k11 rule (eqs. 15-17, k23 taken as 0) holds at every sample",
}


def _quantiles(a: F64, qs: tuple[float, ...]) -> F64:
    # An order statistic, not an interpolation: inf (diverged) stays inf and never becomes NaN.
    return np.quantile(a, qs, axis=1, method="inverted_cdf")


def reduce_tile(out: dict[str, Any], cells: int, samples: int) -> dict[str, F64]:
    """Per-cell statistics from the per-rollout results of a grid tile (cell-major)."""
    div = out["diverged"].reshape(cells, samples)
    conv = out["converged"].reshape(cells, samples)
    fe = out["final_error"].reshape(cells, samples, 3)
    pos = np.where(div, np.inf, np.hypot(fe[..., 0], fe[..., 1]))
    head = np.where(div, np.inf, np.abs(fe[..., 2]))
    ise_q = _quantiles(out["ise"].reshape(cells, samples), (0.5, 0.95))
    fe_q = _quantiles(pos, (0.5, 0.95))
    st_q = _quantiles(out["settling_time"].reshape(cells, samples), (0.5, 0.95))
    return {
        "converged_fraction": conv.mean(axis=1),
        "diverged_fraction": div.mean(axis=1),
        "ise_median": ise_q[0],
        "ise_p95": ise_q[1],
        "final_error_median": fe_q[0],
        "final_error_p95": fe_q[1],
        "final_heading_error_median": _quantiles(head, (0.5,))[0],
        "settling_time_median": st_q[0],
        "settling_time_p95": st_q[1],
        "saturated_fraction_mean": out["saturated_fraction"].reshape(cells, samples).mean(axis=1),
    }


def to_dataset(
    k11: F64,
    k23: F64,
    cells: dict[str, F64],
    initial_pose: F64,
    attrs: dict[str, Any],
) -> xr.Dataset:
    """The labelled map: every per-cell variable on ``(k11, k23)``, the scenarios on
    ``(sample, component)``."""
    shape = (k11.size, k23.size)
    descr = {**ROLLOUT_VARS, **LINEAR_VARS}
    data_vars: dict[str, Any] = {}
    for name, flat in cells.items():
        arr = flat.reshape(shape)
        if arr.dtype == np.bool_:
            arr = arr.astype(np.int8)  # NetCDF has no bool
        data_vars[name] = (("k11", "k23"), arr, {"long_name": descr.get(name, name)})
    data_vars["initial_pose"] = (
        ("sample", "component"),
        initial_pose,
        {"long_name": "initial pose (x [m], y [m], theta [rad]) of each scenario"},
    )
    return xr.Dataset(
        data_vars,
        coords={
            "k11": ("k11", k11, {"units": "1/s", "long_name": "gain k11 (e1 -> v)"}),
            "k23": ("k23", k23, {"units": "1/s", "long_name": "gain k23 (e3 -> w)"}),
            "sample": np.arange(initial_pose.shape[0]),
            "component": ["x", "y", "theta"],
        },
        attrs=attrs,
    )


def best_cell(ds: xr.Dataset) -> dict[str, float]:
    """The most robust cell of a map.

    Robustness score, lexicographic: the largest ``converged_fraction`` first (the gains that
    bring the most random initial errors home), then among those the smallest ``ise_p95`` (the
    cheapest worst case), then the smallest ``sampled_spectral_radius`` (the largest linear
    margin). Returns the cell's gains and statistics.
    """
    conv = ds["converged_fraction"].values.ravel()
    ise = ds["ise_p95"].values.ravel()
    rho = ds["sampled_spectral_radius"].values.ravel() if "sampled_spectral_radius" in ds else None
    keys = [np.nan_to_num(rho, nan=np.inf)] if rho is not None else []
    order = np.lexsort((*keys, ise, -conv))  # last key is the primary one
    i, j = np.unravel_index(int(order[0]), (ds.sizes["k11"], ds.sizes["k23"]))
    cell = ds.isel(k11=int(i), k23=int(j))
    out = {"k11": float(cell["k11"]), "k23": float(cell["k23"])}
    for name in (*ROLLOUT_VARS, *LINEAR_VARS):
        if name in cell:
            out[name] = float(cell[name])
    return out
