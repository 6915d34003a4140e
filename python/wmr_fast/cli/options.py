"""The options the commands share, and their conversion to the library's objects (reference,
robot, plant, noise, law, grids), each checked at the edge with a one-line :class:`UsageError`."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterable
from dataclasses import fields
from typing import Any

from .._paths import CSV_EXTRA_KEYS
from .._warn import warn
from ..config import Criteria
from .parser import UsageError, did_you_mean

_REFERENCES = ("figure-eight", "circle", "line")


def floats(text: str, n: int, what: str) -> list[float]:
    try:
        vals = [float(v) for v in str(text).replace(",", " ").split()]
    except ValueError:
        raise UsageError(f"{what}: expected {n} numbers, got {text!r}") from None
    if len(vals) != n:
        raise UsageError(f"{what}: expected {n} numbers, got {text!r}")
    return vals


#: The gain flags' defaults (simulate and analyze): the book's case.
GAIN_DEFAULTS = {"k11": 2.0, "k12": 0.0, "k13": 0.0, "k21": 0.0, "k22": 5.0, "k23": 5.0}


def add_gain_options(p: Any) -> None:
    for name, default in GAIN_DEFAULTS.items():
        reverse = "; -5 on a path driven in reverse" if name == "k22" else ""
        p.add_argument(f"--{name}", type=float, help=f"gain (default {default:g}{reverse})")
    p.add_argument(
        "--gains",
        help="all six gains K11,K12,K13,K21,K22,K23, row by row; also as sweep and tune print "
        'K: "[[1.8, 0, 0], [0, 5, 7.4]]" (instead of --k11..--k23)',
    )


def gains_from(opts: dict[str, Any], reference: Any = None) -> list[list[float]]:
    """``--gains`` (or ``gains`` in a config), else ``--k11``..``--k23`` over their defaults, as
    two rows; the default ``k22`` with the sign ``reference``'s direction needs (-5 driven in
    reverse: wmr_fast._signs)."""
    from .._signs import directed

    names = [f"k{i}{j}" for i in (1, 2) for j in (1, 2, 3)]
    value = opts.get("gains")
    if value is None:
        defaults = {**GAIN_DEFAULTS, "k22": directed(GAIN_DEFAULTS["k22"], reference)}
        try:
            k = [float(v if (v := opts.get(n)) is not None else defaults[n]) for n in names]
        except (TypeError, ValueError):
            raise UsageError("gains: k11..k23 must be numbers") from None
        return [k[:3], k[3:]]
    single = [f"--{n}" for n in names if opts.get(n) is not None]
    if single:
        raise UsageError(f"gains: give --gains or {', '.join(single)}, not both")
    return gain_rows(value, "gains")


def gain_rows(value: Any, what: str) -> list[list[float]]:
    """Six gains K11..K23 as two rows, from a TOML list (flat or two rows) or a string of six
    numbers, bracketed as sweep and tune print K or not (``--gains``, ``--start``,
    ``--base-gains``)."""
    if isinstance(value, list):
        flat = [x for row in value for x in (row if isinstance(row, list) else [row])]
        text = ",".join(str(x) for x in flat)
    else:
        text = str(value).replace("[", " ").replace("]", " ")
    try:
        k = [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        k = []
    if len(k) != 6:
        raise UsageError(f"{what}: expected 6 numbers, got {value!r}")
    return [k[:3], k[3:]]


def add_model_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("reference and robot")
    add_path_options(g)
    add_robot_options(g)
    add_law_options(g)
    add_plant_options(p)


def add_path_options(g: Any) -> None:
    """The reference and its sampling."""
    add_reference_options(g)
    g.add_argument("--ts", type=float, help="sampling step Ts [s] (default 0.033)")
    g.add_argument(
        "--duration",
        type=float,
        help="duration [s] (default: one period of the figure-eight or circle, 10 s of the line)",
    )
    g.add_argument("--direction", type=int, choices=(1, -1), help="1 forward, -1 reverse")


def add_robot_options(g: Any) -> None:
    """The robot's limits (:func:`robot_from`)."""
    g.add_argument("--no-limits", action="store_true", default=None, help="a robot with no limits")
    g.add_argument("--wheel-base", type=float, help="wheel base L [m] (default 0.16)")
    g.add_argument(
        "--v-max", type=float, help="largest speed [m/s] (default --wheel-speed-max, or 0.495)"
    )
    g.add_argument(
        "--w-max", type=float, help="largest turn rate [rad/s] (default 2 wheel speed / L: 6.19)"
    )
    g.add_argument("--a-max", type=float, help="largest wheel acceleration [m/s^2] (default 1)")
    g.add_argument(
        "--wheel-speed-max",
        type=float,
        help="largest ground speed of either wheel [m/s] (default --v-max, or 0.495)",
    )


