"""The labelled map of a sweep's per-cell statistics (reduced in Rust, ``_core.grid_stats``), and
the robustness ranking that picks the best gains."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ._arrays import F64
from ._format import percent

if TYPE_CHECKING:
    import xarray as xr

    from .config import Law

__all__ = [
    "ROLLOUT_VARS",
    "LINEAR_VARS",
    "REFERENCE_VARS",
    "PLANT_VARS",
    "STATISTICS",
    "MapData",
    "GAIN_NAMES",
    "LAW_PARAMETERS",
    "PLANT_AXES",
    "axis_names",
    "best_cell",
    "best_cell_warnings",
    "best_gains",
    "best_law",
    "cell_plant",
    "feasibility_caution",
    "holds_for",
    "holds_text",
    "ranked_cells",
    "robot_axes",
    "robot_row",
    "score_order",
]

#: The gains a map's axes may name, in the order of a flattened ``K``
#: (``[[k11, k12, k13], [k21, k22, k23]]``).
GAIN_NAMES = ("k11", "k12", "k13", "k21", "k22", "k23")
#: The laws' own parameters a map's axes may name (each law's: ``config.LAW_PARAMETERS``).
LAW_PARAMETERS = ("b", "zeta", "g", "q1", "q2", "q3", "r1", "r2")
#: The robot's parameters a map's axes may name (docs/MODEL.md, "The real robot"), each with the
#: columns of the plant table ``[delay_steps, wheel_base_scale, s_R, s_L]`` it sets.
PLANT_AXES: dict[str, tuple[int, ...]] = {
    "delay_steps": (0,),
    "wheel_base_scale": (1,),
    "wheel_scale": (2, 3),
    "wheel_scale_right": (2,),
    "wheel_scale_left": (3,),
}
#: The classic map's axes (the positional ``sweep(reference, k11, k23)``).
DEFAULT_AXES = ("k11", "k23")

#: Per-cell statistics of the nonlinear rollouts over the cell's scenarios. Medians are
#: ``numpy.median`` and 95th percentiles ``numpy.quantile(..., 0.95)`` (NumPy's default, linear
#: method), to the bit; a diverged scenario counts as ``inf`` (:data:`STATISTICS`).
ROLLOUT_VARS: dict[str, str] = {
    "converged_fraction": "fraction of scenarios that converged",
    "diverged_fraction": "fraction of scenarios that diverged",
    "ise_median": "median ISE [m^2 s] (a diverged scenario counts as inf)",
    "ise_p95": "95th percentile ISE [m^2 s] (a diverged scenario counts as inf)",
    "final_error_median": "median final position error hypot(e1, e2) [m] (inf if diverged)",
    "final_error_p95": "95th percentile final position error [m] (inf if diverged)",
    "final_heading_error_median": "median |e3| at the end [rad] (inf if diverged)",
    "settling_time_median": "median settling time [s] (inf: never settled)",
    "settling_time_p95": "95th percentile settling time [s] (inf: never settled)",
    "saturated_fraction_mean": "mean fraction of steps with a limit active",
}

#: How the order statistics of :data:`ROLLOUT_VARS` are computed (also a NetCDF attribute of
#: each of them, and of the map).
STATISTICS = (
    "medians: numpy.median over the cell's scenarios; p95: numpy.quantile(x, 0.95) with NumPy's "
    "default linear method; both to the bit. A diverged scenario (or one that never settled) "
    "counts as inf, and a statistic that interpolates into an inf with a positive weight is inf "
    "(NumPy's own arithmetic gives nan there, from inf - inf); with a zero weight it is the "
    "finite lower value."
)
_METHOD = {
    n: ("numpy.median" if n.endswith("_median") else "numpy.quantile(x, 0.95), method linear")
    for n in ROLLOUT_VARS
    if n.endswith(("_median", "_p95"))
}

#: Linear verdicts for the same gains (see wmr_fast.analysis).
LINEAR_VARS: dict[str, str] = {
    "frozen_max_real": "largest real part of the frozen-time closed-loop poles [1/s]",
    "sampled_spectral_radius": "spectral radius of the sampled loop's transition over the run",
    "floquet_radius": "largest Floquet multiplier modulus (continuous time; NaN: not periodic)",
    "paper_ok": "the paper's k11 rule (eqs. 15-17, k23 taken as 0) holds at every sample",
}


_DESCR = {**ROLLOUT_VARS, **LINEAR_VARS}
_POSE = "initial pose (x [m], y [m], theta [rad]) of each scenario"
#: The plant of each scenario (docs/MODEL.md, "The real robot"), stored with a map made with a
#: plant or a spread.
PLANT_VARS: dict[str, str] = {
    "delay_steps": "actuation delay of each scenario's robot [control steps]",
    "wheel_base_scale": "real wheel base / the controller's wheel base, per scenario",
    "wheel_scale": "each wheel's ground speed / its command (right, left), per scenario",
}
#: Units and meaning of each gain (v = k11 e1 + k12 e2 + k13 e3, w = k21 e1 + k22 e2 + k23 e3;
#: e1, e2 in m, e3 in rad, v in m/s, w in rad/s).
_GAIN_ATTRS = {
    "k11": {"units": "1/s", "long_name": "gain k11 (e1 -> v)"},
    "k12": {"units": "1/s", "long_name": "gain k12 (e2 -> v)"},
    "k13": {"units": "m/s", "long_name": "gain k13 (e3 -> v)"},
    "k21": {"units": "1/(m s)", "long_name": "gain k21 (e1 -> w)"},
    "k22": {"units": "1/(m s)", "long_name": "gain k22 (e2 -> w)"},
    "k23": {"units": "1/s", "long_name": "gain k23 (e3 -> w)"},
    # The laws' own parameters (docs/MODEL.md, "The control laws").
    "b": {"units": "rad^2/m^2", "long_name": "RAMSETE's b"},
    "zeta": {"units": "1", "long_name": "damping zeta"},
    "g": {"units": "1/m^2", "long_name": "the scheduled law's g"},
    "q1": {"units": "m", "long_name": "tolerated along-track error q1"},
    "q2": {"units": "m", "long_name": "tolerated cross-track error q2"},
    "q3": {"units": "rad", "long_name": "tolerated heading error q3"},
    "r1": {"units": "m/s", "long_name": "tolerated speed effort r1"},
    "r2": {"units": "rad/s", "long_name": "tolerated turn-rate effort r2"},
    # The robot's (PLANT_AXES): not a choice, what the gains must survive.
    "delay_steps": {"units": "steps", "long_name": "actuation delay [control steps]"},
    "wheel_base_scale": {"units": "1", "long_name": "real wheel base / the controller's"},
    "wheel_scale": {"units": "1", "long_name": "both wheels' ground speed / command"},
    "wheel_scale_right": {"units": "1", "long_name": "right wheel's ground speed / command"},
    "wheel_scale_left": {"units": "1", "long_name": "left wheel's ground speed / command"},
}


def gain_unit(name: str) -> str:
    """The unit of gain or law parameter ``name`` (``"1/s"`` for k11; ``""`` for a pure
    number, whose CF unit is ``"1"``)."""
    unit = _GAIN_ATTRS.get(name, {}).get("units", "")
    return "" if unit == "1" else unit


#: The reference's samples kept with a map, and their units.
REFERENCE_VARS: dict[str, str] = {
    "reference_x": "m",
    "reference_y": "m",
    "reference_theta": "rad",
    "reference_v": "m/s",
    "reference_w": "rad/s",
}


def _plain(v: Any) -> Any:
    """A NetCDF attribute as a Python value (NumPy scalars to int/float)."""
    if isinstance(v, np.generic):
        return v.item()
    return v


def _cell_attrs(name: str) -> dict[str, str]:
    attrs = {"long_name": _DESCR.get(name, name)}
    if name in _METHOD:
        attrs["statistic"] = _METHOD[name]
        attrs["comment"] = STATISTICS
    return attrs


@dataclass(frozen=True)
class MapData:
    """A sweep's map as plain NumPy arrays: what :class:`xarray.Dataset` labels, without importing
    xarray (the CLI writes and draws it directly).

    Attributes
    ----------
    x, y
        The grid axes (the first and second dimension of every per-cell variable).
    cells
        Each per-cell variable on ``names``; ``paper_ok`` as int8 (NetCDF has no bool).
    initial_pose
        ``(sample, 3)``: each scenario's initial pose.
    time, reference
        The reference's sample times and its samples (:data:`REFERENCE_VARS`).
    attrs
        Every input, JSON-encoded where not a number, and the timings.
    plant
        ``(sample, 4)``: each scenario's plant ``[delay_steps, wheel_base_scale, s_R, s_L]``
        (:attr:`wmr_fast.Plant.table`), or None for the ideal robot; stored as the variables of
        :data:`PLANT_VARS`.
    names
        The axes' names: two of :data:`GAIN_NAMES`, the law's :data:`LAW_PARAMETERS` and the
        robot's :data:`PLANT_AXES` (default ``("k11", "k23")``), the names of the dimensions and
        coordinates. On a map over the robot ``plant`` is None: the cell's robot is the
        ``plant`` attribute with the axes' values (:func:`cell_plant`).
    """

    x: F64
    y: F64
    cells: dict[str, npt.NDArray[Any]]
    initial_pose: F64
    time: F64
    reference: dict[str, F64]
    attrs: dict[str, Any]
    plant: F64 | None = None
    names: tuple[str, str] = DEFAULT_AXES

    @classmethod
    def from_cells(
        cls,
        x: F64,
        y: F64,
        flat: dict[str, npt.NDArray[Any]],
        initial_pose: F64,
        time: F64,
        reference: dict[str, F64],
        attrs: dict[str, Any],
        plant: F64 | None = None,
        names: tuple[str, str] = DEFAULT_AXES,
    ) -> MapData:
        """A map from per-cell columns in row-major (``x``, then ``y``) order."""
        shape = (x.size, y.size)
        cells = {
            name: (a.astype(np.int8) if a.dtype == np.bool_ else a).reshape(shape)
            for name, a in flat.items()
        }
        return cls(x, y, cells, initial_pose, time, reference, attrs, plant, names)

    def _variables(self) -> list[tuple[str, tuple[str, ...], npt.NDArray[Any], dict[str, str]]]:
        """Every variable as ``(name, dims, values, attrs)``: the data, then the coordinates (the
        variables named as their one dimension), in the order xarray writes them."""
        s = self.initial_pose.shape[0]
        xn, yn = self.names
        plant: list[tuple[str, tuple[str, ...], npt.NDArray[Any], dict[str, str]]] = []
        if self.plant is not None:
            p = self.plant
            plant = [
                ("delay_steps", ("sample",), p[:, 0].astype(np.int64),
                 {"long_name": PLANT_VARS["delay_steps"], "units": "1"}),
                ("wheel_base_scale", ("sample",), p[:, 1].copy(),
                 {"long_name": PLANT_VARS["wheel_base_scale"], "units": "1"}),
                ("wheel_scale", ("sample", "wheel"), p[:, 2:].copy(),
                 {"long_name": PLANT_VARS["wheel_scale"], "units": "1"}),
            ]  # fmt: skip
        wheel: list[tuple[str, tuple[str, ...], npt.NDArray[Any], dict[str, str]]]
        wheel = [("wheel", ("wheel",), np.array(["right", "left"]), {})] if plant else []
        return [
            *((n, self.names, a, _cell_attrs(n)) for n, a in self.cells.items()),
            ("initial_pose", ("sample", "component"), self.initial_pose, {"long_name": _POSE}),
            *plant,
            *((n, ("time",), self.reference[n], {"units": u}) for n, u in REFERENCE_VARS.items()),
            (xn, (xn,), self.x, _GAIN_ATTRS[xn]),
            (yn, (yn,), self.y, _GAIN_ATTRS[yn]),
            ("sample", ("sample",), np.arange(s), {}),
            ("component", ("component",), np.array(["x", "y", "theta"]), {}),
            ("time", ("time",), self.time, {"units": "s"}),
            *wheel,
        ]

    def __contains__(self, name: object) -> bool:
        return any(name == v[0] for v in self._variables())

    def __getitem__(self, name: str) -> npt.NDArray[Any]:
        for v in self._variables():
            if v[0] == name:
                return v[2]
        raise KeyError(name)

    def to_dataset(self) -> xr.Dataset:
        """The labelled map: every per-cell variable on the axes (``(k11, k23)`` by default), the
        scenarios on ``(sample, component)``, the reference on ``time``."""
        import xarray as xr

        data_vars: dict[str, Any] = {}
        coords: dict[str, Any] = {}
        for name, dims, a, attrs in self._variables():
            (coords if dims == (name,) else data_vars)[name] = (dims, a, attrs)
        return xr.Dataset(data_vars, coords=coords, attrs=self.attrs)

    @classmethod
    def from_netcdf(cls, path: str | os.PathLike[str]) -> MapData:
        """A map written by :meth:`to_netcdf` (or ``wmr-fast sweep``), read back without xarray."""
        import netCDF4

        with netCDF4.Dataset(path, "r") as nc:
            nc.set_auto_mask(False)

            def arr(name: str) -> npt.NDArray[Any]:
                return np.asarray(nc.variables[name][:])

            cells = {n: arr(n) for n in (*ROLLOUT_VARS, *LINEAR_VARS) if n in nc.variables}
            attrs = {k: _plain(nc.getncattr(k)) for k in nc.ncattrs()}
            plant = _plant_columns(arr) if all(n in nc.variables for n in PLANT_VARS) else None
            xn, yn = (str(d) for d in nc.variables["converged_fraction"].dimensions)
            return cls(
                arr(xn),
                arr(yn),
                cells,
                arr("initial_pose"),
                arr("time"),
                {n: arr(n) for n in REFERENCE_VARS if n in nc.variables},
                attrs,
                plant,
                (xn, yn),
            )

    def to_netcdf(self, path: str | os.PathLike[str]) -> None:
        """Writes the map with netCDF4 as ``to_dataset().to_netcdf(path)`` would (the tests check
        that xarray reads both the same), without importing xarray."""
        import netCDF4

        with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
            variables = self._variables()
            for _, dims, a, _ in variables:
                for dim, size in zip(dims, a.shape, strict=True):
                    if dim not in nc.dimensions:
                        nc.createDimension(dim, size)
            for name, dims, a, attrs in variables:
                # As xarray: floats get a NaN fill value, integers and strings none.
                fill = np.nan if a.dtype.kind == "f" else None
                v = nc.createVariable(name, str if a.dtype.kind == "U" else a.dtype, dims,
                                      fill_value=fill)  # fmt: skip
                v.setncatts(attrs)
                v[:] = a
            nc.setncatts(self.attrs)


def _plant_columns(get: Any) -> F64:
    """The ``(sample, 4)`` plant table from a map's :data:`PLANT_VARS` (``get(name)``)."""
    return np.column_stack(
        [np.asarray(get("delay_steps"), dtype=np.float64), np.asarray(get("wheel_base_scale")),
         np.asarray(get("wheel_scale"))]
    )  # fmt: skip


