"""Readers behind ``Reference.from_csv``, ``Reference.from_wpilib`` and
``Reference.from_wpilib_json`` (the core does the maths)."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._core import InputError, Reference
from ._format import did_you_mean
from ._warn import warn

#: Default half-width [s] of the local cubic regression of a CSV log (see ``from_csv``).
CSV_SMOOTH = 0.2
#: The units ``from_csv`` reads a log's columns in, by argument: each name's factor to SI.
UNITS = {
    "time_unit": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
    "length_unit": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "angle_unit": {"rad": 1.0, "deg": math.pi / 180.0},
}


#: ``from_csv``'s arguments that its origin records only when given (units not SI, a
#: quaternion), by name: what a recipe passes on.
CSV_EXTRA_KEYS = (*UNITS, "quaternion")


def _factor(name: str, unit: Any) -> float:
    """The factor to SI of ``unit`` for argument ``name`` (a key of :data:`UNITS`)."""
    table = UNITS[name]
    if not isinstance(unit, str):
        raise TypeError(f"{name}: expected a str, one of {', '.join(table)}, got {unit!r}")
    if unit not in table:
        raise ValueError(
            f"{name}: expected one of {', '.join(table)}, got {unit!r}{did_you_mean(unit, table)}"
        )
    return table[unit]


def _num(text: str, name: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"{where}: column {name!r} is not a number: {text!r}") from None


def _rows(name: str, delimiter: str) -> list[tuple[int, list[str]]]:
    """The log's rows with their line numbers, blank and ``#`` lines skipped; the header first."""
    with open(name, newline="") as f:
        rows = [
            (i + 1, row)
            for i, row in enumerate(csv.reader(f, delimiter=delimiter))
            if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
        ]
    if not rows:
        raise InputError(f"path: {name!r} is empty (no header line)")
    return rows


def csv_columns(path: str | os.PathLike[str], delimiter: str = ",") -> list[str]:
    """The column names of a CSV log's header line (as :func:`from_csv` reads it)."""
    return [h.strip() for h in _rows(os.fspath(path), delimiter)[0][1]]


def _quaternion_columns(quaternion: Any, theta: str | None) -> tuple[str, ...]:
    """``quaternion``'s column names, ``(z, w)`` or ``(x, y, z, w)``, checked; () for None."""
    if quaternion is None:
        return ()
    if theta is not None:
        raise ValueError(f"quaternion: give theta={theta!r} or quaternion={quaternion!r}, not both")
    if isinstance(quaternion, str) or not all(isinstance(c, str) for c in quaternion):
        raise TypeError(
            f"quaternion: expected the column names (z, w) or (x, y, z, w), got {quaternion!r}"
        )
    names = tuple(quaternion)
    if len(names) not in (2, 4):
        raise ValueError(
            f"quaternion: expected 2 column names (z, w) or 4 (x, y, z, w), got {len(names)}"
        )
    return names


def _heading(
    cols: dict[str, list[float]], theta: str | None, quat: tuple[str, ...], to_rad: float
) -> Any:
    """The log's heading [rad]: its theta column, or the yaw of its orientation quaternion
    (ROS's ``orientation.{x,y,z,w}``; with only ``(z, w)``, a rotation about the vertical)."""
    if quat:
        q = {k: np.asarray(cols[c]) for k, c in zip("xyzw"[-len(quat) :], quat, strict=True)}
        qx, qy = q.get("x", 0.0), q.get("y", 0.0)
        # w^2 + x^2 - y^2 - z^2, not 1 - 2 (y^2 + z^2): a log's quaternion is not always unit.
        cos = q["w"] ** 2 + qx * qx - qy * qy - q["z"] ** 2
        return np.arctan2(2.0 * (q["w"] * q["z"] + qx * qy), cos)
    return None if theta is None else np.asarray(cols[theta]) * to_rad