def add_law_options(g: Any) -> None:
    g.add_argument(
        "--law",
        choices=("linear", "nonlinear", "scheduled", "ramsete", "ltv", "lqr"),
        help="control law (ramsete, ltv: WPILib's; lqr: the sampled loop's time-varying LQR)",
    )
    g.add_argument(
        "--law-param",
        action="append",
        metavar="NAME=VALUE",
        help="a constant of the law (b, zeta for ramsete; q1..q3, r1, r2 for ltv and lqr; "
        "zeta, g for scheduled; g for nonlinear); repeat for more",
    )


def add_plant_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "the real robot against the controller's model (docs/MODEL.md; a range LO:HI draws one "
        "robot per scenario or rollout from --seed)"
    )
    g.add_argument(
        "--delay", metavar="N|LO:HI",
        help="actuation delay in whole steps, or a time with its unit (40ms, 0.04s: rounded "
        "to whole steps of Ts) (default 0)",
    )  # fmt: skip
    g.add_argument(
        "--wheel-base-scale", metavar="S|LO:HI",
        help="real wheel base / the controller's (default 1)",
    )  # fmt: skip
    g.add_argument(
        "--wheel-scale", metavar="S|R,L|LO:HI",
        help="each wheel's ground speed / its command, both wheels or right,left (default 1)",
    )  # fmt: skip


#: A delay given as a time: its unit's length in seconds.
_TIME_UNITS = {"ms": 1e-3, "us": 1e-6, "s": 1.0}


def _time_seconds(text: Any) -> float | None:
    """``"40ms"``, ``"0.04 s"``, ``"40000us"`` in seconds; None where ``text`` has no unit."""
    t = str(text).strip().lower()
    for unit in ("ms", "us", "s"):  # "ms" and "us" before their "s"
        if t.endswith(unit):
            try:
                value = float(t.removesuffix(unit).strip())
            except ValueError:
                return None
            return value * _TIME_UNITS[unit] if math.isfinite(value) else None
    return None


def _as_time(text: Any) -> str:
    """A hint where a delay looks like a time without its unit (``0.04``): steps, or a unit."""
    try:
        float(str(text).strip())
    except ValueError:
        return ""
    return (
        " (a time? a bare number counts control steps; give a time with its unit, e.g. "
        "--delay 40ms, and it is rounded to whole steps of Ts)"
    )


def _axis_time_hint(text: str) -> str:
    """A hint where a delay axis's end looks like a time (``0.04``, ``40ms``): the axis counts
    steps (a map over the robot's delay takes its steps, not a time)."""
    if _time_seconds(text) is None and not _as_time(text):
        return ""
    return (
        " (a time? delay_steps counts control steps, round(latency / Ts): 40 ms at Ts = 0.02 s "
        "is delay_steps=0:2)"
    )


def _delay_steps(text: Any, ts: float | None) -> int | None:
    """A delay given as a time (``40ms``) in whole steps of ``ts``, with a warning where it
    is not a whole number of them; None where ``text`` is no time (or ``ts`` is unknown)."""
    seconds = _time_seconds(text)
    if seconds is None or ts is None:
        return None
    if seconds < 0:
        raise UsageError(f"delay: must be >= 0, got {text!r}")
    steps = seconds / ts
    if steps > 10_000_000:
        raise UsageError(f"delay: {text!r} is {steps:.3g} steps of Ts = {ts:g} s; too long")
    whole = round(steps)
    if abs(steps - whole) > 1e-6 * max(1.0, steps):
        warn(
            f"delay: {str(text).strip()} is {steps:.3g} steps of Ts = {ts:g} s; rounded to "
            f"{whole} (the delay counts whole control steps)",
            UserWarning,
        )
    return whole


