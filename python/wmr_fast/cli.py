"""The ``wmr-fast`` command line: ``sweep``, ``tune``, ``simulate``, ``analyze`` and ``report``.

Errors in the user's input print one line on stderr and exit with status 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from . import __version__

Command = Callable[[argparse.Namespace], int]


class UsageError(Exception):
    """Bad command-line input: reported on one line, exit status 2."""


def _did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """`` (did you mean X?)`` for the closest candidate to a misspelt word, or ``""``."""
    import difflib

    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


class _Parser(argparse.ArgumentParser):
    """No abbreviations (``--sample`` is not ``--samples``), errors as :class:`UsageError`, and a
    "did you mean" for a misspelt flag or choice."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        ns, extras = super().parse_known_args(args, namespace)
        for x in extras:
            if x.startswith("-"):
                flag = x.split("=", 1)[0]
                hint = _did_you_mean(flag, self._option_string_actions)
                raise UsageError(f"{self.prog}: unrecognized argument {flag}{hint}")
        return ns, extras

    def error(self, message: str) -> None:  # type: ignore[override]
        import re

        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m and "did you mean" not in message:
            choices = re.findall(r"'([^']*)'", m.group(2)) or m.group(2).split(", ")
            message += _did_you_mean(m.group(1), choices)
        raise UsageError(message)


# --- shared options ------------------------------------------------------------------------------

_REFERENCES = ("figure-eight", "circle", "line")


def _floats(text: str, n: int, what: str) -> list[float]:
    try:
        vals = [float(v) for v in str(text).replace(",", " ").split()]
    except ValueError:
        raise UsageError(f"{what}: expected {n} numbers, got {text!r}") from None
    if len(vals) != n:
        raise UsageError(f"{what}: expected {n} numbers, got {text!r}")
    return vals


def _add_model_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("reference and robot")
    _add_reference_options(g)
    g.add_argument("--ts", type=float, help="sampling step Ts [s] (default 0.033)")
    g.add_argument("--duration", type=float, help="duration [s] (default: the reference's)")
    g.add_argument("--direction", type=int, choices=(1, -1), help="1 forward, -1 reverse")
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
    g = p.add_argument_group(
        "the real robot against the controller's model (docs/MODEL.md; a range LO:HI draws one "
        "robot per scenario or rollout from --seed)"
    )
    g.add_argument("--delay", metavar="N|LO:HI", help="actuation delay in whole steps (default 0)")
    g.add_argument(
        "--wheel-base-scale", metavar="S|LO:HI",
        help="real wheel base / the controller's (default 1)",
    )  # fmt: skip
    g.add_argument(
        "--wheel-scale", metavar="S|R,L|LO:HI",
        help="each wheel's ground speed / its command, both wheels or right,left (default 1)",
    )  # fmt: skip


def _plant_value(key: str, value: Any, whole: bool) -> Any:
    """A plant option: a number (fixed), ``"LO:HI"`` (a range, as a tuple) or, for
    ``wheel_scale``, ``"R,L"`` / ``[R, L]`` (a fixed pair, as a list)."""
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
            try:
                return int(str(text).strip())
            except ValueError:
                raise UsageError(f"{flag}: expected {kind}, got {text!r}") from None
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
        return [num(x) for x in _floats(value, 2, flag)]
    return num(value)