def robot_axes(names: Any) -> list[str]:
    """Those of ``names`` (a map's axes) that are the robot's (:data:`PLANT_AXES`), in order."""
    return [n for n in names if n in PLANT_AXES]


def robot_row(base: F64, values: Mapping[str, float]) -> F64:
    """A copy of the one-row plant table ``base`` with the columns of each robot axis in
    ``values`` (names of :data:`PLANT_AXES`; other names are ignored) set to its value."""
    row = np.array(base, dtype=np.float64, copy=True)
    for name, value in values.items():
        if name in PLANT_AXES:
            row[0, list(PLANT_AXES[name])] = float(value)
    return row


def axis_names(ds: xr.Dataset | MapData) -> tuple[str, str]:
    """The names of a map's two axes (its per-cell variables' dimensions)."""
    if isinstance(ds, MapData):
        return ds.names
    dims = tuple(str(d) for d in ds["converged_fraction"].dims)
    return (dims[0], dims[1])


def effort_weight_of(ds: xr.Dataset | MapData | Mapping[str, Any]) -> float:
    """The effort weight a map was made with (its ``effort_weight`` attribute; 0 without, as
    for a plain mapping of statistics)."""
    v = getattr(ds, "attrs", {}).get("effort_weight", 0.0)
    return float(v)