def plant_value(key: str, value: Any, whole: bool, ts: float | None = None) -> Any:
    """A plant option: a number (fixed), ``"LO:HI"`` (a range, as a tuple) or, for
    ``wheel_scale``, ``"R,L"`` / ``[R, L]`` (a fixed pair, as a list). A delay (``whole``) may
    also be a time with its unit (``40ms``, ``0.04s``), rounded to whole steps of ``ts``."""
    flag = key.replace("_", "-")
    kind = "a whole number of steps N or LO:HI" if whole else "a number S or LO:HI"
    if key == "wheel_scale":
        kind = "a number S, R,L or LO:HI"

    def num(text: Any) -> Any:
        if isinstance(text, bool):
            raise UsageError(f"{flag}: expected {kind}, got {text!r}")
        if whole:
            if isinstance(text, int):
                return text
            if (steps := _delay_steps(text, ts)) is not None:
                return steps
            try:
                return int(str(text).strip())
            except ValueError:
                raise UsageError(f"{flag}: expected {kind}, got {text!r}{_as_time(text)}") from None
        if isinstance(text, (int, float)):
            return float(text)
        try:
            return float(str(text).strip())
        except ValueError:
            raise UsageError(f"{flag}: expected {kind}, got {text!r}") from None

    if isinstance(value, list):
        if key == "wheel_scale" and len(value) == 2:
            return [num(x) for x in value]
        raise UsageError(f"{flag}: expected {kind}, got {value!r}")
    if isinstance(value, str) and ":" in value:
        parts = value.split(":")
        if len(parts) != 2:
            raise UsageError(f"{flag}: expected {kind}, got {value!r}")
        lo, hi = num(parts[0]), num(parts[1])
        if lo > hi:
            raise UsageError(f"{flag}: the range is reversed (LO {lo} > HI {hi}), got {value!r}")
        return (lo, hi)
    if key == "wheel_scale" and isinstance(value, str) and "," in value:
        return [num(x) for x in floats(value, 2, flag)]
    return num(value)


def plant_from(opts: dict[str, Any], ts: float | None = None) -> tuple[Any, Any]:
    """``(Plant or None, PlantSpread or None)`` from the delay and scale options: a spread when
    any of them is a range, else a fixed plant (None when every one is left out). ``ts``, the
    reference's step, turns a delay given as a time into steps."""
    from ..plant import Plant, PlantSpread

    vals = {
        key: None if opts.get(key) is None else plant_value(key, opts[key], key == "delay", ts)
        for key in ("delay", "wheel_base_scale", "wheel_scale")
    }
    if all(v is None for v in vals.values()):
        return None, None
    d = 0 if vals["delay"] is None else vals["delay"]
    b = 1.0 if vals["wheel_base_scale"] is None else vals["wheel_base_scale"]
    ws = 1.0 if vals["wheel_scale"] is None else vals["wheel_scale"]
    if not any(isinstance(v, tuple) for v in (d, b, ws)):
        return Plant(delay_steps=d, wheel_base_scale=b, wheel_scale=ws), None
    if isinstance(ws, list):
        raise UsageError(
            "wheel-scale: a fixed R,L pair cannot go with a range of another plant option; give "
            "LO:HI (each wheel drawn in it) or one number"
        )

    def pair(x: Any) -> tuple[Any, Any]:
        return x if isinstance(x, tuple) else (x, x)

    spread = PlantSpread(delay_steps=pair(d), wheel_base_scale=pair(b), wheel_scale=pair(ws))
    return None, spread


def add_reference_options(g: Any) -> None:
    g.add_argument(
        "--reference",
        metavar="figure-eight|circle|line|PATH.csv|PATH.toml|PATH.json",
        help="a built-in shape, a CSV log (columns t,x,y[,theta]), a TOML file with a "
        "[reference] table of waypoints and limits, or a WPILib trajectory's JSON (PathWeaver's "
        "*.wpilib.json; sampled every --ts) (default figure-eight)",
    )
    g.add_argument("--radius", type=float, help="circle radius, figure-eight amplitude [m]")
    g.add_argument("--center", help="X,Y of the circle or figure-eight, start of the line [m]")
    g.add_argument("--speed", type=float, help="speed of the line or circle, start speed of the "
                   "figure-eight [m/s]")  # fmt: skip


_TABLE_KEYS = {
    "waypoints", "v_max", "a_max", "centripetal_max", "start_speed", "end_speed", "reversed", "ts",
    "wheel_speed_max", "use_robot", "continuous_curvature",
    "csv", "t", "x", "y", "theta", "smooth", *CSV_EXTRA_KEYS,
}  # fmt: skip


