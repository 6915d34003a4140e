"""The labelled map of a sweep's per-cell statistics (reduced in Rust, ``_core.grid_stats``), and
the robustness ranking that picks the best gains."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ._arrays import F64

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["ROLLOUT_VARS", "LINEAR_VARS", "REFERENCE_VARS", "MapData", "best_cell"]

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


_POSE = "initial pose (x [m], y [m], theta [rad]) of each scenario"
_GAIN_ATTRS = {
    "k11": {"units": "1/s", "long_name": "gain k11 (e1 -> v)"},
    "k23": {"units": "1/s", "long_name": "gain k23 (e3 -> w)"},
}
#: The reference's samples kept with a map, and their units.
REFERENCE_VARS: dict[str, str] = {
    "reference_x": "m",
    "reference_y": "m",
    "reference_theta": "rad",
    "reference_v": "m/s",
    "reference_w": "rad/s",
}


@dataclass(frozen=True)
class MapData:
    """A sweep's map as plain NumPy arrays: what :class:`xarray.Dataset` labels, without importing
    xarray (the CLI writes and draws it directly).

    Attributes
    ----------
    k11, k23
        The grid axes.
    cells
        Each per-cell variable on ``(k11, k23)``; ``paper_ok`` as int8 (NetCDF has no bool).
    initial_pose
        ``(sample, 3)``: each scenario's initial pose.
    time, reference
        The reference's sample times and its samples (:data:`REFERENCE_VARS`).
    attrs
        Every input, JSON-encoded where not a number, and the timings.
    """

    k11: F64
    k23: F64
    cells: dict[str, npt.NDArray[Any]]
    initial_pose: F64
    time: F64
    reference: dict[str, F64]
    attrs: dict[str, Any]

    @classmethod
    def from_cells(
        cls,
        k11: F64,
        k23: F64,
        flat: dict[str, npt.NDArray[Any]],
        initial_pose: F64,
        time: F64,
        reference: dict[str, F64],
        attrs: dict[str, Any],
    ) -> MapData:
        """A map from per-cell columns in row-major (``k11``, then ``k23``) order."""
        shape = (k11.size, k23.size)
        cells = {
            name: (a.astype(np.int8) if a.dtype == np.bool_ else a).reshape(shape)
            for name, a in flat.items()
        }
        return cls(k11, k23, cells, initial_pose, time, reference, attrs)

    def __contains__(self, name: object) -> bool:
        return name in self.cells or name in ("k11", "k23", "initial_pose", "time")

    def __getitem__(self, name: str) -> npt.NDArray[Any]:
        fixed = {"k11": self.k11, "k23": self.k23, "initial_pose": self.initial_pose}
        if name in fixed:
            return fixed[name]
        if name == "time":
            return self.time
        return self.cells[name] if name in self.cells else self.reference[name]

    def _long_name(self, name: str) -> str:
        return {**ROLLOUT_VARS, **LINEAR_VARS}.get(name, name)

    def to_dataset(self) -> xr.Dataset:
        """The labelled map: every per-cell variable on ``(k11, k23)``, the scenarios on
        ``(sample, component)``, the reference on ``time``."""
        import xarray as xr

        data_vars: dict[str, Any] = {
            name: (("k11", "k23"), a, {"long_name": self._long_name(name)})
            for name, a in self.cells.items()
        }
        pose = (("sample", "component"), self.initial_pose, {"long_name": _POSE})
        data_vars["initial_pose"] = pose
        for name, units in REFERENCE_VARS.items():
            data_vars[name] = ("time", self.reference[name], {"units": units})
        return xr.Dataset(
            data_vars,
            coords={
                "k11": ("k11", self.k11, _GAIN_ATTRS["k11"]),
                "k23": ("k23", self.k23, _GAIN_ATTRS["k23"]),
                "sample": np.arange(self.initial_pose.shape[0]),
                "component": ["x", "y", "theta"],
                "time": ("time", self.time, {"units": "s"}),
            },
            attrs=self.attrs,
        )

    def to_netcdf(self, path: str | os.PathLike[str]) -> None:
        """Writes the map with netCDF4 as ``to_dataset().to_netcdf(path)`` would (the tests check
        that xarray reads both the same), without importing xarray."""
        import netCDF4

        with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
            sizes = {
                "k11": self.k11.size,
                "k23": self.k23.size,
                "sample": self.initial_pose.shape[0],
                "component": 3,
                "time": self.time.size,
            }
            for dim, size in sizes.items():
                nc.createDimension(dim, size)

            def var(name: str, dims: tuple[str, ...], a: Any, attrs: dict[str, str]) -> None:
                a = np.asarray(a)
                # As xarray: floats get a NaN fill value, integers and strings none.
                fill = np.nan if a.dtype.kind == "f" else None
                v = nc.createVariable(name, a.dtype if a.dtype.kind != "U" else str, dims,
                                      fill_value=fill)  # fmt: skip
                v.setncatts(attrs)
                v[:] = a

            for name, a in self.cells.items():
                var(name, ("k11", "k23"), a, {"long_name": self._long_name(name)})
            var("initial_pose", ("sample", "component"), self.initial_pose, {"long_name": _POSE})
            for name, units in REFERENCE_VARS.items():
                var(name, ("time",), self.reference[name], {"units": units})
            for name in ("k11", "k23"):
                var(name, (name,), self[name], _GAIN_ATTRS[name])
            var("sample", ("sample",), np.arange(sizes["sample"]), {})
            var("component", ("component",), np.array(["x", "y", "theta"]), {})
            var("time", ("time",), self.time, {"units": "s"})
            nc.setncatts(self.attrs)


def best_cell(ds: xr.Dataset | MapData) -> dict[str, float]:
    """The most robust cell of a map.

    Robustness score, lexicographic: the largest ``converged_fraction`` first (the gains that
    bring the most random initial errors home), then among those the smallest ``ise_p95`` (the
    cheapest worst case), then the smallest ``sampled_spectral_radius`` (the largest linear
    margin). Returns the cell's gains and statistics.
    """
    k11, k23 = np.asarray(ds["k11"]), np.asarray(ds["k23"])
    conv = np.asarray(ds["converged_fraction"]).ravel()
    ise = np.asarray(ds["ise_p95"]).ravel()
    has_rho = "sampled_spectral_radius" in ds
    rho = np.asarray(ds["sampled_spectral_radius"]).ravel() if has_rho else None
    keys = [np.nan_to_num(rho, nan=np.inf)] if rho is not None else []
    order = np.lexsort((*keys, ise, -conv))  # last key is the primary one
    i, j = np.unravel_index(int(order[0]), (k11.size, k23.size))
    out = {"k11": float(k11[i]), "k23": float(k23[j])}
    for name in (*ROLLOUT_VARS, *LINEAR_VARS):
        if name in ds:
            out[name] = float(np.asarray(ds[name])[i, j])
    return out
