"""The ``wmr-fast`` command line: ``sweep``, ``simulate`` and ``analyze``.

Errors in the user's input print one line on stderr and exit with status 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from . import __version__

Command = Callable[[argparse.Namespace], int]


class UsageError(Exception):
    """Bad command-line input: reported on one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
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
    g.add_argument("--reference", choices=_REFERENCES, help="reference (default figure-eight)")
    g.add_argument("--ts", type=float, help="sampling step Ts [s] (default 0.033)")
    g.add_argument("--duration", type=float, help="duration [s] (default: the reference's)")
    g.add_argument("--direction", type=int, choices=(1, -1), help="1 forward, -1 reverse")
    g.add_argument("--no-limits", action="store_true", default=None, help="a robot with no limits")
    g.add_argument("--wheel-base", type=float, help="wheel base L [m] (default 0.16)")
    g.add_argument("--v-max", type=float, help="largest speed [m/s] (default 0.495)")
    g.add_argument("--w-max", type=float, help="largest turn rate [rad/s] (default 6.19)")
    g.add_argument("--a-max", type=float, help="largest wheel acceleration [m/s^2] (default 1)")
    g.add_argument("--wheel-speed-max", type=float, help="largest wheel speed [m/s] (default inf)")
    g.add_argument("--law", choices=("linear", "nonlinear", "scheduled"), help="control law")


def _reference(opts: dict[str, Any]) -> Any:
    from . import Reference

    kind = opts.get("reference") or "figure-eight"
    if kind not in _REFERENCES:
        raise UsageError(f"reference: expected one of {_REFERENCES}, got {kind!r}")
    make: dict[str, Callable[..., Any]] = {
        "figure-eight": Reference.figure_eight,
        "circle": Reference.circle,
        "line": Reference.line,
    }
    kw = {k: opts[k] for k in ("ts", "duration", "direction") if opts.get(k) is not None}
    return make[kind](**kw)


def _robot(opts: dict[str, Any]) -> Any:
    from . import Robot

    if opts.get("no_limits"):
        return None
    small = Robot.small()
    kw = {
        k: float(opts[k]) if opts.get(k) is not None else getattr(small, k)
        for k in ("wheel_base", "v_max", "w_max", "a_max", "wheel_speed_max")
    }
    return Robot(**kw)


# --- sweep ---------------------------------------------------------------------------------------

_SWEEP_KEYS = {
    "k11", "k23", "log", "samples", "seed", "base_gains", "reference", "ts", "duration",
    "direction", "no_limits", "wheel_base", "v_max", "w_max", "a_max", "law", "init_spread",
    "pose_noise", "slip", "lag", "out", "resume", "scheduler", "threads", "tile_cells",
    "progress", "wheel_speed_max",
}  # fmt: skip
_DEFAULT_RANGE = "0.5:80:48"