def from_csv(
    path: str | os.PathLike[str],
    *,
    t: str = "t",
    x: str = "x",
    y: str = "y",
    theta: str | None = None,
    ts: float | None = None,
    smooth: float = CSV_SMOOTH,
    direction: int = 1,
    delimiter: str = ",",
    time_unit: str = "s",
    length_unit: str = "m",
    angle_unit: str = "rad",
    quaternion: Sequence[str] | None = None,
) -> Reference:
    units = {"time_unit": time_unit, "length_unit": length_unit, "angle_unit": angle_unit}
    quat = _quaternion_columns(quaternion, theta)
    to_s, to_m, to_rad = (_factor(k, v) for k, v in units.items())
    name = os.fspath(path)
    rows = _rows(name, delimiter)
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    # Each column once: two arguments may name the same one.
    wanted = list(dict.fromkeys(c for c in (t, x, y, theta, *quat) if c is not None))
    missing = [c for c in wanted if c not in header]
    if missing:
        # Say how to name the log's own columns: from Python the column arguments, from the CLI
        # a [reference] table (README, "Your own path").
        raise InputError(
            f"path: {name!r} line {header_line}: missing column(s) "
            f"{', '.join(map(repr, missing))}; the header has {', '.join(map(repr, header))}. "
            "Name the log's columns: from_csv(path, t=..., x=..., y=..., theta=...), or on the "
            'command line a TOML [reference] table with csv = "log.csv", t = "...", x = "...", '
            'y = "..."'
        )
    idx = {c: header.index(c) for c in wanted}
    data = rows[1:]
    if len(data) == 0:
        raise InputError(f"path: {name!r} has a header but no data rows")
    cols: dict[str, list[float]] = {c: [] for c in wanted}
    lines = []
    for line, row in data:
        where = f"path: {name!r} line {line}"
        if len(row) != len(header):
            raise InputError(f"{where}: expected {len(header)} fields, got {len(row)}")
        for c in wanted:
            v = _num(row[idx[c]].strip(), c, where)
            if not math.isfinite(v):
                raise InputError(f"{where}: column {c!r} is not finite: {v}")
            cols[c].append(v)
        lines.append(line)
    # Time from the first stamp before scaling: an epoch in ns keeps its steps' digits.
    tt = np.asarray(cols[t])
    tt = (tt - tt[0]) * to_s if to_s != 1.0 else tt
    given_ts = ts is not None
    if ts is None and tt.size >= 3:
        steps = np.diff(tt)
        if steps.size and np.all(steps > 0):
            med = float(np.median(steps))
            if np.any(np.abs(steps - med) > 1e-6 * med):
                ts = med  # a jittered log: resample at its median step
    step = float(np.median(np.diff(tt))) if tt.size >= 2 else 0.0
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            # from_samples's advice is for arrays ("pass t / 1000"); a log's is time_unit.
            warnings.filterwarnings("ignore", message="t: the sampling step is")
            ref = Reference.from_samples(
                tt,
                np.asarray(cols[x]) * to_m,
                np.asarray(cols[y]) * to_m,
                _heading(cols, theta, quat, to_rad),
                direction,
                ts=ts,
                smooth=smooth,
            )
    except ValueError as exc:
        # Name the file's line where the core names a sample's index.
        msg = re.sub(
            r"index (\d+)",
            lambda m: (
                f"index {m[1]} (line {lines[int(m[1])]} of {name!r})"
                if int(m[1]) < len(lines)
                else m[0]
            ),
            str(exc),
        )
        raise type(exc)(msg) from None
    for m in caught:
        # A gap's sample named by its line of the file, and by the log's own column.
        text = re.sub(
            r"^t: (.*) after sample (\d+) ",
            lambda g: f"{t}: {g[1]} after line {lines[int(g[2])]} of {name!r} ",
            str(m.message),
        )
        warn(text, m.category)
    if not given_ts and step > 1.0:
        warn(
            f"{t}: the log's step is {step:g} s in time_unit={time_unit!r}; if its stamps are in "
            "milliseconds (or us, ns), say so: time_unit='ms' (in a TOML [reference] table, "
            'time_unit = "ms")',
            UserWarning,
        )
    origin = {
        "from": "csv",
        "path": os.path.abspath(name),
        "columns": {"t": t, "x": x, "y": y, "theta": theta},
        **({"quaternion": list(quat)} if quat else {}),
        "rows": len(lines),
        "ts": ts,
        "smooth": smooth,
        "direction": direction,
        # Only the units not SI: an SI log's origin is as it always was.
        **{k: v for k, v in units.items() if UNITS[k][v] != 1.0},
    }
    return ref._with_origin(json.dumps(origin))