def scores(ds: xr.Dataset | MapData | Mapping[str, Any], effort_weight: float | None = None) -> F64:
    """The secondary score of every cell, flattened row-major: ``ise_p95 + effort_weight *
    saturated_fraction_mean`` (just ``ise_p95`` for a weight of 0). ``ds`` may also be a
    mapping of those variables (a table's rows), with ``effort_weight`` given."""
    w = effort_weight_of(ds) if effort_weight is None else check_effort_weight(effort_weight)
    ise: F64 = np.asarray(ds["ise_p95"], dtype=float).ravel()
    if w == 0.0:
        return ise
    effort: F64 = np.asarray(ds["saturated_fraction_mean"], dtype=float).ravel()
    score: F64 = ise + w * effort
    return score


def check_effort_weight(effort_weight: Any) -> float:
    """A finite weight >= 0, or a ValueError/TypeError naming ``effort_weight``."""
    if isinstance(effort_weight, bool) or not isinstance(
        effort_weight, (int, float, np.integer, np.floating)
    ):
        raise TypeError(
            f"effort_weight: expected a number, got {type(effort_weight).__name__} "
            f"{effort_weight!r}"
        )
    w = float(effort_weight)
    if not (np.isfinite(w) and w >= 0):
        raise ValueError(f"effort_weight: must be finite and >= 0, got {effort_weight!r}")
    return w