#: The reference files the command line reads, by suffix.
_FILES = (".csv", ".toml", ".json")


def reference_from(opts: dict[str, Any]) -> Any:
    """The reference the options name: a shape with --radius/--center/--speed, a CSV log, or a
    TOML [reference] table (also given inline as the config's [reference])."""
    from pathlib import Path

    from .. import Reference

    spec = opts.get("reference") or "figure-eight"
    if isinstance(spec, dict):
        return reference_table(spec, opts, Path("."), "config [reference]")
    spec = str(spec)
    kw = {k: opts[k] for k in ("ts", "duration", "direction") if opts.get(k) is not None}
    radius, center, speed = (opts.get(k) for k in ("radius", "center", "speed"))
    if spec not in _REFERENCES:
        shape_only = ("radius", radius), ("center", center), ("speed", speed)
        for name, value in (*shape_only, ("duration", opts.get("duration"))):
            if value is not None:
                raise UsageError(f"{name}: only for the built-in shapes {_REFERENCES}")
        path = Path(spec)
        if path.suffix.lower() in _FILES and not path.is_file():
            raise UsageError(
                f"reference: cannot read {spec!r}: No such file or directory{_nearby_file(path)}"
            )
        if path.suffix.lower() == ".csv":
            return Reference.from_csv(
                path,
                theta=_heading_column(path, "theta"),
                ts=opts.get("ts"),
                direction=opts.get("direction") or 1,
            )
        if path.suffix.lower() == ".json":  # a WPILib trajectory (PathWeaver's *.wpilib.json)
            return Reference.from_wpilib_json(path, ts=opts.get("ts") or 0.033)
        if path.suffix.lower() == ".toml":
            table = load_toml(path, "reference").get("reference")
            if not isinstance(table, dict):
                raise UsageError(f"reference: {spec!r} has no [reference] table")
            return reference_table(table, opts, path.parent, repr(spec))
        raise UsageError(
            f"reference: expected one of {', '.join(_REFERENCES)}, a .csv, .toml or .json file, "
            f"got {spec!r}{did_you_mean(spec, _REFERENCES) or _nearby_file(path)}"
        )
    if center is not None:
        xy = center if isinstance(center, list) else floats(center, 2, "center")
        if len(xy) != 2:
            raise UsageError(f"center: expected 2 numbers, got {center!r}")
        kw["start" if spec == "line" else "center"] = (float(xy[0]), float(xy[1]))
    if radius is not None:
        if spec == "line":
            raise UsageError("radius: only for circle and figure-eight")
        kw["radius" if spec == "circle" else "amplitude"] = (
            float(radius) if spec == "circle" else (float(radius), float(radius))
        )
    if speed is not None:
        if not (math.isfinite(speed) and speed > 0):
            back = "; --direction -1 drives in reverse" if speed < 0 else ""
            raise UsageError(f"speed: must be finite and > 0, got {speed}{back}")
        if spec == "line":
            kw["speed"] = float(speed)
        elif spec == "circle":
            kw["period"] = 2 * math.pi * float(kw.get("radius", 1.0)) / speed
        else:  # the figure-eight's speed at t = 0 is (2 pi / P) sqrt(ax^2 + 4 ay^2)
            ax, ay = kw.get("amplitude", (0.7, 0.7))
            kw["period"] = 2 * math.pi * math.hypot(ax, 2 * ay) / speed
    make: dict[str, Callable[..., Any]] = {
        "figure-eight": Reference.figure_eight,
        "circle": Reference.circle,
        "line": Reference.line,
    }
    return make[spec](**kw)


def _nearby_file(path: Any) -> str:
    """`` (did you mean DIR/NAME?)`` for the reference file in ``path``'s folder whose name
    is closest to ``path``'s (a typo: ``tb3.tom``, ``log.cvs``), or ``""``."""
    from .._format import closest

    try:
        names = [p.name for p in path.parent.iterdir() if p.suffix.lower() in _FILES]
    except OSError:
        return ""
    # 0.75, not 0.6: a shared suffix alone (x.csv, log.csv) is no resemblance.
    close = closest(path.name, names, cutoff=0.75)
    return f" (did you mean {path.with_name(close)}?)" if close else ""