def _add_sweep(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "sweep",
        help="Monte-Carlo stability map over (k11, k23): map.nc, map.png, summary.json",
        description="With no flags: figure-eight, the small robot's limits, a 48x48 log-spaced "
        "grid from 0.5 to 80 1/s, 128 scenarios per cell. Every flag may also come from "
        "--config FILE.toml (keys named like the flags, with underscores); flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    p.add_argument("--k11", help=f"START:STOP:COUNT (default {_DEFAULT_RANGE}, log-spaced)")
    p.add_argument("--k23", help=f"START:STOP:COUNT (default {_DEFAULT_RANGE}, log-spaced)")
    p.add_argument("--log", action="store_true", default=None, help="log spacing of given ranges")
    p.add_argument("--samples", type=int, help="scenarios per cell (default 128)")
    p.add_argument("--seed", type=int, help="scenario seed (default 0)")
    p.add_argument("--base-gains", help="k11,k12,k13,k21,k22,k23 (default 0,0,0,0,5,0)")
    p.add_argument("--init-spread", help="along,across,heading half-widths (default 0.2,0.2,0.5)")
    p.add_argument("--pose-noise", help="x,y,theta std of the measured pose (default off)")
    p.add_argument("--slip", type=float, help="relative wheel slip std (default 0)")
    p.add_argument("--lag", type=float, help="wheel time constant [s] (default 0)")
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


def _load_config(path: str | None) -> dict[str, Any]:
    if path is None:
        return {}
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    try:
        with open(path, "rb") as f:
            cfg = tomllib.load(f)
    except OSError as exc:
        raise UsageError(f"config: cannot read {path!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"config: {path!r} is not valid TOML: {exc}") from None
    cfg = {k.replace("-", "_"): v for k, v in cfg.items()}
    unknown = sorted(set(cfg) - _SWEEP_KEYS)
    if unknown:
        raise UsageError(f"config: unknown key(s) {', '.join(unknown)} in {path!r}")
    return cfg


def _grid(text: Any, log: bool, name: str) -> Any:
    import numpy as np

    if isinstance(text, list):
        return np.asarray(text, dtype=float)
    parts = str(text).split(":")
    if len(parts) != 3:
        raise UsageError(f"{name}: expected START:STOP:COUNT, got {text!r}")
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
            raise UsageError(f"{name}: log spacing needs START > 0, got {a}")
        return np.geomspace(a, b, n)
    return np.linspace(a, b, n)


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


def _run_sweep(args: argparse.Namespace) -> int:
    import json
    import os
    import time
    from pathlib import Path

    from .checkpoint import atomic_write_bytes
    from .config import Law, Noise
    from .maps import best_cell
    from .plot import plot_map
    from .sweep import run_sweep

    t0 = time.perf_counter()
    cfg = _load_config(args.config)
    opts = {k: getattr(args, k, None) for k in _SWEEP_KEYS}
    opts = {k: (v if v is not None else cfg.get(k)) for k, v in opts.items()}
    default_grid = opts["k11"] is None and opts["k23"] is None
    log = bool(opts["log"]) or default_grid
    k11 = _grid(opts["k11"] or _DEFAULT_RANGE, log, "k11")
    k23 = _grid(opts["k23"] or _DEFAULT_RANGE, log, "k23")
    base = opts["base_gains"]
    base = [0, 0, 0, 0, 5, 0] if base is None else base
    base = base if isinstance(base, list) else _floats(base, 6, "base-gains")
    if len(base) != 6:
        raise UsageError(f"base-gains: expected 6 numbers, got {base!r}")

    def triple(key: str, default: tuple[float, float, float]) -> tuple[float, ...]:
        v = opts[key]
        if v is None:
            return default
        vals = v if isinstance(v, list) else _floats(v, 3, key.replace("_", "-"))
        if len(vals) != 3:
            raise UsageError(f"{key}: expected 3 numbers, got {v!r}")
        return tuple(float(x) for x in vals)

    noise = Noise(
        pose_std=triple("pose_noise", (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
        slip_std=float(opts["slip"] or 0.0),
        lag_tau=float(opts["lag"] or 0.0),
    )
    ref = _reference(opts)
    robot = _robot(opts)
    out = Path(opts["out"] or "out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"out: cannot create {str(out)!r}: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise UsageError(f"out: {str(out)!r} is not writable")
    # The writers' imports (matplotlib ~0.4 s, netCDF4 ~0.1 s) overlap the tiles, which run in
    # Rust without the GIL; a short switch interval hands the GIL back to the sweep between its
    # Rust calls at once rather than after up to 5 ms of importing.
    sys.setswitchinterval(0.0005)
    threading.Thread(target=_import_writers, daemon=True).start()
    client = None
    if opts["scheduler"]:
        from dask.distributed import Client

        try:
            client = Client(opts["scheduler"], timeout="10s")
        except OSError as exc:
            raise UsageError(f"scheduler: cannot reach {opts['scheduler']!r}: {exc}") from None
    try:
        ds = run_sweep(
            ref,
            k11,
            k23,
            samples=opts["samples"] if opts["samples"] is not None else 128,
            seed=opts["seed"] if opts["seed"] is not None else 0,
            base_gains=[base[:3], base[3:]],
            robot=robot,
            law=Law(opts["law"] or "linear"),
            init_spread=triple("init_spread", (0.2, 0.2, 0.5)),
            noise=noise,
            threads=opts["threads"],
            executor=client,
            checkpoint=str(out / "checkpoint"),
            progress=opts["progress"],
            tile_cells=opts["tile_cells"],
            resume=bool(opts["resume"]),
        )
    finally:
        if client is not None:
            client.close()
    t_map = time.perf_counter()
    tmp = out / ".map.nc.tmp"
    try:
        ds.to_netcdf(tmp)
        os.replace(tmp, out / "map.nc")
        plot_map(ds, out / ".map.png.tmp.png")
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
    summary = {
        "best": best_cell(ds),
        "score": "lexicographic: max converged_fraction, then min ise_p95, then min "
        "sampled_spectral_radius",
        "timings": timings,
        "inputs": {k: _attr(ds, k) for k in ("reference", "robot", "law", "criteria", "noise",
                   "seed", "samples", "init_spread", "base_gains", "version")},
        "grid": {"k11": k11.tolist(), "k23": k23.tolist()},
        "files": {"map": "map.nc", "picture": "map.png"},
    }  # fmt: skip
    atomic_write_bytes(out / "summary.json", json.dumps(_json_safe(summary), indent=2).encode())
    b = summary["best"]
    print(
        f"map of {k11.size}x{k23.size} cells x {ds.initial_pose.shape[0]} scenarios in "
        f"{timings['tiles_s']:.2f} s ({timings['robot_steps_per_s'] / 1e6:.0f} M robot-steps/s)"
    )
    print(
        f"best gains: k11={b['k11']:.4g} k23={b['k23']:.4g} "
        f"(converged {100 * b['converged_fraction']:.0f}%, ISE p95 {b['ise_p95']:.3g})"
    )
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


# --- simulate ------------------------------------------------------------------------------------


def _add_simulate(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("simulate", help="one or a few rollouts: metrics, a PNG and a CSV")
    for name, default in (("k11", 2.0), ("k12", 0.0), ("k13", 0.0), ("k21", 0.0), ("k22", 5.0),
                          ("k23", 5.0)):  # fmt: skip
        p.add_argument(f"--{name}", type=float, default=default, help=f"gain (default {default})")
    p.add_argument(
        "--pose",
        action="append",
        help="initial pose X,Y,THETA; repeat for more rollouts (default the book's 1.1,0.8,0)",
    )
    _add_model_options(p)
    p.add_argument("--out", help="folder for rollout.png and rollout.csv (default: print only)")
    p.set_defaults(run=_run_simulate)


def _run_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from . import Law, simulate

    opts = vars(args)
    ref = _reference(opts)
    robot = _robot(opts)
    gains = [[args.k11, args.k12, args.k13], [args.k21, args.k22, args.k23]]
    poses = np.array([_floats(p, 3, "pose") for p in (args.pose or ["1.1,0.8,0"])])
    r = simulate(ref, gains, poses, robot=robot, law=Law(args.law or "linear"), record=True)
    print(f"reference  {ref.kind}, Ts={ref.ts} s, N={ref.steps}; robot {robot}")
    for b in range(len(r)):
        e = r.final_error[b]
        print(
            f"rollout {b}: ise={r.ise[b]:.6g} m^2 s  final e=({e[0]:.2e} m, {e[1]:.2e} m, "
            f"{e[2]:.2e} rad)  converged={bool(r.converged[b])}  diverged={bool(r.diverged[b])}"
            f"  settling={r.settling_time[b]:.3f} s  saturated={100 * r.saturated_fraction[b]:.1f}%"
        )
    if args.out:
        _write_rollouts(args.out, ref, robot, r)
    return 0


def _write_rollouts(folder: str, ref: Any, robot: Any, r: Any) -> None:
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
    rows = []
    for b in range(len(r)):
        u = np.vstack([r.inputs[b], np.full((1, 2), np.nan)])  # no input after the last sample
        rows.append(
            np.column_stack(
                [np.full(n + 1, b), ref.t, ref.x, ref.y, ref.theta, r.poses[b], e[b], u]
            )
        )
    header = "rollout,t,x_r,y_r,theta_r,x,y,theta,e1,e2,e3,v,w"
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
    p.add_argument(
        "--reference",
        choices=_REFERENCES,
        default="figure-eight",
        help="the reference, with its defaults (default figure-eight)",
    )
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
    return 0


# --- entry point ---------------------------------------------------------------------------------

_COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [
    _add_sweep,
    _add_simulate,
    _add_analyze,
]


def build_parser() -> _Parser:
    parser = _Parser(prog="wmr-fast", description=__doc__)
    parser.add_argument("--version", action="version", version=f"wmr-fast {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def _warning_line(message: Warning | str, *_: Any, **__: Any) -> None:
    print("wmr-fast: warning: " + " ".join(str(message).split()), file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        run: Command = args.run
        with warnings.catch_warnings():  # a warning (e.g. feasibility) is one line on stderr
            warnings.showwarning = _warning_line
            return run(args)
    except (UsageError, ValueError, TypeError, OSError) as exc:
        # One line, whatever the message holds (user text may carry newlines).
        print("wmr-fast: error: " + " ".join(str(exc).split()), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wmr-fast: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