def _plant(opts: dict[str, Any]) -> tuple[Any, Any]:
    """``(Plant or None, PlantSpread or None)`` from the delay and scale options: a spread when
    any of them is a range, else a fixed plant (None when every one is left out)."""
    from .plant import Plant, PlantSpread

    vals = {
        key: None if opts.get(key) is None else _plant_value(key, opts[key], key == "delay")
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


def _add_reference_options(g: Any) -> None:
    g.add_argument(
        "--reference",
        metavar="figure-eight|circle|line|PATH.csv|PATH.toml",
        help="a built-in shape, a CSV log (columns t,x,y[,theta]) or a TOML file with a "
        "[reference] table of waypoints and limits (default figure-eight)",
    )
    g.add_argument("--radius", type=float, help="circle radius, figure-eight amplitude [m]")
    g.add_argument("--center", help="X,Y of the circle or figure-eight, start of the line [m]")
    g.add_argument("--speed", type=float, help="speed of the line or circle, start speed of the "
                   "figure-eight [m/s]")  # fmt: skip


_TABLE_KEYS = {
    "waypoints", "v_max", "a_max", "centripetal_max", "start_speed", "end_speed", "reversed", "ts",
    "wheel_speed_max", "use_robot", "csv", "t", "x", "y", "theta", "smooth",
}  # fmt: skip


def _reference(opts: dict[str, Any]) -> Any:
    """The reference the options name: a shape with --radius/--center/--speed, a CSV log, or a
    TOML [reference] table (also given inline as the config's [reference])."""
    from pathlib import Path

    from . import Reference

    spec = opts.get("reference") or "figure-eight"
    if isinstance(spec, dict):
        return _reference_table(spec, opts, Path("."), "config [reference]")
    spec = str(spec)
    kw = {k: opts[k] for k in ("ts", "duration", "direction") if opts.get(k) is not None}
    radius, center, speed = (opts.get(k) for k in ("radius", "center", "speed"))
    if spec not in _REFERENCES:
        shape_only = ("radius", radius), ("center", center), ("speed", speed)
        for name, value in (*shape_only, ("duration", opts.get("duration"))):
            if value is not None:
                raise UsageError(f"{name}: only for the built-in shapes {_REFERENCES}")
        path = Path(spec)
        if path.suffix.lower() == ".csv":
            return Reference.from_csv(path, ts=opts.get("ts"), direction=opts.get("direction") or 1)
        if path.suffix.lower() == ".toml":
            table = _load_toml(path, "reference").get("reference")
            if not isinstance(table, dict):
                raise UsageError(f"reference: {spec!r} has no [reference] table")
            return _reference_table(table, opts, path.parent, repr(spec))
        raise UsageError(
            f"reference: expected one of {', '.join(_REFERENCES)}, a .csv or a .toml file, "
            f"got {spec!r}"
        )
    if center is not None:
        xy = center if isinstance(center, list) else _floats(center, 2, "center")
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
            raise UsageError(f"speed: must be finite and > 0, got {speed}")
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


def _reference_table(table: dict[str, Any], opts: dict[str, Any], base: Any, where: str) -> Any:
    from . import Reference

    unknown = sorted(set(table) - _TABLE_KEYS)
    if unknown:
        raise UsageError(f"reference: unknown key(s) {', '.join(unknown)} in {where}")
    t = dict(table)
    ts = t.pop("ts", opts.get("ts"))
    if "csv" in t:
        csv = base / str(t.pop("csv"))
        cols = {k: t.pop(k) for k in ("t", "x", "y", "theta", "smooth") if k in t}
        if t:
            raise UsageError(f"reference: {', '.join(sorted(t))} not used with csv in {where}")
        return Reference.from_csv(csv, ts=ts, **cols)
    if "waypoints" not in t:
        raise UsageError(f"reference: {where} needs waypoints = [[x, y, theta], ...] or csv")
    for k in ("v_max", "a_max"):
        if k not in t:
            raise UsageError(f"reference: {where} needs {k}")
    use_robot = bool(t.pop("use_robot", False))
    robot = _robot(opts) if use_robot else None
    return Reference.from_waypoints(t.pop("waypoints"), ts=0.033 if ts is None else ts,
                                    robot=robot, **t)  # fmt: skip


def _robot(opts: dict[str, Any]) -> Any:
    from . import Robot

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


# --- sweep ---------------------------------------------------------------------------------------

_SWEEP_KEYS = {
    "k11", "k23", "log", "samples", "seed", "base_gains", "reference", "ts", "duration",
    "direction", "no_limits", "wheel_base", "v_max", "w_max", "a_max", "law", "init_spread",
    "pose_noise", "slip", "lag", "out", "resume", "scheduler", "threads", "tile_cells",
    "progress", "radius", "center", "speed", "wheel_speed_max", "delay", "wheel_base_scale",
    "wheel_scale", "axis", "effort_weight", "law_param",
}  # fmt: skip
_DEFAULT_RANGE = "0.5:80:48"
_RANGE_HELP = (
    "START:STOP:COUNT, log-spaced like the default grid (append :lin for linear spacing, :log "
    "to say it), or a list in a TOML config (default {default})"
)


def _add_sweep(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "sweep",
        help="Monte-Carlo stability map over (k11, k23) or any two gains: map.nc, map.png, "
        "summary.json",
        description="With no flags: figure-eight, the small robot's limits, a 48x48 log-spaced "
        "grid from 0.5 to 80 1/s, 128 scenarios per cell. Every flag may also come from "
        "--config FILE.toml (keys named like the flags, with underscores); flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    p.add_argument("--k11", help=_RANGE_HELP.format(default=_DEFAULT_RANGE))
    p.add_argument("--k23", help=_RANGE_HELP.format(default=_DEFAULT_RANGE))
    p.add_argument(
        "--axis", action="append", metavar="NAME=START:STOP:COUNT[:lin|:log]",
        help="instead of --k11/--k23: an axis over any gain k11 k12 k13 k21 k22 k23, given "
        "twice (the first is the map's x); log-spaced unless :lin, the other gains from "
        '--base-gains; in a TOML config axis = ["k22=1:40:24", "k23=0.5:80:24"]',
    )  # fmt: skip
    p.add_argument(
        "--effort-weight", type=float, metavar="W",
        help="weight of the effort term in the best cell's score: most converged first, then "
        "the smallest ise_p95 + W * saturated_fraction_mean (default 0)",
    )  # fmt: skip
    p.add_argument(
        "--log", action="store_true", default=None,
        help="log spacing of ranges without a :lin/:log suffix (the default already)",
    )  # fmt: skip
    p.add_argument("--samples", type=int, help="scenarios per cell (default 128)")
    p.add_argument("--seed", type=int, help="scenario seed (default 0)")
    p.add_argument("--base-gains", help="k11,k12,k13,k21,k22,k23 (default 0,0,0,0,5,0)")
    p.add_argument("--init-spread", help="along,across,heading half-widths (default 0.2,0.2,0.5)")
    _add_noise_options(p)
    _add_model_options(p)
    p.add_argument("--out", help="output folder (default ./out)")
    p.add_argument("--resume", action="store_true", default=None, help="keep finished tiles")
    p.add_argument("--scheduler", help="address of a Dask scheduler to run the tiles on")
    p.add_argument("--threads", type=int, help="threads per tile (default: every core)")
    p.add_argument("--tile-cells", type=int, help="cells per tile (default: ~16M robot-steps)")
    p.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None,
        help="progress bar (default: when stderr is a terminal)",
    )  # fmt: skip
    p.set_defaults(run=_run_sweep)


def _load_config(path: str | None, keys: Iterable[str] = _SWEEP_KEYS) -> dict[str, Any]:
    if path is None:
        return {}
    cfg = _load_toml(path, "config")
    cfg = {k.replace("-", "_"): v for k, v in cfg.items()}
    known = set(keys)
    unknown = sorted(set(cfg) - known)
    if unknown:
        named = ", ".join(f"{k}{_did_you_mean(k, known)}" for k in unknown)
        raise UsageError(f"config: unknown key(s) {named} in {path!r}")
    return cfg


def _load_toml(path: Any, what: str) -> dict[str, Any]:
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


def _grid(text: Any, log: bool, name: str) -> Any:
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


def _law(opts: dict[str, Any]) -> Any:
    """The law of ``--law`` with its ``--law-param NAME=VALUE`` constants."""
    from . import Law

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


def _axes(value: Any, log: bool) -> dict[str, Any]:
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
        out[name] = _grid(rng, log, f"axis {name}")
    return out


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def _import_writers() -> None:
    # Also what the first drawing would load: contours and PIL's image plugins.
    import contourpy  # noqa: F401
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import netCDF4  # noqa: F401
    from PIL import Image

    Image.preinit()


def _attr(ds: Any, key: str) -> Any:
    import json

    v = ds.attrs[key]
    return json.loads(v) if isinstance(v, str) else v


def _format_gains(k: list[list[float]]) -> str:
    """``K`` as a Python literal, ready to paste."""
    return "[" + ", ".join("[" + ", ".join(f"{x:.6g}" for x in row) + "]" for row in k) + "]"


def _triple(opts: dict[str, Any], key: str, default: tuple[float, ...]) -> tuple[float, ...]:
    """Three numbers from ``"a,b,c"`` or a TOML list, or ``default`` when not given."""
    v = opts.get(key)
    if v is None:
        return default
    vals = v if isinstance(v, list) else _floats(v, 3, key.replace("_", "-"))
    if len(vals) != 3:
        raise UsageError(f"{key}: expected 3 numbers, got {v!r}")
    return tuple(float(x) for x in vals)


def _out_dir(value: Any) -> Any:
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


def _client(address: Any) -> Any:
    """A Dask client of the scheduler at ``address``, or None without one."""
    if not address:
        return None
    from dask.distributed import Client

    try:
        return Client(address, timeout="10s")
    except OSError as exc:
        raise UsageError(f"scheduler: cannot reach {address!r}: {exc}") from None


def _run_sweep(args: argparse.Namespace) -> int:
    import json
    import os
    import time

    from .checkpoint import atomic_write_bytes
    from .config import Law
    from .maps import best_cell, best_cell_warnings, best_gains, score_text
    from .plot import plot_map
    from .sweep import run_sweep

    t0 = time.perf_counter()
    cfg = _load_config(args.config)
    opts = {k: getattr(args, k, None) for k in _SWEEP_KEYS}
    opts = {k: (v if v is not None else cfg.get(k)) for k, v in opts.items()}
    # Log spacing is the default, as the default grid's; ":lin" asks for linear.
    axes = None
    if opts["axis"] is not None:
        given = [f"--{k}" for k in ("k11", "k23") if opts[k] is not None]
        if given:
            raise UsageError(f"axis: give --axis twice or {'/'.join(given)}, not both")
        axes = _axes(opts["axis"], True)
        k11 = k23 = None
    else:
        k11 = _grid(opts["k11"] or _DEFAULT_RANGE, True, "k11")
        k23 = _grid(opts["k23"] or _DEFAULT_RANGE, True, "k23")
    weight = opts["effort_weight"]
    if weight is not None and (isinstance(weight, bool) or not isinstance(weight, (int, float))):
        raise UsageError(f"effort-weight: expected a number, got {weight!r}")
    weight = 0.0 if weight is None else float(weight)
    base = opts["base_gains"]
    base = [0, 0, 0, 0, 5, 0] if base is None else base
    base = base if isinstance(base, list) else _floats(base, 6, "base-gains")
    if len(base) != 6:
        raise UsageError(f"base-gains: expected 6 numbers, got {base!r}")

    noise = _noise(opts)
    ref = _reference(opts)
    robot = _robot(opts)
    plant, spread = _plant(opts)
    out = _out_dir(opts["out"])
    # The writers' imports (matplotlib ~0.4 s, netCDF4 ~0.1 s) overlap the tiles, which run in
    # Rust without the GIL; a short switch interval hands the GIL back to the sweep between its
    # Rust calls at once rather than after up to 5 ms of importing.
    sys.setswitchinterval(0.0005)
    threading.Thread(target=_import_writers, daemon=True).start()
    client = _client(opts["scheduler"])
    try:
        ds = run_sweep(
            ref,
            k11,
            k23,
            axes=axes,
            effort_weight=weight,
            samples=opts["samples"] if opts["samples"] is not None else 128,
            seed=opts["seed"] if opts["seed"] is not None else 0,
            base_gains=[base[:3], base[3:]],
            robot=robot,
            law=_law(opts),
            init_spread=_triple(opts, "init_spread", (0.2, 0.2, 0.5)),
            noise=noise,
            threads=opts["threads"],
            executor=client,
            checkpoint=str(out / "checkpoint"),
            progress=opts["progress"],
            tile_cells=opts["tile_cells"],
            resume=bool(opts["resume"]),
            plant=plant,
            plant_spread=spread,
        )
    finally:
        if client is not None:
            client.close()
    t_map = time.perf_counter()
    best = best_cell(ds)
    tmp = out / ".map.nc.tmp"
    try:
        ds.to_netcdf(tmp)
        os.replace(tmp, out / "map.nc")
        plot_map(ds, out / ".map.png.tmp.png", best=best)
        os.replace(out / ".map.png.tmp.png", out / "map.png")
    except OSError as exc:
        raise UsageError(f"out: cannot write to {str(out)!r}: {exc.strerror or exc}") from None
    t_end = time.perf_counter()
    timings = json.loads(ds.attrs["timings"])
    timings.update(
        {"files_s": t_end - t_map, "total_s": t_end - t0,
         "robot_steps_per_s": timings["robot_steps"] / max(timings["tiles_s"], 1e-9)}
    )  # fmt: skip
    if "rollouts_s" in timings:  # tiles run here (not on a cluster)
        timings["non_rollout_share_of_sweep"] = 1.0 - timings["rollouts_s"] / timings["sweep_s"]
        timings["non_rollout_share_of_total"] = 1.0 - timings["rollouts_s"] / timings["total_s"]
    gains = best_gains(ds, best)
    xn, yn = ds.names
    # The best cell's law: the map's, with the best values of any of its own parameters.
    law = Law(**_attr(ds, "law"))
    law = law.with_params({n: float(best[n]) for n in (xn, yn) if n in law.params()})
    law_out = {"name": law.name, **law.params()}
    best_out: dict[str, Any] = {
        **best,
        "gains": gains if law.uses_gains else None,
        "law": law_out,
    }
    cautions = best_cell_warnings(ds, best)
    summary = {
        "best": best_out,
        "warnings": cautions,
        "score": score_text(weight),
        "effort_weight": weight,
        "axes": [xn, yn],
        "timings": timings,
        "inputs": {k: _attr(ds, k) for k in ("reference", "robot", "law", "criteria", "noise",
                   "seed", "samples", "init_spread", "base_gains", "plant", "linear_delay_steps",
                   "version", "engine")},
        "grid": {xn: ds.x.tolist(), yn: ds.y.tolist()},
        "files": {"map": "map.nc", "picture": "map.png"},
    }  # fmt: skip
    atomic_write_bytes(out / "summary.json", json.dumps(_json_safe(summary), indent=2).encode())
    b = best_out
    print(
        f"map of {ds.x.size}x{ds.y.size} cells over ({xn}, {yn}) x {ds.initial_pose.shape[0]} "
        f"scenarios in "
        f"{timings['tiles_s']:.2f} s ({timings['robot_steps_per_s'] / 1e6:.0f} M robot-steps/s)"
    )
    what = "best gains" if b["converged_fraction"] > 0 else "least bad gains (none converged)"
    print(
        f"{what}: {xn}={b[xn]:.4g} {yn}={b[yn]:.4g} "
        f"(converged {100 * b['converged_fraction']:.0f}%, ISE p95 {b['ise_p95']:.3g}"
        + (
            f", saturated {100 * b['saturated_fraction_mean']:.0f}%, score {b['score']:.3g}"
            if weight
            else ""
        )
        + "); "
        + (
            f"K = {_format_gains(gains)}, law {law.name}"
            if law.uses_gains
            else f"law {law.name}("
            + ", ".join(f"{k}={v:.4g}" for k, v in law.params().items())
            + ")"
        )
    )
    for text in cautions:
        print(f"warning: {text}")
    if "rollouts_s" in timings:
        parts = {k: timings[f"{k}_s"] for k in ("total", "rollouts", "analysis", "files")}
        rest = parts["total"] - parts["rollouts"] - parts["analysis"] - parts["files"]
        print(
            f"of {parts['total']:.2f} s: rollouts {parts['rollouts']:.2f} s, linear analysis "
            f"{parts['analysis']:.2f} s, map and picture files {parts['files']:.2f} s, "
            f"the rest {rest:.2f} s"
        )
    print(f"wrote {out / 'map.nc'}, {out / 'map.png'}, {out / 'summary.json'}")
    return 0


# --- tune ----------------------------------------------------------------------------------------


def _add_tune(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "tune",
        help="robust gains by CMA-ES over Monte-Carlo scenarios, compared on fresh ones: "
        "tuned.json, tune.png",
        description="With no flags: the figure-eight, the small robot's limits, all six gains "
        "of the linear law from the default map's best cell, 128 training scenarios, then a "
        "table against the map's best cell, the book's scheduled law, LTV, RAMSETE and LQR on "
        "1024 held-out scenarios (seed + 1). Every flag may also come from --config FILE.toml "
        "(keys named like the flags, with underscores); flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    p.add_argument(
        "--params", metavar="NAME,NAME,...",
        help="the gains to tune, from k11 k12 k13 k21 k22 k23 (default all six), or a peer "
        "law's constants (default all); a list in TOML",
    )  # fmt: skip
    p.add_argument(
        "--budget", type=int, metavar="N",
        help="most candidate gains evaluated, the start included (default 3000)",
    )  # fmt: skip
    p.add_argument(
        "--start", metavar="K11,K12,K13,K21,K22,K23",
        help="gains to start from (default: the best cell of the default map)",
    )  # fmt: skip
    p.add_argument(
        "--effort-weight", type=float, metavar="W",
        help="weight of the saturated fraction in the objective (default 0)",
    )  # fmt: skip
    p.add_argument("--samples", type=int, help="training scenarios (default 128)")
    p.add_argument(
        "--validation-samples", type=int, help="held-out scenarios (default 8 x samples)"
    )
    p.add_argument(
        "--seed", type=int, help="seed of the training scenarios and the search (default 0)"
    )
    p.add_argument("--init-spread", help="along,across,heading half-widths (default 0.2,0.2,0.5)")
    _add_noise_options(p)
    _add_model_options(p)
    law = next(a for a in p._actions if a.dest == "law")
    law.help = (
        "the law to tune: linear (its gains, the default), or scheduled, ramsete, ltv, lqr "
        "(their constants, from --law-param's values or the defaults); nonlinear is refused"
    )
    p.add_argument("--out", help="output folder (default ./out)")
    p.add_argument("--scheduler", help="address of a Dask scheduler to evaluate generations on")
    p.add_argument("--threads", type=int, help="threads per call (default: every core)")
    p.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None,
        help="progress bars (default: when stderr is a terminal)",
    )  # fmt: skip
    keys = {a.dest for a in p._actions if a.option_strings and a.dest not in ("help", "config")}
    p.set_defaults(run=_run_tune, config_keys=frozenset(keys))