def _heading_column(path: Any, name: str) -> str | None:
    """``name`` where the log has a column of that name (the command line's logs use their
    heading when they have one: without it the heading is the direction of motion, which a
    noisy log's positions give poorly at low speed); otherwise None."""
    from .._paths import csv_columns

    try:
        return name if name in csv_columns(path) else None
    except OSError:
        return None  # from_csv says what is wrong with the file


def reference_table(table: dict[str, Any], opts: dict[str, Any], base: Any, where: str) -> Any:
    from .. import Reference

    unknown = sorted(set(table) - _TABLE_KEYS)
    if unknown:
        named = ", ".join(f"{k}{did_you_mean(k, _TABLE_KEYS)}" for k in unknown)
        raise UsageError(f"reference: unknown key(s) {named} in {where}")
    t = dict(table)
    ts = t.pop("ts", opts.get("ts"))
    if "csv" in t:
        csv = base / str(t.pop("csv"))
        cols = {k: t.pop(k) for k in ("t", "x", "y", "theta", "smooth", *CSV_EXTRA_KEYS) if k in t}
        if t:
            raise UsageError(f"reference: {', '.join(sorted(t))} not used with csv in {where}")
        if "quaternion" not in cols:
            cols.setdefault("theta", _heading_column(csv, "theta"))
        return Reference.from_csv(csv, ts=ts, **cols)
    if "waypoints" not in t:
        raise UsageError(f"reference: {where} needs waypoints = [[x, y, theta], ...] or csv")
    for k in ("v_max", "a_max"):
        if k not in t:
            raise UsageError(f"reference: {where} needs {k}")
    use_robot = t.pop("use_robot", False)
    if not isinstance(use_robot, bool):
        # bool("false") is True: a quoted TOML boolean must not turn the robot on.
        raise UsageError(
            f"reference: use_robot must be true or false, got {use_robot!r} in {where}"
        )
    robot = robot_from(opts) if use_robot else None
    return Reference.from_waypoints(t.pop("waypoints"), ts=0.033 if ts is None else ts,
                                    robot=robot, **t)  # fmt: skip


def resume_hint(out: Any) -> str:
    """What an interrupted sweep or tune says: where its finished work is, and how to go on."""
    return f"what it finished is in {out / 'checkpoint'}; the same command with --resume goes on"


def robot_from(opts: dict[str, Any]) -> Any:
    from .. import Robot

    if opts.get("no_limits"):
        return None
    small = Robot.small()
    given = {
        k: float(opts[k])
        for k in ("wheel_base", "v_max", "w_max", "a_max", "wheel_speed_max")
        if opts.get(k) is not None
    }
    # The limits not given follow from those given as for one wheel speed (SPEC §1, like
    # Robot.from_wheels): --v-max 0.22 alone must not leave the small robot's 6.19 rad/s turns.
    base = given.get("wheel_base", small.wheel_base)
    wheel = given.get("wheel_speed_max", given.get("v_max", small.wheel_speed_max))
    return Robot(
        base,
        v_max=given.get("v_max", wheel),
        w_max=given.get("w_max", 2.0 * wheel / base if base > 0 else math.inf),
        a_max=given.get("a_max", small.a_max),
        wheel_speed_max=wheel,
    )


def _unknown_hint(key: str, value: Any, known: set[str]) -> str:
    """Why a config key is unknown: a misspelling, or a table (``[robot]``) around options that
    belong at the top level."""
    if isinstance(value, dict):
        inside = sorted(k.replace("-", "_") for k in value if k.replace("-", "_") in known)
        if inside:
            return (
                f" (a [{key}] table: the options are top-level keys named like the flags, "
                f"{inside[0]} = ... above every table)"
            )
    return did_you_mean(key, known)


def command_options(args: argparse.Namespace, keys: Iterable[str]) -> dict[str, Any]:
    """A command's options by key: each flag given, else the ``--config`` TOML file's value,
    else None; the file's keys checked against ``keys``."""
    keys = list(keys)
    cfg: dict[str, Any] = {}
    path = args.config
    if path is not None:
        cfg = {k.replace("-", "_"): v for k, v in load_toml(path, "config").items()}
        known = set(keys)
        unknown = sorted(set(cfg) - known)
        if unknown:
            named = ", ".join(f"{k}{_unknown_hint(k, cfg[k], known)}" for k in unknown)
            raise UsageError(f"config: unknown key(s) {named} in {path!r}")
    flags = {k: getattr(args, k, None) for k in keys}
    return {k: v if v is not None else cfg.get(k) for k, v in flags.items()}


