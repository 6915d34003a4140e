"""Unit sanity checks: inputs that run fine but look like the wrong unit (degrees for radians,
millimetres for metres, rpm for m/s, milliseconds for seconds) draw a :class:`UnitWarning`, never
an error. The model's units are SI throughout: m, s, rad, m/s, rad/s, m/s^2."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ._warn import warn

__all__ = ["UnitWarning", "check_delay", "check_scales", "check_units", "LIMITS"]


class UnitWarning(UserWarning):
    """An input that looks like it is in the wrong unit (degrees, millimetres, rpm, ms).

    The run goes on: the value may be meant. The model's units are metres, seconds and radians
    (``docs/MODEL.md``). Silence with ``warnings.filterwarnings("ignore", category=UnitWarning)``.
    """


#: Beyond these a value draws a :class:`UnitWarning` (SI units).
LIMITS = {
    "angle": 2 * math.pi,  # rad: a heading beyond +-2 pi looks like degrees
    "wheel_base": 5.0,  # m: a wheel base over 5 m looks like millimetres
    "ts": 1.0,  # s: a control step over 1 s looks like milliseconds
    "speed": 20.0,  # m/s: a speed over 20 m/s looks like rpm (or mm/s)
    "slow_speed": 0.01,  # m/s: a robot's top speed under 1 cm/s looks like a unit slip
    "turn_rate": 100.0,  # rad/s: a turn rate over 100 rad/s looks like rpm or deg/s
    "acceleration": 100.0,  # m/s^2: over 100 m/s^2 looks like mm/s^2
    "position": 1000.0,  # m: a reference beyond 1 km from the origin looks like millimetres
    "position_noise": 1.0,  # m: a measured position's std over 1 m looks like millimetres
    "heading_noise": 1.0,  # rad: a measured heading's std over 1 rad (57 deg) looks like degrees
    "slip": 1.0,  # a relative slip std over 1 (100 %) looks like a percentage
    "lag": 1.0,  # s: a wheel time constant over 1 s looks like milliseconds
    "delay": 0.5,  # s: an actuation delay over 0.5 s looks like milliseconds given as steps
    "scale": 2.0,  # a calibration scale beyond 2 (or under 1/2) looks like a percentage
    "position_tol": 1.0,  # m: a position tolerance over 1 m looks like millimetres
    "window": 60.0,  # s: a convergence window over a minute, longer than the run, looks like ms
}

# The references already checked, by identity and a cheap description (not kept alive: a big
# reference's arrays must not outlive it; a reused id with the same description skips a check).
_CHECKED: dict[int, tuple[tuple[Any, ...], Any]] = {}


def per_reference(
    cache: dict[int, tuple[tuple[Any, ...], Any]], ref: Any, compute: Callable[[], Any]
) -> Any:
    """``compute()`` once per reference: its value kept in ``cache`` by the reference's identity
    and a cheap description (at most 64 references), so that a loop of small calls on one
    reference reads its samples once."""
    key = (ref.kind, ref.ts, ref.steps, ref.direction, tuple(ref.params))
    hit = cache.get(id(ref))
    if hit is not None and hit[0] == key:
        return hit[1]
    if len(cache) >= 64:
        cache.clear()
    cache[id(ref)] = (key, None)  # checked from now on, even if a warning raises
    value = compute()
    cache[id(ref)] = (key, value)
    return value


def _warn(message: str) -> None:
    warn(message, UnitWarning)


def _reference(ref: Any) -> None:
    per_reference(_CHECKED, ref, lambda: _check_reference(ref))


def _check_reference(ref: Any) -> None:
    if ref.ts > LIMITS["ts"]:
        _warn(
            f"reference: Ts = {ref.ts:g} s is over 1 s; Ts is in seconds (milliseconds?)",
        )
    pos = max(float(np.abs(ref.x).max()), float(np.abs(ref.y).max()))
    if pos > LIMITS["position"]:
        _warn(
            f"reference: positions reach {pos:g} m from the origin; positions are in metres "
            "(millimetres?)",
        )
    v = float(np.abs(ref.v).max())
    if v > LIMITS["speed"]:
        _warn(f"reference: speed v_r reaches {v:g} m/s; speeds are in m/s (rpm, mm/s?)")
    params = dict(ref.params)
    if abs(params.get("heading", 0.0)) > LIMITS["angle"]:
        _warn(
            f"reference: heading = {params['heading']:g} rad is beyond 2 pi; angles are in "
            "radians (degrees?)",
        )
    # A waypoint's heading enters the spline as cos/sin: degrees give another path, silently.
    origin = ref.origin or {}
    rows = origin.get("waypoints") if origin.get("from") == "waypoints" else None
    if rows and len(rows[0]) == 3:
        i = max(range(len(rows)), key=lambda j: abs(rows[j][2]))
        if abs(rows[i][2]) > LIMITS["angle"]:
            _warn(
                f"reference: waypoint {i}'s heading {rows[i][2]:g} rad is beyond 2 pi; angles "
                "are in radians (degrees?)",
            )
    th = float(np.abs(ref.theta).max())
    if th > LIMITS["angle"]:
        _warn(
            f"reference: heading theta_r reaches {th:g} rad, beyond 2 pi; angles are in radians "
            "(degrees? an unwrapped heading over several turns is fine)",
        )


def check_delay(steps: int, ts: float) -> None:
    """Warn (:class:`UnitWarning`) when ``steps`` of delay at ``ts`` last over
    ``LIMITS["delay"]``: a latency in milliseconds given as the number of steps."""
    if steps * ts > LIMITS["delay"]:
        _warn(
            f"plant: delay_steps = {steps} is {steps * ts:.3g} s at Ts = {ts:g} s; the delay "
            "counts control steps, round(latency / Ts) (milliseconds?)",
        )


def check_scales(table: Any) -> None:
    """Warn (:class:`UnitWarning`) when a plant's calibration scale (the columns
    ``wheel_base_scale, wheel_scale_right, wheel_scale_left`` of its ``(P, 4)`` table) lies
    beyond ``LIMITS["scale"]`` or under its inverse: a percentage (97 for 0.97) or an error
    (0.03 for 1.03) given as the ratio."""
    top = LIMITS["scale"]
    for col, name in ((1, "wheel_base_scale"), (2, "wheel_scale"), (3, "wheel_scale")):
        a = np.asarray(table)[:, col]
        worst = float(a[np.argmax(np.abs(np.log(a)))])
        if worst > top or worst < 1.0 / top:
            _warn(
                f"plant: {name} = {worst:g} is {'over ' if worst > top else 'under 1/'}{top:g}; "
                "a scale is the real value over the controller's, 1 when calibrated "
                "(a percentage? 97 % is 0.97; an error? 3 % too large is 1.03)",
            )
            return


def _criteria(opts: Any, reference: Any) -> None:
    if opts["heading_tol"] > math.pi:
        _warn(
            f"criteria: heading_tol = {opts['heading_tol']:g} rad is over pi, so every heading "
            "passes; angles are in radians (degrees?)",
        )
    if opts["position_tol"] > LIMITS["position_tol"]:
        _warn(
            f"criteria: position_tol = {opts['position_tol']:g} m is over 1 m; lengths are in "
            "metres (millimetres?)",
        )
    if reference is not None:
        run = reference.steps * reference.ts
        # A window as long as the run holds its start to the tolerances too (the maps' caution
        # says so); only one past a minute looks like milliseconds.
        window = opts["window"]
        if window >= run and window > LIMITS["window"]:
            _warn(
                f"criteria: window = {window:g} s is not shorter than the run ({run:.3g} s), "
                "so a rollout converges only if it starts within the tolerances; the window "
                "is in seconds (milliseconds?)",
            )


def _robot(robot: Any) -> None:
    if robot.wheel_base > LIMITS["wheel_base"]:
        _warn(
            f"robot: wheel_base = {robot.wheel_base:g} m is over 5 m; lengths are in metres "
            "(millimetres?)",
        )
    if math.isfinite(robot.v_max) and robot.v_max > LIMITS["speed"]:
        _warn(
            f"robot: v_max = {robot.v_max:g} m/s is over 20 m/s; speeds are in m/s (rpm, mm/s?)",
        )
    if robot.v_max < LIMITS["slow_speed"]:
        _warn(
            f"robot: v_max = {robot.v_max:g} m/s is under 1 cm/s; speeds are in m/s "
            "(Robot.from_wheels takes wheel_speed_max as the wheels' angular speed in rad/s, "
            "not their ground speed in m/s)",
        )
    if math.isfinite(robot.w_max) and robot.w_max > LIMITS["turn_rate"]:
        _warn(
            f"robot: w_max = {robot.w_max:g} rad/s is over 100 rad/s; turn rates are in rad/s "
            "(rpm, deg/s?)",
        )
    if math.isfinite(robot.a_max) and robot.a_max > LIMITS["acceleration"]:
        _warn(
            f"robot: a_max = {robot.a_max:g} m/s^2 is over 100 m/s^2; accelerations are in "
            "m/s^2 (mm/s^2?)",
        )


def _noise(opts: Any) -> None:
    sx, sy, sth = opts["pose_std"]
    if max(sx, sy) > LIMITS["position_noise"]:
        _warn(
            f"noise: pose_std position {max(sx, sy):g} m is over 1 m; lengths are in metres "
            "(millimetres?)",
        )
    if sth > LIMITS["heading_noise"]:
        _warn(
            f"noise: pose_std heading {sth:g} rad is over 1 rad; angles are in radians (degrees?)",
        )
    if opts["slip_std"] > LIMITS["slip"]:
        _warn(
            f"noise: slip_std = {opts['slip_std']:g} is over 1; slip is a fraction of the wheel "
            "speed (a percentage?)",
        )
    if opts["lag_tau"] > LIMITS["lag"]:
        _warn(
            f"noise: lag_tau = {opts['lag_tau']:g} s is over 1 s; time constants are in seconds "
            "(milliseconds?)",
        )


def check_units(
    *,
    reference: Any = None,
    robot: Any = None,
    poses: Any = None,
    spread: Any = None,
    noise: Any = None,
    criteria: Any = None,
) -> None:
    """Warn (:class:`UnitWarning`) about inputs that look like the wrong unit; see :data:`LIMITS`.

    ``poses`` is ``(B, 3)`` (x, y, theta), ``spread`` the sweep's initial-error half-widths
    (along, across, heading), ``noise`` the converted options' ``pose_std``, ``slip_std`` and
    ``lag_tau``, ``criteria`` its ``position_tol``, ``heading_tol`` and ``window`` (checked
    against the run's length when a ``reference`` is given). Each warning points at the
    user's line (:func:`wmr_fast._warn.warn`).
    """
    if noise is not None:
        _noise(noise)
    if criteria is not None:
        _criteria(criteria, reference)
    if reference is not None:
        _reference(reference)
    if robot is not None:
        _robot(robot)
    if poses is not None:
        th = np.asarray(poses)[:, 2]
        if th.size <= 16:  # a few poses: Python's max (a NumPy reduction costs ~1 us)
            far = max(map(abs, th.tolist()), default=0.0) > LIMITS["angle"]
        else:
            far = bool(np.abs(th).max() > LIMITS["angle"])
        if far:
            worst = float(th[np.argmax(np.abs(th))])
            _warn(
                f"initial_poses: heading {worst:g} rad is beyond 2 pi; angles are in radians "
                "(degrees?)",
            )
    if spread is not None and spread[2] > LIMITS["angle"]:
        _warn(
            f"init_spread: heading half-width {spread[2]:g} rad is beyond 2 pi; angles are in "
            "radians (degrees?)",
        )