def _names(value: Any) -> Any:
    """``--params k11,k22`` (or a TOML list) as a list of names; checked by tune."""
    if value is None or isinstance(value, list):
        return value
    return str(value).replace(",", " ").split()


def _run_tune(args: argparse.Namespace) -> int:
    import json

    from .checkpoint import atomic_write_bytes
    from .plot import plot_tune
    from .signature import engine_signature
    from .sweep import _plant_state, _reference_state, _robot_state
    from .tune import tune

    cfg = _load_config(args.config, args.config_keys)
    opts: dict[str, Any] = {k: getattr(args, k, None) for k in args.config_keys}
    opts = {k: (v if v is not None else cfg.get(k)) for k, v in opts.items()}
    start = opts["start"]
    if start is not None:
        flat = start if isinstance(start, list) else _floats(start, 6, "start")
        if len(flat) != 6:
            raise UsageError(f"start: expected 6 numbers, got {start!r}")
        start = [flat[:3], flat[3:]]
    weight = opts["effort_weight"]
    if weight is not None and (isinstance(weight, bool) or not isinstance(weight, (int, float))):
        raise UsageError(f"effort-weight: expected a number, got {weight!r}")
    ref = _reference(opts)
    robot = _robot(opts)
    plant, spread = _plant(opts)
    noise = _noise(opts)
    init_spread = _triple(opts, "init_spread", (0.2, 0.2, 0.5))
    law = _law(opts)
    out = _out_dir(opts["out"])
    seed = opts["seed"] if opts["seed"] is not None else 0
    client = _client(opts["scheduler"])
    try:
        r = tune(
            ref,
            law=law,
            params=_names(opts["params"]),
            robot=robot,
            plant=plant,
            plant_spread=spread,
            noise=noise,
            init_spread=init_spread,
            samples=opts["samples"] if opts["samples"] is not None else 128,
            seed=seed,
            budget=opts["budget"],
            executor=client,
            progress=opts["progress"],
            effort_weight=0.0 if weight is None else float(weight),
            start=start,
            threads=opts["threads"],
            validation_samples=opts["validation_samples"],
        )
    finally:
        if client is not None:
            client.close()
    from dataclasses import asdict

    doc = {
        **r.as_dict(),
        "robot": _robot_state(robot),
        "plant": _plant_state(plant, spread),
        "reference": _reference_state(ref),
        "noise": asdict(noise),
        "init_spread": list(init_spread),
        "effort_weight": 0.0 if weight is None else float(weight),
        "version": __version__,
        "engine": engine_signature(),
        "files": {"picture": "tune.png"},
    }
    try:
        atomic_write_bytes(out / "tuned.json", json.dumps(_json_safe(doc), indent=2).encode())
        plot_tune(r, out / ".tune.tmp.png", subtitle=_tune_subtitle(ref, robot, plant, spread))
        (out / ".tune.tmp.png").replace(out / "tune.png")
    except OSError as exc:
        raise UsageError(f"out: cannot write to {str(out)!r}: {exc.strerror or exc}") from None
    print(
        f"tuned {', '.join(r.params)} in {r.evaluations} evaluations ({len(r.history)} "
        f"generations) on {r.samples} scenarios; {r.timings['total_s']:.1f} s (map "
        f"{r.timings['map_s']:.1f} s, search {r.timings['search_s']:.1f} s, table "
        f"{r.timings['validation_s']:.1f} s)"
    )
    print(f"on {r.validation_samples} held-out scenarios (seed {r.validation_seed}):")
    print(r.table_text())
    if r.law.uses_gains:
        print(f"K = {_format_gains(r.gains.tolist())}, law {r.law.name}")
    else:
        consts = ", ".join(f"{k}={v:.6g}" for k, v in r.law.params().items())
        print(f"law {r.law.name}: {consts}")
    for text in r.warnings:
        print(f"warning: {text}")
    print(f"wrote {out / 'tuned.json'}, {out / 'tune.png'}")
    return 0