def score_order(
    ds: xr.Dataset | MapData | Mapping[str, Any], effort_weight: float | None = None
) -> npt.NDArray[Any]:
    """Flat cell indices from the best to the worst by the robustness score of
    :func:`best_cell`."""
    conv = np.asarray(ds["converged_fraction"]).ravel()
    score = scores(ds, effort_weight)
    has_rho = "sampled_spectral_radius" in ds
    rho = np.asarray(ds["sampled_spectral_radius"]).ravel() if has_rho else None
    keys = [np.nan_to_num(rho, nan=np.inf)] if rho is not None else []
    return np.lexsort((*keys, score, -conv))  # last key is the primary one


def score_text(effort_weight: float) -> str:
    """The score of :func:`best_cell`, in words (what ``summary.json`` records)."""
    if effort_weight == 0.0:
        return (
            "lexicographic: max converged_fraction, then min ise_p95, then min "
            "sampled_spectral_radius"
        )
    return (
        "lexicographic: max converged_fraction, then min ise_p95 + "
        f"{effort_weight:g} * saturated_fraction_mean, then min sampled_spectral_radius"
    )


def ranked_cells(
    ds: xr.Dataset | MapData, effort_weight: float | None = None
) -> npt.NDArray[np.int64]:
    """Flat cell indices, the best first: :func:`score_order`'s on a map of choices; on a map
    over the robot (:data:`PLANT_AXES`) one cell per value of the other axis, its worst robot,
    ordered as those worst cells rank (a map of two robot axes: every cell, the worst first)."""
    xn, yn = axis_names(ds)
    order = score_order(ds, effort_weight)
    robot = [n in PLANT_AXES for n in (xn, yn)]  # per axis
    if not any(robot):
        return np.asarray(order, dtype=np.int64)
    if all(robot):
        return np.asarray(order[::-1], dtype=np.int64)
    # Each choice is as good as its worst robot; the choices ranked by those.
    shape = (np.asarray(ds[xn]).size, np.asarray(ds[yn]).size)
    rank = np.empty(order.size, np.int64)
    rank[order] = np.arange(order.size)
    worst = rank.reshape(shape).max(axis=0 if robot[0] else 1)
    return np.asarray(order[np.sort(worst)], dtype=np.int64)