def _check_ts(ts: Any) -> None:
    """A trajectory's sampling step, checked (before any file is read)."""
    if isinstance(ts, bool) or not isinstance(ts, (int, float)):
        raise TypeError(f"ts: expected a real number, got {type(ts).__name__}")
    if not (math.isfinite(ts) and ts > 0):
        raise InputError(f"ts: must be finite and > 0, got {ts}")


def _sample_times(ts: float, total: float) -> np.ndarray:
    """``t_k = k ts`` covering a trajectory of ``total`` seconds (the last at or past its end)."""
    n = max(1, math.ceil(total / ts - 1e-9))
    if n > 10_000_000:
        raise InputError(f"ts: gives {n} steps; at most 10000000 are allowed")
    return np.arange(n + 1) * ts


def from_wpilib(trajectory: Any, ts: float = 0.033) -> Reference:
    try:
        from wpimath.trajectory import Trajectory
    except ImportError:
        raise ImportError(
            "Reference.from_wpilib needs robotpy-wpimath: pip install robotpy-wpimath"
        ) from None
    if not isinstance(trajectory, Trajectory):
        raise TypeError(
            f"trajectory: expected a wpimath.trajectory.Trajectory, got {type(trajectory).__name__}"
        )
    _check_ts(ts)
    total = float(trajectory.totalTime())
    t = _sample_times(ts, total)
    out = np.empty((5, t.size))
    for k, tk in enumerate(t):
        s = trajectory.sample(min(float(tk), total))
        pose = s.pose
        out[:, k] = (
            pose.X(),
            pose.Y(),
            pose.rotation().radians(),
            s.velocity,
            s.velocity * s.curvature,
        )
    origin = {"from": "wpilib", "ts": ts, "total_time": total, "states": len(trajectory.states())}
    return Reference.from_arrays(t, *out)._with_origin(json.dumps(origin))


def _wpilib_states(name: str) -> np.ndarray:
    """The states of a WPILib trajectory's JSON (PathWeaver's ``*.wpilib.json``,
    ``TrajectoryUtil.serializeTrajectory``) as rows ``t, v, a, x, y, theta, curvature``."""
    try:
        with open(name) as f:
            doc = json.load(f)
    except json.JSONDecodeError as exc:
        raise InputError(f"path: {name!r} is not JSON: {exc}") from None
    if not isinstance(doc, list) or not doc:
        raise InputError(
            f"path: {name!r} holds no trajectory states (a WPILib trajectory's JSON is a list of "
            "states: time, velocity, acceleration, pose, curvature)"
        )
    rows = []
    for i, st in enumerate(doc):
        try:
            pose = st["pose"]
            xy = pose["translation"]
            row = [st["time"], st["velocity"], st["acceleration"], xy["x"], xy["y"],
                   pose["rotation"]["radians"], st["curvature"]]  # fmt: skip
            vals = [float(v) for v in row if not isinstance(v, bool)]
        except (KeyError, TypeError, ValueError):
            raise InputError(
                f"path: {name!r} state {i} is not a WPILib trajectory state (time, velocity, "
                "acceleration, pose.translation.x/y, pose.rotation.radians, curvature)"
            ) from None
        if len(vals) != 7 or not all(math.isfinite(v) for v in vals):
            raise InputError(f"path: {name!r} state {i} has a value that is not a finite number")
        rows.append(vals)
    out = np.array(rows)
    if np.any(np.diff(out[:, 0]) < 0):
        i = int(np.argmax(np.diff(out[:, 0]) < 0)) + 1
        raise InputError(f"path: {name!r} state {i}'s time comes before the state before it")
    return out