def _tune_subtitle(ref: Any, robot: Any, plant: Any, spread: Any) -> str:
    """The reference (with its peak speed) and the robot's limits as the map's subtitle gives
    them, and the plant on a line of its own."""
    import numpy as np

    from .plot import plant_text, reference_text, robot_text
    from .sweep import _plant_state, _reference_state, _robot_state

    speed = float(np.abs(ref.v).max())
    line = f"{reference_text(_reference_state(ref), speed)} · {robot_text(_robot_state(robot))}"
    state = _plant_state(plant, spread)
    plant_line = plant_text({"plant": state}) if state is not None else ""
    return "\n".join(p for p in (line, plant_line) if p)


# --- simulate ------------------------------------------------------------------------------------


_SIMULATE_DEFAULTS: dict[str, Any] = {
    "k11": 2.0, "k12": 0.0, "k13": 0.0, "k21": 0.0, "k22": 5.0, "k23": 5.0,
    "pose": ["1.1,0.8,0"], "seed": 0,
}  # fmt: skip


def _add_noise_options(p: argparse.ArgumentParser) -> None:
    """The disturbance flags, named alike in ``sweep`` and ``simulate``."""
    p.add_argument("--pose-noise", help="x,y,theta std of the measured pose (default off)")
    p.add_argument("--slip", type=float, help="relative wheel slip std (default 0)")
    p.add_argument("--lag", type=float, help="wheel time constant [s] (default 0)")