def cell_plant(ds: xr.Dataset | MapData, best: Mapping[str, float]) -> F64 | None:
    """The plant table a cell ran with: on a map over the robot, one row, the map's fixed plant
    (or the ideal robot) with the cell's values of the robot's axes; otherwise the map's
    scenarios' ``(sample, 4)`` plants, or None for the ideal robot."""
    from .plant import Plant

    names = axis_names(ds)
    if not robot_axes(names):
        if isinstance(ds, MapData):
            return ds.plant
        return _plant_columns(ds.__getitem__) if "delay_steps" in ds else None
    plant = map_attr(ds.attrs, "plant")
    fixed = isinstance(plant, dict) and plant.get("kind") == "fixed"
    base = (
        Plant(
            delay_steps=plant["delay_steps"],
            wheel_base_scale=plant["wheel_base_scale"],
            wheel_scale=tuple(plant["wheel_scale"]),
        )
        if fixed
        else Plant()
    )
    return robot_row(base.table, {n: best[n] for n in robot_axes(names)})


def best_law(ds: xr.Dataset | MapData, best: Mapping[str, float]) -> Law:
    """The best cell's law: the map's, with the cell's values of any of its own constants on
    the axes (RAMSETE's ``b`` and ``zeta``, ...)."""
    from .config import Law as _Law

    law = _Law(**map_attr(ds.attrs, "law"))
    return law.with_params({n: float(best[n]) for n in axis_names(ds) if n in law.params()})


def holds_for(ds: xr.Dataset | MapData, best: Mapping[str, float]) -> list[dict[str, float]] | None:
    """On a map over the robot (:data:`PLANT_AXES`), the robots for which the best cell's choice
    (its value of the other axis; the map's fixed gains when both axes are the robot's)
    converges in every scenario, each as its values of the robot's axes; None on a map of
    choices."""
    xn, yn = axis_names(ds)
    robot = robot_axes((xn, yn))
    if not robot:
        return None
    x, y = np.asarray(ds[xn]), np.asarray(ds[yn])
    conv = np.asarray(ds["converged_fraction"])
    out = []
    for i, j in zip(*np.nonzero(conv == 1.0), strict=True):
        cell = {xn: float(x[i]), yn: float(y[j])}
        if all(cell[n] == float(best[n]) for n in (xn, yn) if n not in PLANT_AXES):
            out.append({n: cell[n] for n in robot})
    return out