def _sample_states(st: np.ndarray, t: np.ndarray) -> np.ndarray:
    """WPILib's ``Trajectory.Sample`` at the times ``t``: constant acceleration from the state
    before, the pose interpolated along the chord in its frame by the distance travelled (its
    ``Pose2d`` lerp), the curvature linearly; rows ``x, y, theta, v, curvature``."""
    times = st[:, 0]
    j = np.clip(np.searchsorted(times, t, side="left"), 1, len(times) - 1)
    a, b = st[j - 1], st[j]
    t0, v0, acc, x0, y0, th0, k0 = a.T
    t1, x1, y1, th1, k1 = b[:, 0], b[:, 3], b[:, 4], b[:, 5], b[:, 6]
    span = t1 - t0
    with np.errstate(divide="ignore", invalid="ignore"):
        i = (t - t0) / span
        dt = (t0 + span * i) - t0
        back = (v0 < 0) | ((np.abs(v0) < 1e-9) & (acc < 0))
        v = v0 + acc * dt
        ds = (v0 * dt + 0.5 * acc * dt * dt) * np.where(back, -1.0, 1.0)
        frac = np.nan_to_num(ds / np.hypot(x1 - x0, y1 - y0), nan=0.0)
    c0, s0 = np.cos(th0), np.sin(th0)
    # end - start, as a Transform2d in the start's frame; scaled by frac; start + that.
    ex, ey = x1 - x0, y1 - y0
    tx, ty = (c0 * ex + s0 * ey) * frac, (-s0 * ex + c0 * ey) * frac
    c1, s1 = np.cos(th1), np.sin(th1)
    rot = np.arctan2(s1 * c0 - c1 * s0, c1 * c0 + s1 * s0) * frac
    cr, sr = np.cos(rot), np.sin(rot)
    theta = np.arctan2(s0 * cr + c0 * sr, c0 * cr - s0 * sr)
    out = np.stack(
        [x0 + c0 * tx - s0 * ty, y0 + s0 * tx + c0 * ty, theta, v, k0 + (k1 - k0) * frac]
    )
    # Before the first state, past the last, and at a pair of states less than 1e-9 s apart:
    # a state as it is (its heading as WPILib's Rotation2d gives it, in (-pi, pi]).
    first, last = t <= times[0], t >= times[-1]
    spot = (np.abs(span) < 1e-9) & ~first & ~last
    for mask, rows in ((first, st[:1]), (last, st[-1:]), (spot, b[spot])):
        out[:, mask] = np.stack([rows[:, 3], rows[:, 4], np.arctan2(np.sin(rows[:, 5]),
                                 np.cos(rows[:, 5])), rows[:, 1], rows[:, 6]])  # fmt: skip
    return out


def from_wpilib_json(path: str | os.PathLike[str], ts: float = 0.033) -> Reference:
    name = os.fspath(path)
    _check_ts(ts)
    st = _wpilib_states(name)
    total = float(st[-1, 0] - st[0, 0])
    t = _sample_times(ts, total)
    # As from_wpilib samples a Trajectory: at min(t_k, total), times from the first state's.
    x, y, th, v, k = _sample_states(st, np.minimum(t, total) + st[0, 0])
    origin = {"from": "wpilib_json", "path": os.path.abspath(name), "ts": ts,
              "total_time": total, "states": len(st)}  # fmt: skip
    return Reference.from_arrays(t, x, y, th, v, v * k)._with_origin(json.dumps(origin))