def _noise(opts: dict[str, Any]) -> Any:
    from .config import Noise

    v = opts.get("pose_noise")
    pose: tuple[float, ...]
    if v is None:
        pose = (0.0, 0.0, 0.0)
    else:
        vals = v if isinstance(v, list) else _floats(v, 3, "pose-noise")
        if len(vals) != 3:
            raise UsageError(f"pose_noise: expected 3 numbers, got {v!r}")
        pose = tuple(float(x) for x in vals)
    return Noise(
        pose_std=pose,  # type: ignore[arg-type]
        slip_std=float(opts.get("slip") or 0.0),
        lag_tau=float(opts.get("lag") or 0.0),
    )


def _add_simulate(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "simulate",
        help="one or a few rollouts: metrics, a PNG and a CSV",
        description="Every flag may also come from --config FILE.toml (keys named like the "
        'flags, with underscores; pose as a list of "X,Y,THETA" strings or of triples); '
        "flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    for name, default in _SIMULATE_DEFAULTS.items():
        if name.startswith("k"):
            p.add_argument(f"--{name}", type=float, help=f"gain (default {default})")
    p.add_argument(
        "--pose",
        action="append",
        help="initial pose X,Y,THETA [m, m, rad]; repeat for more rollouts (default the book's "
        "1.1,0.8,0)",
    )
    _add_noise_options(p)
    p.add_argument("--seed", type=int, help="seed of the noise streams (default 0)")
    _add_model_options(p)
    p.add_argument("--out", help="folder for rollout.png and rollout.csv (default: print only)")
    keys = {a.dest for a in p._actions if a.option_strings and a.dest not in ("help", "config")}
    p.set_defaults(run=_run_simulate, config_keys=frozenset(keys))


def _poses(value: Any) -> Any:
    import numpy as np

    items = value if isinstance(value, list) else [value]
    if len(items) == 3 and all(isinstance(x, (int, float)) for x in items):
        items = [items]  # one pose as a TOML list of numbers
    rows = []
    for item in items:
        if isinstance(item, list):
            if len(item) != 3:
                raise UsageError(f"pose: expected 3 numbers, got {item!r}")
            rows.append([float(x) for x in item])
        else:
            rows.append(_floats(item, 3, "pose"))
    if not rows:
        raise UsageError("pose: expected at least one X,Y,THETA")
    return np.array(rows)


def _run_simulate(args: argparse.Namespace) -> int:
    from . import simulate

    cfg = _load_config(args.config, args.config_keys)
    opts: dict[str, Any] = {k: getattr(args, k, None) for k in args.config_keys}
    opts = {k: (v if v is not None else cfg.get(k)) for k, v in opts.items()}
    opts = {k: (v if v is not None else _SIMULATE_DEFAULTS.get(k)) for k, v in opts.items()}
    ref = _reference(opts)
    robot = _robot(opts)
    try:
        gains = [[float(opts[f"k{i}{j}"]) for j in (1, 2, 3)] for i in (1, 2)]
    except (TypeError, ValueError):
        raise UsageError("gains: k11..k23 must be numbers") from None
    poses = _poses(opts["pose"])
    law = _law(opts)
    seed = opts["seed"]
    plant, spread = _plant(opts)
    if spread is not None:  # one robot per rollout, drawn as a sweep draws its scenarios'
        from .plant import Plant

        plant = Plant.from_table(spread.draw(seed, poses.shape[0]))
    r = simulate(
        ref, gains, poses, robot=robot, law=law, record=True, noise=_noise(opts), seed=seed,
        plant=plant,
    )  # fmt: skip
    print(f"reference  {ref.kind}, Ts={ref.ts} s, N={ref.steps}; robot {robot}")
    if plant is not None:
        for b, row in enumerate(plant.table):
            which = f"rollout {b}" if len(plant) > 1 else "every rollout"
            print(
                f"plant      {which}: delay {int(row[0])} step{'' if row[0] == 1 else 's'}, "
                f"wheel base x{row[1]:.6g}, "
                f"wheels x{row[2]:.6g} (R) x{row[3]:.6g} (L)"
            )
    for b in range(len(r)):
        e = r.final_error[b]
        print(
            f"rollout {b}: ise={r.ise[b]:.6g} m^2 s  final e=({e[0]:.2e} m, {e[1]:.2e} m, "
            f"{e[2]:.2e} rad)  converged={bool(r.converged[b])}  diverged={bool(r.diverged[b])}"
            f"  settling={r.settling_time[b]:.3f} s  saturated={100 * r.saturated_fraction[b]:.1f}%"
        )
    if opts["out"]:
        _write_rollouts(opts["out"], ref, robot, r, plant)
    return 0


def _default_wheel_base() -> float:
    from . import Robot

    return float(Robot().wheel_base)


def _write_rollouts(folder: str, ref: Any, robot: Any, r: Any, plant: Any = None) -> None:
    import os
    from pathlib import Path

    import numpy as np

    from .checkpoint import atomic_write_bytes
    from .plot import plot_rollout
    from .tracking import tracking_errors

    out = Path(folder)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"out: cannot create {folder!r}: {exc.strerror}") from None
    e = tracking_errors(ref, r.poses)
    n = ref.steps
    half0 = (robot.wheel_base if robot is not None else _default_wheel_base()) / 2
    rows = []
    for b in range(len(r)):
        # The wheels' ground speeds: on the real wheel base s_B L with a plant.
        half = half0 if plant is None else half0 * plant.table[min(b, len(plant) - 1), 1]
        u = np.vstack([r.inputs[b], np.full((1, 2), np.nan)])  # no input after the last sample
        wheels = np.column_stack([u[:, 0] + u[:, 1] * half, u[:, 0] - u[:, 1] * half])
        rows.append(
            np.column_stack(
                [
                    np.full(n + 1, b),
                    ref.t,
                    ref.x,
                    ref.y,
                    ref.theta,
                    ref.v,
                    ref.w,
                    r.poses[b],
                    e[b],
                    u,
                    wheels,
                ]
            )  # fmt: skip
        )
    # Units: t [s]; x, y [m]; theta, e3 [rad]; v, v_R, v_L [m/s]; w [rad/s]; e1, e2 [m]. The
    # inputs (v, w) are the ones the robot drove with after the limits, held from t to t + Ts.
    header = "rollout,t,x_r,y_r,theta_r,v_r,w_r,x,y,theta,e1,e2,e3,v,w,v_R,v_L"
    import io

    buf = io.StringIO()
    np.savetxt(buf, np.vstack(rows), delimiter=",", header=header, comments="", fmt="%.10g")
    try:
        atomic_write_bytes(out / "rollout.csv", buf.getvalue().encode())
        plot_rollout(ref, r.poses, r.inputs, robot, out / ".rollout.tmp.png")
        os.replace(out / ".rollout.tmp.png", out / "rollout.png")
    except OSError as exc:
        raise UsageError(f"out: cannot write to {folder!r}: {exc.strerror or exc}") from None
    print(f"wrote {out / 'rollout.png'} and {out / 'rollout.csv'}")