def effort_weight_from(opts: dict[str, Any]) -> float:
    """``--effort-weight`` (or the config's ``effort_weight``) as a float, 0 when not given."""
    weight = opts["effort_weight"]
    if weight is None:
        return 0.0
    if isinstance(weight, bool) or not isinstance(weight, (int, float)):
        raise UsageError(f"effort-weight: expected a number, got {weight!r}")
    return float(weight)


def load_toml(path: Any, what: str) -> dict[str, Any]:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    try:
        with open(path, "rb") as f:
            out: dict[str, Any] = tomllib.load(f)
            return out
    except OSError as exc:
        raise UsageError(f"{what}: cannot read {str(path)!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{what}: {str(path)!r} is not valid TOML: {exc}") from None


def grid(text: Any, log: bool, name: str) -> Any:
    """A grid axis from ``START:STOP:COUNT[:lin|:log]`` (log-spaced unless ``:lin``) or a list."""
    import numpy as np

    if isinstance(text, list):
        return np.asarray(text, dtype=float)
    parts = str(text).split(":")
    if len(parts) == 4 and parts[3].strip().lower() in ("lin", "log"):
        log = parts.pop().strip().lower() == "log"
    if len(parts) != 3:
        raise UsageError(f"{name}: expected START:STOP:COUNT[:lin|:log], got {text!r}")
    try:
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UsageError(f"{name}: expected START:STOP:COUNT, got {text!r}") from None
    if n < 1:
        raise UsageError(f"{name}: COUNT must be >= 1, got {n}")
    if not (math.isfinite(a) and math.isfinite(b)) or (n > 1 and b <= a):
        raise UsageError(f"{name}: need finite START < STOP, got {text!r}")
    if log:
        if a <= 0:
            raise UsageError(
                f"{name}: log spacing needs START > 0, got {a} (append :lin for linear spacing)"
            )
        return np.geomspace(a, b, n)
    return np.linspace(a, b, n)


def law_from(opts: dict[str, Any]) -> Any:
    """The law of ``--law`` with its ``--law-param NAME=VALUE`` constants."""
    from .. import Law

    law = Law(opts["law"] or "linear")
    items = opts.get("law_param") or []
    for item in items if isinstance(items, list) else [items]:
        if not isinstance(item, str) or "=" not in item:
            raise UsageError(f"law-param: expected NAME=VALUE, got {item!r}")
        name, value = (t.strip() for t in item.split("=", 1))
        try:
            x = float(value)
        except ValueError:
            raise UsageError(f"law-param: {name}: expected a number, got {value!r}") from None
        law = law.with_param(name, x)
    return law


def axes_from(value: Any, log: bool) -> dict[str, Any]:
    """``--axis NAME=START:STOP:COUNT[:lin|:log]`` twice (a list of two strings in TOML) as the
    ``axes`` of :func:`wmr_fast.sweep`; the names are checked there."""
    items = value if isinstance(value, list) else [value]
    if len(items) != 2:
        raise UsageError(
            f"axis: give two --axis NAME=START:STOP:COUNT (one per map axis), got {len(items)}"
        )
    out: dict[str, Any] = {}
    for item in items:
        if not isinstance(item, str) or "=" not in item:
            raise UsageError(f"axis: expected NAME=START:STOP:COUNT[:lin|:log], got {item!r}")
        name, rng = (t.strip() for t in item.split("=", 1))
        if name in out:
            raise UsageError(f"axis: {name!r} given twice; the two axes must be different gains")
        try:
            out[name] = _delays(rng) if name == "delay_steps" else grid(rng, log, f"axis {name}")
        except UsageError:
            # A misspelt name first: its range may be meant for the right one (delay=0:3).
            from ..maps import GAIN_NAMES, LAW_PARAMETERS, PLANT_AXES

            known = (*GAIN_NAMES, *LAW_PARAMETERS, *PLANT_AXES)
            if name not in known:
                raise UsageError(
                    f"axis: unknown name {name!r}{did_you_mean(name, known)}; the names are "
                    f"{', '.join(known)}"
                ) from None
            raise
    return out