def holds_text(ds: xr.Dataset | MapData, best: Mapping[str, float]) -> str | None:
    """:func:`holds_for` in words (what the command line prints), or None on a map of choices."""
    held = holds_for(ds, best)
    if held is None:
        return None
    xn, yn = axis_names(ds)
    robot = robot_axes((xn, yn))
    if len(robot) == 2:
        who = "these gains converge"
    else:
        choice = next(n for n in (xn, yn) if n not in PLANT_AXES)
        who = f"the best {choice} = {best[choice]:.4g} converges"
    if not held:
        return f"{who} in every scenario for none of the map's robots"
    if len(robot) == 1:
        values = ", ".join(f"{h[robot[0]]:g}" for h in held)
        return f"{who} in every scenario for {robot[0]} = {values}"
    total = np.asarray(ds[xn]).size * np.asarray(ds[yn]).size
    return f"{who} in every scenario for {len(held)} of the map's {total} robots"


def best_cell(ds: xr.Dataset | MapData, effort_weight: float | None = None) -> dict[str, float]:
    """The most robust cell of a map.

    Robustness score, lexicographic: the largest ``converged_fraction`` first (the gains that
    bring the most random initial errors home), then among those the smallest
    ``ise_p95 + effort_weight * saturated_fraction_mean`` (the cheapest worst case, with the
    mean fraction of steps at a limit as the effort term; with the default weight 0, just
    ``ise_p95``), then the smallest ``sampled_spectral_radius`` (the largest linear margin).
    ``effort_weight`` defaults to the one the map was made with (its attribute, else 0).
    On a map over the robot (an axis of :data:`PLANT_AXES`: delay, calibration) the robot is not
    a choice: each value of the other axis is ranked by its worst cell along the robot's axis,
    and the best is returned at that worst robot (on a map of two robot axes: the map's worst
    cell, the robot its fixed gains fare worst on).
    Returns the cell's values on the two axes (by name), its statistics and its ``score``.
    """
    xn, yn = axis_names(ds)
    x, y = np.asarray(ds[xn]), np.asarray(ds[yn])
    score = scores(ds, effort_weight)
    flat = int(ranked_cells(ds, effort_weight)[0])
    i, j = np.unravel_index(flat, (x.size, y.size))
    out = {xn: float(x[i]), yn: float(y[j])}
    for name in (*ROLLOUT_VARS, *LINEAR_VARS):
        if name in ds:
            out[name] = float(np.asarray(ds[name])[i, j])
    out["score"] = float(score[flat])
    return out


def map_attr(attrs: Any, key: str) -> Any:
    """A map's attribute ``key``: the value its JSON text holds (a string that is not JSON as
    it is), None where it is absent."""
    import json

    v = attrs.get(key)
    if isinstance(v, str):
        try:
            return json.loads(v)
        except ValueError:
            return v
    return v


def best_gains(ds: xr.Dataset | MapData, best: dict[str, float]) -> list[list[float]]:
    """The full ``K`` of a best cell: the map's ``base_gains`` with the gain axes' values (an
    axis over a law's own parameter is in ``best`` alone)."""
    base = map_attr(ds.attrs, "base_gains")
    flat = [0.0] * 6 if base is None else [float(v) for row in base for v in row]
    for name in axis_names(ds):
        if name in GAIN_NAMES:
            flat[GAIN_NAMES.index(name)] = float(best[name])
    return [flat[:3], flat[3:]]


def _wider(axis: F64, low: bool) -> str:
    """A START:STOP:COUNT range that extends ``axis`` past the side it was cut off on."""
    a, b, n = float(axis[0]), float(axis[-1]), axis.size
    # Two points look linear and log alike: log, as the CLI reads START:STOP:COUNT.
    log = a > 0 and (n <= 2 or np.allclose(np.diff(np.log(axis)), np.log(b / a) / (n - 1)))
    if log:
        extra = round((n - 1) * np.log(8) / np.log(b / a))  # the same density, 8x further
        a, b = (a / 8, b) if low else (a, b * 8)
        return f"{a:.4g}:{b:.4g}:{n + extra}"
    span = b - a
    a, b = (a - span if a - span > 0 or a <= 0 else a / 8, b) if low else (a, b + span)
    return f"{a:.4g}:{b:.4g}:{2 * n - 1}:lin"


