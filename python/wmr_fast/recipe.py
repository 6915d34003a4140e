"""How to rebuild a map's reference, robot and law: Python expressions and ``wmr-fast`` flags for
the report's "ready to paste" lines, each checked against the map's own before it is offered.

A recipe that does not rebuild the very thing (a reference from samples without an origin, a
built-in shape the flags cannot express, a waypoint path timed for another robot than the
map's) is None, and the report says so instead of printing lines that would run another case.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

from ._paths import CSV_EXTRA_KEYS

__all__ = [
    "law_flags", "law_python", "reference_cli", "reference_python", "robot_flags", "robot_python",
]  # fmt: skip


def _num(x: float, python: bool = False) -> str:
    """A float that reads back to the same bits (``repr``); infinity as Python code, or the CLI
    and TOML, write it."""
    x = float(x)
    if math.isinf(x):
        return ("" if x > 0 else "-") + ("float('inf')" if python else "inf")
    return repr(x)


def _call(name: str, kw: dict[str, Any]) -> str:
    def text(v: Any) -> str:
        if isinstance(v, bool) or v is None or isinstance(v, str):
            return repr(v)
        if isinstance(v, (list, tuple)):
            inner = ", ".join(text(x) for x in v)
            return f"[{inner}]" if isinstance(v, list) else f"({inner})"
        return _num(v, python=True) if isinstance(v, float) else repr(v)

    return f"{name}(" + ", ".join(f"{k}={text(v)}" for k, v in kw.items()) + ")"


def _python_text(ref: Any) -> str | None:
    from . import Robot

    params = dict(ref.params)
    kind, origin = ref.kind, ref.origin or {}
    if kind in ("figure_eight", "circle", "line"):
        kw: dict[str, Any] = {"ts": ref.ts, "duration": ref.steps * ref.ts}
        if kind == "figure_eight":
            kw |= {"center": (params["center_x"], params["center_y"]),
                   "amplitude": (params["amplitude_x"], params["amplitude_y"]),
                   "period": params["period"]}  # fmt: skip
        elif kind == "circle":
            kw |= {"center": (params["center_x"], params["center_y"]),
                   "radius": params["radius"], "period": params["period"]}  # fmt: skip
        else:
            kw |= {"start": (params["start_x"], params["start_y"]),
                   "heading": params["heading"], "speed": params["speed"]}  # fmt: skip
        if ref.direction == -1:
            kw["direction"] = -1
        return _call(f"w.Reference.{kind}", kw)
    if origin.get("from") == "waypoints":
        kw = {k: float(origin[k]) for k in ("ts", "v_max", "a_max", "centripetal_max")}
        for k in ("wheel_speed_max", "start_speed", "end_speed", "reversed"):
            if origin.get(k) is not None:
                kw[k] = origin[k]
        kw["continuous_curvature"] = bool(origin.get("continuous_curvature", False))
        call = _call("w.Reference.from_waypoints", {"waypoints": origin["waypoints"], **kw})
        if origin.get("robot") is not None:
            call = call[:-1] + f", robot={robot_python(Robot(**origin['robot']))})"
        return call.replace("(waypoints=", "(", 1)
    if origin.get("from") == "wpilib_json":
        call = _call("w.Reference.from_wpilib_json", {"path": origin["path"], "ts": origin["ts"]})
        return call.replace("(path=", "(", 1)
    if origin.get("from") == "csv":
        cols = {k: v for k, v in origin["columns"].items() if v is not None}
        units = {k: origin[k] for k in CSV_EXTRA_KEYS if k in origin}
        kw = {"path": origin["path"], **cols, "ts": origin["ts"], "smooth": origin["smooth"],
              "direction": origin["direction"], **units}  # fmt: skip
        return _call("w.Reference.from_csv", kw).replace("(path=", "(", 1)
    return None


def reference_python(ref: Any) -> str | None:
    """A Python expression (names ``w`` for :mod:`wmr_fast`, ``inf``) that rebuilds ``ref`` to
    the bit, or None."""
    import wmr_fast

    text = _python_text(ref)
    if text is None:
        return None
    try:
        ok = eval(text, {"w": wmr_fast, "inf": math.inf}) == ref  # noqa: S307 (our own text)
    except Exception:
        return None
    return text if ok else None


def robot_python(robot: Any) -> str:
    """``w.Robot(...)`` for ``robot`` to the bit, or ``None`` (no limits)."""
    if robot is None:
        return "None"
    names = ("wheel_base", "v_max", "w_max", "a_max", "wheel_speed_max")
    return _call("w.Robot", {k: float(getattr(robot, k)) for k in names})


def robot_flags(robot: Any) -> list[str] | None:
    """The CLI flags that make ``robot`` (every limit explicit, ``inf`` for none), ``--no-limits``
    for None; None when the flags would make another robot."""
    from .cli.options import robot_from

    if robot is None:
        return ["--no-limits"]
    names = ("wheel_base", "v_max", "w_max", "a_max", "wheel_speed_max")
    opts = {k: float(getattr(robot, k)) for k in names}
    try:
        if robot_from(opts) != robot:
            return None
    except (TypeError, ValueError):
        return None
    return [f"--{k.replace('_', '-')} {_num(v)}" for k, v in opts.items()]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return _num(v)


def _toml_text(ref: Any, robot: Any) -> str | None:
    origin = ref.origin or {}
    if origin.get("from") == "waypoints":
        if origin.get("robot") is not None and (
            robot is None
            or {k: float(getattr(robot, k)) for k in origin["robot"]} != origin["robot"]
        ):
            return None  # timed for another robot than the one the flags give
        keys = ["waypoints", "ts", "v_max", "a_max", "centripetal_max", "wheel_speed_max",
                "start_speed", "end_speed", "reversed", "continuous_curvature"]  # fmt: skip
        table = {k: origin[k] for k in keys if origin.get(k) is not None}
        if not math.isfinite(table.get("centripetal_max", 0.0)):
            del table["centripetal_max"]
        if origin.get("robot") is not None:
            table["use_robot"] = True
    elif origin.get("from") == "csv":
        if origin.get("direction", 1) != 1:
            return None  # the table has no direction
        table = {"csv": origin["path"], **{k: v for k, v in origin["columns"].items() if v},
                 "smooth": origin["smooth"],
                 **{k: origin[k] for k in CSV_EXTRA_KEYS if k in origin}}  # fmt: skip
        if origin.get("ts") is not None:
            table["ts"] = origin["ts"]
    else:
        return None
    return "[reference]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in table.items())


def _builtin_flags(ref: Any) -> list[list[str]]:
    """Candidate flags for a built-in shape: without ``--speed`` (the shape's default period),
    then with the speed its period gives (which may not read back to the same bits)."""
    names = {"figure_eight": "figure-eight", "circle": "circle", "line": "line"}
    p = dict(ref.params)
    flags = [f"--reference {names[ref.kind]}", f"--ts {_num(ref.ts)}"]
    flags.append(f"--duration {_num(ref.steps * ref.ts)}")
    if ref.direction == -1:
        flags.append("--direction -1")
    if ref.kind == "line":
        flags.append(f"--center={_num(p['start_x'])},{_num(p['start_y'])}")
        return [flags + [f"--speed {_num(p['speed'])}"]]
    flags.append(f"--center={_num(p['center_x'])},{_num(p['center_y'])}")
    if ref.kind == "circle":
        radius = p["radius"]
        speed = 2 * math.pi * radius / p["period"]
    else:
        radius = p["amplitude_x"]
        speed = 2 * math.pi * math.hypot(p["amplitude_x"], 2 * p["amplitude_y"]) / p["period"]
    flags.append(f"--radius {_num(radius)}")
    return [flags, flags + [f"--speed {_num(speed)}"]]


def _opts(flags: list[str]) -> dict[str, Any]:
    from .cli import build_parser

    argv = ["simulate"] + [part for f in flags for part in f.split(" ", 1)]
    return {k: v for k, v in vars(build_parser().parse_args(argv)).items() if v is not None}


def reference_cli(ref: Any, robot: Any) -> tuple[list[str], str | None] | None:
    """The ``simulate`` flags that rebuild ``ref`` on ``robot`` (the map's) to the bit, and the
    text of ``reference.toml`` they name (None for a built-in shape); None when no flags can.

    The robot flags (:func:`robot_flags`) time a waypoint path with ``use_robot = true``; they
    are part of the check."""
    from .cli.options import reference_from

    rflags = robot_flags(robot)
    if rflags is None:
        return None
    if ref.kind in ("figure_eight", "circle", "line"):
        for flags in _builtin_flags(ref):
            try:
                if reference_from(_opts(flags + rflags)) == ref:
                    return flags, None
            except Exception:
                continue
        return None
    origin = ref.origin or {}
    if origin.get("from") == "wpilib_json":
        flags = [f"--reference {origin['path']}", f"--ts {_num(origin['ts'])}"]
        try:
            return (flags, None) if reference_from(_opts(flags + rflags)) == ref else None
        except Exception:
            return None
    toml = _toml_text(ref, robot)
    if toml is None:
        return None
    try:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "reference.toml"
            path.write_text(toml)
            ok = reference_from(_opts([f"--reference {path}", *rflags])) == ref
    except Exception:
        return None
    return (["--reference reference.toml"], toml) if ok else None


def law_flags(law: Any) -> list[str]:
    """``--law NAME`` and each of its own constants as ``--law-param NAME=VALUE``."""
    flags = [f"--law {law.name}"] if law.name != "linear" else []
    return flags + [f"--law-param {k}={_num(v)}" for k, v in law.params().items()]


def law_python(law: Any) -> str:
    """``'linear'`` for the default linear law, else ``w.Law(...)`` with every constant."""
    from .config import Law

    if law == Law("linear"):
        return "'linear'"
    return _call("w.Law", {"name": law.name, "zeta": float(law.zeta), "g": float(law.g),
                           "b": float(law.b), "q": tuple(map(float, law.q)),
                           "r": tuple(map(float, law.r))})  # fmt: skip