def _delays(text: str) -> Any:
    """A delay axis: ``LO:HI`` (every whole delay from LO to HI) or ``START:STOP:COUNT``,
    linearly spaced (whole numbers of steps, checked by the sweep)."""
    import numpy as np

    parts = text.split(":")
    if len(parts) == 2:
        try:
            lo, hi = int(parts[0]), int(parts[1])
        except ValueError:
            raise UsageError(
                f"axis delay_steps: expected LO:HI in whole steps, got {text!r}"
                + _axis_time_hint(parts[1])
            ) from None
        if not 0 <= lo <= hi:
            raise UsageError(f"axis delay_steps: need 0 <= LO <= HI, got {text!r}")
        return np.arange(lo, hi + 1, dtype=float)
    return grid(text, False, "axis delay_steps")


def json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


def format_gains(k: list[list[float]]) -> str:
    """``K`` as a Python literal, ready to paste."""
    return "[" + ", ".join("[" + ", ".join(f"{x:.6g}" for x in row) + "]" for row in k) + "]"


def triple(opts: dict[str, Any], key: str, default: tuple[float, ...]) -> tuple[float, ...]:
    """Three numbers from ``"a,b,c"`` or a TOML list, or ``default`` when not given."""
    v = opts.get(key)
    if v is None:
        return default
    vals = v if isinstance(v, list) else floats(v, 3, key.replace("_", "-"))
    if len(vals) != 3:
        raise UsageError(f"{key}: expected 3 numbers, got {v!r}")
    return tuple(float(x) for x in vals)


def out_dir(value: Any) -> Any:
    """The output folder, created and writable."""
    import os
    from pathlib import Path

    out = Path(value or "out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"out: cannot create {str(out)!r}: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise UsageError(f"out: {str(out)!r} is not writable")
    return out


def client_from(address: Any) -> Any:
    """A Dask client of the scheduler at ``address``, or None without one."""
    if not address:
        return None
    from dask.distributed import Client

    try:
        return Client(address, timeout="10s")
    except OSError as exc:
        raise UsageError(f"scheduler: cannot reach {address!r}: {exc}") from None
    except (ValueError, TypeError) as exc:  # a malformed address ("missing port number")
        raise UsageError(f"scheduler: {exc}; expected tcp://HOST:PORT") from None


def add_criteria_options(p: argparse.ArgumentParser) -> None:
    """What counts as converged and diverged (:class:`wmr_fast.Criteria`), alike in ``sweep``,
    ``tune`` and ``simulate``."""
    g = p.add_argument_group("what counts as converged (wmr_fast.Criteria)")
    g.add_argument("--position-tol", type=float, help="position tolerance [m] (default 0.02)")
    g.add_argument("--heading-tol", type=float, help="heading tolerance [rad] (default 0.05)")
    g.add_argument(
        "--window",
        type=float,
        help="converged: every sample of the last WINDOW seconds within both (default 1)",
    )
    g.add_argument(
        "--divergence-bound",
        type=float,
        help="diverged: a position error past this [m] (default 10)",
    )


#: The options of :func:`add_criteria_options`: :class:`wmr_fast.Criteria`'s fields.
CRITERIA_KEYS = tuple(f.name for f in fields(Criteria))


def criteria_from(opts: dict[str, Any]) -> Any:
    """:class:`wmr_fast.Criteria` from the flags given (its defaults for the others)."""
    return Criteria(**{k: opts[k] for k in CRITERIA_KEYS if opts.get(k) is not None})


def add_noise_options(p: argparse.ArgumentParser) -> None:
    """The disturbance flags, named alike in ``sweep`` and ``simulate``."""
    p.add_argument("--pose-noise", help="x,y,theta std of the measured pose (default off)")
    p.add_argument("--slip", type=float, help="relative wheel slip std (default 0)")
    p.add_argument("--lag", type=float, help="wheel time constant [s] (default 0)")


def noise_from(opts: dict[str, Any]) -> Any:
    from ..config import Noise

    v = opts.get("pose_noise")
    pose: tuple[float, ...]
    if v is None:
        pose = (0.0, 0.0, 0.0)
    else:
        vals = v if isinstance(v, list) else floats(v, 3, "pose-noise")
        if len(vals) != 3:
            raise UsageError(f"pose_noise: expected 3 numbers, got {v!r}")
        pose = tuple(float(x) for x in vals)
    return Noise(
        pose_std=pose,  # type: ignore[arg-type]
        slip_std=float(opts.get("slip") or 0.0),
        lag_tau=float(opts.get("lag") or 0.0),
    )