def best_cell_warnings(ds: xr.Dataset | MapData, best: dict[str, float] | None = None) -> list[str]:
    """What a user must know before trusting :func:`best_cell`'s gains, one sentence each.

    - the reference needs more than the map's robot has (:func:`feasibility_caution`);
    - no scenario converged in any cell (the "best" cell is only the least bad);
    - no cell converged in every scenario;
    - the best cell converges only just: its final errors near the tolerances, so that the
      verdict is the tolerances' (:func:`_close_to_tolerance`);
    - the best cell lies on the grid's edge along either axis (the optimum may lie outside: a
      wider range is suggested, as the CLI's ``--k11``/``--k23`` or ``--axis NAME=...``);
    - on a map over the robot (:data:`PLANT_AXES`): that the star is the best choice at its
      worst robot, and whether the choice holds for every robot on the map (no edge advice
      along a robot's axis: the robot is not a choice).
    """
    best = best_cell(ds) if best is None else best
    conv = np.asarray(ds["converged_fraction"])
    out = [text] if (text := feasibility_caution(ds)) else []
    top = float(np.nanmax(conv)) if conv.size else 0.0
    noisy = _noise_against_tolerance(ds, best)
    names = axis_names(ds)
    robot = robot_axes(names)
    at = ", ".join(f"{n} = {best[n]:.4g}" for n in robot)
    if len(robot) == 2:
        out.append(
            f"both axes are the robot's: the star marks the robot these gains fare worst on ({at})"
        )
    elif robot:
        choice = next(n for n in names if n not in PLANT_AXES)
        out.append(
            f"{robot[0]} is the robot's, not a choice: each {choice} is ranked by its worst robot "
            f"on the map, and the star shows the best {choice} there ({at})"
        )
    if robot and 0.0 < top and best["converged_fraction"] < 1.0:
        out.append(
            f"at that robot the {'gains' if len(robot) == 2 else 'best gains'} converge in "
            f"{percent(best['converged_fraction'])} of the scenarios: "
            + ("they do not" if len(robot) == 2 else "no gains of the grid")
            + " hold for every robot on the map"
        )
    elif top == 0.0:
        out.append(
            "no scenario converged in any cell: these gains are only the least bad of the grid; "
            + (
                noisy
                or "change the range, the robot's limits or the reference"
                + _final_against_tolerance(ds, best, " (", ")")
            )
        )
    elif top < 1.0:
        out.append(
            f"no cell converged in every scenario (the best converged in {percent(top)}): "
            + (
                noisy
                or "these gains are not robust to the scenarios' initial errors"
                + _final_against_tolerance(ds, best, " (", ")")
            )
        )
    if best.get("converged_fraction") == 1.0 and (text := _close_to_tolerance(ds, best)):
        out.append(text)
    for name in names:
        axis = np.asarray(ds[name], dtype=float)
        if axis.size < 2 or name in PLANT_AXES:
            continue
        v = best[name]
        if v in (axis[0], axis[-1]):
            low = v == axis[0]
            side = "lowest" if low else "highest"
            flag = f"--{name} " if names == DEFAULT_AXES else f"--axis {name}="
            wider = _wider(axis, low)
            beyond = _outside_law(ds, name, float(wider.split(":")[0 if low else 1]))
            out.append(
                f"the best cell lies on the grid's edge ({name} = {v:.4g}, the {side} value), "
                f"next to the end of its range ({beyond}): the best lies at that end, not beyond"
                if beyond
                else f"the best cell lies on the grid's edge ({name} = {v:.4g}, the {side} "
                f"value): the best gains may lie outside; try a wider range, e.g. {flag}{wider}"
            )
    return out


def feasibility_caution(ds: xr.Dataset | MapData) -> str | None:
    """The sweep's :class:`~wmr_fast.FeasibilityWarning` (the map's ``infeasible`` attribute)
    where the reference needs more than the map's robot has: a map read later (the report,
    ``summary.json``) says so too. None where it does not, or without a robot."""
    text = ds.attrs.get("infeasible")
    return str(text) if text else None