# --- analyze -------------------------------------------------------------------------------------


def _add_analyze(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "analyze",
        help="linear analysis: controllability, frozen poles, the paper's rule, exact verdicts",
    )
    _add_reference_options(p)
    defaults = {"k11": 2.0, "k12": 0.0, "k13": 0.0, "k21": 0.0, "k22": 5.0, "k23": 5.0}
    for name, value in defaults.items():
        p.add_argument(
            f"--{name}", type=float, default=value, help=f"gain {name} (default {value:g})"
        )
    p.add_argument(
        "--law",
        choices=("linear", "scheduled", "nonlinear"),
        default="linear",
        help="control law (default linear)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the results as JSON (an overflowed radius as Infinity, as Python writes it)",
    )
    p.add_argument("--delay", type=int, default=0, help="actuation delay in steps (default 0)")
    p.set_defaults(run=_run_analyze)


def _analysis(args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from . import analysis

    ref = _reference(vars(args))
    gains = [[args.k11, args.k12, args.k13], [args.k21, args.k22, args.k23]]
    rank = analysis.controllability_rank(ref.v, ref.w)
    frozen = analysis.frozen_poles(gains, ref, law=args.law)
    paper = analysis.paper_criterion(gains, ref, law=args.law)
    sampled = analysis.sampled_spectral_radius(gains, ref, law=args.law, delay_steps=args.delay)
    floquet = None if ref.period is None else analysis.floquet_multipliers(gains, ref, law=args.law)
    worst_bound = int(np.argmax(paper.bound))
    return {
        "reference": {
            "kind": ref.kind,
            "ts": ref.ts,
            "steps": ref.steps,
            "period": ref.period,
        },
        "law": args.law,
        "gains": gains,
        "controllability_rank": {"min": int(rank.min()), "max": int(rank.max())},
        "frozen": {
            "worst_real": frozen.worst_real,
            "worst_time": frozen.worst_time,
            "stable_samples": int(paper.frozen_ok.sum()),
        },
        "paper_rule": {
            "holds": paper.holds,
            "ok_samples": int(paper.ok.sum()),
            "max_bound": float(paper.bound[worst_bound]),
            "max_bound_time": float(ref.t[worst_bound]),
        },
        "samples": len(ref),
        "sampled_spectral_radius": sampled,
        "delay_steps": args.delay,
        "floquet_multipliers": None
        if floquet is None
        else [{"re": float(z.real), "im": float(z.imag), "abs": float(abs(z))} for z in floquet],
    }


def _verdict(stable: bool) -> str:
    return "stable" if stable else "UNSTABLE"


def _run_analyze(args: argparse.Namespace) -> int:
    import json

    r = _analysis(args)
    if args.json:
        print(json.dumps(r, indent=2, allow_nan=True))
        return 0
    ref, n = r["reference"], r["samples"]
    k = r["gains"]
    fr, pr = r["frozen"], r["paper_rule"]
    period = "not periodic" if ref["period"] is None else f"period {ref['period']:g} s"
    print(f"reference        {ref['kind']}, Ts={ref['ts']} s, N={ref['steps']}, {period}")
    print(f"gains            K = {k}, law {r['law']}")
    rank = r["controllability_rank"]
    print(
        f"controllability  rank of [B, AB, A^2B] along the reference: min {rank['min']}, "
        f"max {rank['max']}"
    )
    print(
        f"frozen poles     worst real part {fr['worst_real']:.4g} 1/s at "
        f"t={fr['worst_time']:.3f} s; stable at {fr['stable_samples']} of {n} samples"
    )
    print(
        f"paper's rule     k11 > bound at {pr['ok_samples']} of {n} samples (largest bound "
        f"{pr['max_bound']:.4g} at t={pr['max_bound_time']:.3f} s): "
        f"{'holds' if pr['holds'] else 'fails'}"
    )
    rho, d = r["sampled_spectral_radius"], r["delay_steps"]
    delayed = f" with {d} step{'s' if d > 1 else ''} of delay" if d else ""
    print(
        f"sampled loop     spectral radius of the {ref['steps']}-step product{delayed} {rho:.4g}: "
        f"{_verdict(rho < 1)}"
    )
    fm = r["floquet_multipliers"]
    if fm is None:
        print("Floquet          n/a (the reference is not periodic)")
    else:
        mult = ", ".join(f"{z['re']:.4g}{z['im']:+.3g}j" for z in fm)
        print(f"Floquet          multipliers {mult}: {_verdict(fm[0]['abs'] < 1)}")
    print(_ANALYZE_NOTE)
    return 0


_ANALYZE_NOTE = """\
reading          the paper's rule is its eqs. 15-17 as printed (with their sign slip, k23 taken
                 as 0) and frozen poles are a heuristic for a time-varying loop: neither is a
                 stability verdict. The exact linear verdicts are the sampled loop's radius (< 1:
                 small errors shrink, with the loop sampled every Ts as it runs) and, on a
                 periodic reference, the Floquet multipliers (continuous time). None of them sees
                 the robot's limits: 'wmr-fast sweep' runs the real loop (docs/MODEL.md)."""


# --- report --------------------------------------------------------------------------------------


def _add_report(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "report",
        help="one self-contained HTML page from a sweep's output folder",
        description="Reads DIR/map.nc and DIR/summary.json (and DIR/map.png) written by "
        "'wmr-fast sweep --out DIR' and writes one HTML file with every image inlined: the map, "
        "the best gains ready to paste, rollouts of the best cell's worst scenarios, a table of "
        "the best cells.",
    )
    p.add_argument("dir", metavar="DIR", help="a sweep's output folder")
    p.add_argument("--out", help="the HTML file (default DIR/report.html)")
    p.set_defaults(run=_run_report)


def _run_report(args: argparse.Namespace) -> int:
    from .report import write_report

    path = write_report(args.dir, args.out)
    print(f"wrote {path}")
    return 0


# --- entry point ---------------------------------------------------------------------------------

_COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [
    _add_sweep,
    _add_tune,
    _add_simulate,
    _add_analyze,
    _add_report,
]


def build_parser() -> _Parser:
    parser = _Parser(prog="wmr-fast", description=__doc__)
    parser.add_argument("--version", action="version", version=f"wmr-fast {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def _report_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Each warning of a run (the unit sanity checks, say) once, on one line of stderr."""
    seen = set()
    for w in caught:
        text = " ".join(str(w.message).split())
        if text not in seen:
            seen.add(text)
            print(f"wmr-fast: warning: {text}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        # Warnings are held until the run succeeds: an error stays the one line on stderr.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            args = build_parser().parse_args(argv)
            run: Command = args.run
            rc = run(args)
        _report_warnings(caught)
        return rc
    except (UsageError, ValueError, TypeError, OSError) as exc:
        # One line, whatever the message holds (user text may carry newlines).
        print("wmr-fast: error: " + " ".join(str(exc).split()), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wmr-fast: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