def _noise_against_tolerance(ds: xr.Dataset | MapData, best: dict[str, float]) -> str | None:
    """With pose noise or slip on, what a run must also do to converge, and the best cell's
    median final errors against the tolerances, with how to loosen them; None without noise."""
    noise = map_attr(ds.attrs, "noise")
    if not isinstance(noise, dict):
        return None
    if not (any(float(x) > 0 for x in noise.get("pose_std", ())) or noise.get("slip_std")):
        return None
    medians = _final_against_tolerance(ds, best, ": ", "")
    if not medians:
        return None
    return (
        "with noise on, a run must also hold its last window within the tolerances through the "
        f"jitter the noise leaves{medians} (where that jitter is acceptable, loosen them: "
        "--position-tol, --heading-tol, Criteria(...))"
    )


def _final_against_tolerance(
    ds: xr.Dataset | MapData, best: dict[str, float], before: str, after: str
) -> str:
    """``before`` + the best cell's median final errors against the map's tolerances + ``after``
    (which of the two criteria its runs miss), or "" where the map does not record them."""
    criteria = map_attr(ds.attrs, "criteria")
    pos, head = best.get("final_error_median"), best.get("final_heading_error_median")
    if not isinstance(criteria, dict) or pos is None or head is None:
        return ""
    pos_tol, head_tol = float(criteria["position_tol"]), float(criteria["heading_tol"])
    within = ""
    if pos <= pos_tol and head <= head_tol:
        # They end inside: it is the window that they miss.
        window = float(criteria["window"])
        steps, ts = ds.attrs.get("steps"), ds.attrs.get("ts")
        run = int(steps) * float(ts) if steps is not None and ts is not None else math.inf
        whole = f", which covers the whole {run:.3g} s run, its start included"
        within = f"; they end within both but leave them during the last window = {window:g} s" + (
            whole if window >= run else ""
        )
    return (
        f"{before}the best cell's median final error is {pos:.3g} m and {head:.3g} rad against "
        f"position_tol {pos_tol:g} m and heading_tol {head_tol:g} rad{within}{after}"
    )


#: A converged cell whose final errors reach this share of a tolerance converges only just.
CLOSE_TO_TOLERANCE = 0.8


def _close_to_tolerance(ds: xr.Dataset | MapData, best: dict[str, float]) -> str | None:
    """Where the best cell converges only just: its final errors near the tolerances, so that
    the map's verdict is the tolerance's. When the scenarios' final position errors hardly
    differ (median within 80 % of the 95th percentile), the initial errors are forgotten and
    what is left is the loop's own error on the path. None where there is room."""
    criteria = map_attr(ds.attrs, "criteria")
    if not isinstance(criteria, dict):
        return None
    pos_tol, head_tol = float(criteria["position_tol"]), float(criteria["heading_tol"])
    pos_med, pos_p95 = best.get("final_error_median"), best.get("final_error_p95")
    head = best.get("final_heading_error_median")
    parts: list[str] = []
    if pos_p95 is not None and pos_p95 >= CLOSE_TO_TOLERANCE * pos_tol:
        same = ""
        if pos_med is not None and pos_med >= 0.8 * pos_p95:
            same = (
                f" (the median is {pos_med:.3g} m: every scenario ends about there whatever its "
                "initial error: it is the loop's own error on this path, from the delay, the "
                "limits or the reference itself, and a tighter position_tol fails them all)"
            )
        parts.append(
            f"its 95th-percentile final position error is {pos_p95:.3g} m, "
            f"{percent(pos_p95 / pos_tol)} of position_tol {pos_tol:g} m{same}"
        )
    if head is not None and head >= CLOSE_TO_TOLERANCE * head_tol:
        parts.append(
            f"its median final heading error is {head:.3g} rad, "
            f"{percent(head / head_tol)} of heading_tol {head_tol:g} rad"
        )
    if not parts:
        return None
    return (
        "the best cell converges only just: "
        + " and ".join(parts)
        + "; the verdict is the tolerances': check them against what the robot must do"
    )


def _outside_law(ds: xr.Dataset | MapData, name: str, value: float) -> str | None:
    """Why the map's law does not take ``value`` for its constant ``name`` (an axis that is
    one of :data:`~wmr_fast.config.LAW_PARAMETERS`, e.g. RAMSETE's ``zeta < 1``), or None."""
    from .config import LAW_PARAMETERS, Law

    spec = map_attr(ds.attrs, "law")
    try:
        law = Law(**spec) if isinstance(spec, dict) else None
    except (TypeError, ValueError):
        law = None
    if law is None:
        return None
    if name not in LAW_PARAMETERS[law.name]:
        return None
    try:
        law.with_param(name, value)
    except ValueError as exc:
        return f"the {law.name} law's {str(exc).split(', got')[0]}"
    return None
