"""``wmr-fast sweep``: the Monte-Carlo stability map, its NetCDF, picture and summary."""

from __future__ import annotations

import argparse
import sys
import threading
from typing import Any

from .options import (
    CRITERIA_KEYS,
    add_criteria_options,
    add_model_options,
    add_noise_options,
    axes_from,
    client_from,
    command_options,
    criteria_from,
    effort_weight_from,
    format_gains,
    gain_rows,
    grid,
    json_safe,
    law_from,
    noise_from,
    out_dir,
    plant_from,
    reference_from,
    resume_hint,
    robot_from,
    triple,
)
from .parser import Parser, UsageError

SWEEP_KEYS = {
    "k11", "k23", "log", "samples", "seed", "base_gains", "reference", "ts", "duration",
    "direction", "no_limits", "wheel_base", "v_max", "w_max", "a_max", "law", "init_spread",
    "pose_noise", "slip", "lag", "out", "resume", "scheduler", "threads", "tile_cells",
    "progress", "radius", "center", "speed", "wheel_speed_max", "delay", "wheel_base_scale",
    "wheel_scale", "axis", "effort_weight", "law_param", *CRITERIA_KEYS,
}  # fmt: skip


DEFAULT_RANGE = "0.5:80:48"


_RANGE_HELP = (
    "START:STOP:COUNT, log-spaced like the default grid (append :lin for linear spacing, :log "
    "to say it), or a list in a TOML config (default {default})"
)


def add(sub: argparse._SubParsersAction[Parser]) -> None:
    """Adds ``sweep`` and its options to the subcommands."""
    p = sub.add_parser(
        "sweep",
        help="Monte-Carlo stability map over (k11, k23) or any two gains: map.nc, map.png, "
        "summary.json",
        description="With no flags: figure-eight, the small robot's limits, a 48x48 log-spaced "
        "grid from 0.5 to 80 1/s, 128 scenarios per cell. Every flag may also come from "
        "--config FILE.toml (keys named like the flags, with underscores); flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    p.add_argument("--k11", help=_RANGE_HELP.format(default=DEFAULT_RANGE))
    p.add_argument("--k23", help=_RANGE_HELP.format(default=DEFAULT_RANGE))
    p.add_argument(
        "--axis", action="append", metavar="NAME=START:STOP:COUNT[:lin|:log]",
        help="instead of --k11/--k23: an axis over any gain k11 k12 k13 k21 k22 k23, a law's "
        "constant (--law-param's names) or the robot's delay_steps (LO:HI: every delay from LO "
        "to HI), wheel_base_scale, wheel_scale, wheel_scale_right or wheel_scale_left, given "
        "twice (the first is the map's x); log-spaced unless :lin (a delay: linear), the other "
        'gains from --base-gains; in a TOML config axis = ["k22=1:40:24", "k23=0.5:80:24"]',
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
    p.add_argument(
        "--base-gains",
        help="k11,k12,k13,k21,k22,k23 (default 0,0,0,0,5,0; k22 = -5 on a path driven in reverse)",
    )
    p.add_argument("--init-spread", help="along,across,heading half-widths (default 0.2,0.2,0.5)")
    add_noise_options(p)
    add_criteria_options(p)
    add_model_options(p)
    p.add_argument("--out", help="output folder (default ./out)")
    p.add_argument("--resume", action="store_true", default=None, help="keep finished tiles")
    p.add_argument("--scheduler", help="address of a Dask scheduler to run the tiles on")
    p.add_argument("--threads", type=int, help="threads per tile (default: every core)")
    p.add_argument("--tile-cells", type=int, help="cells per tile (default: ~16M robot-steps)")
    p.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None,
        help="progress bar (default: when stderr is a terminal)",
    )  # fmt: skip
    p.set_defaults(run=run)


def _import_writers() -> None:
    # Also what the first drawing would load: contours and PIL's image plugins.
    import contourpy  # noqa: F401
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import netCDF4  # noqa: F401
    from PIL import Image

    Image.preinit()


def run(args: argparse.Namespace) -> int:
    """Runs ``wmr-fast sweep``: 0, or an exception that :func:`main` reports in one line."""
    import json
    import os
    import time

    from .._format import percent
    from ..checkpoint import atomic_write_bytes
    from ..feasibility import INFEASIBLE
    from ..maps import (
        best_cell,
        best_cell_warnings,
        best_gains,
        best_law,
        holds_for,
        holds_text,
        map_attr,
        robot_axes,
        score_text,
    )
    from ..plot import plot_map
    from ..sweep import run_sweep

    t0 = time.perf_counter()
    opts = command_options(args, SWEEP_KEYS)
    # Log spacing is the default, as the default grid's; ":lin" asks for linear.
    axes = None
    if opts["axis"] is not None:
        given = [f"--{k}" for k in ("k11", "k23") if opts[k] is not None]
        if given:
            raise UsageError(f"axis: give --axis twice or {'/'.join(given)}, not both")
        axes = axes_from(opts["axis"], True)
        k11 = k23 = None
    else:
        k11 = grid(opts["k11"] or DEFAULT_RANGE, True, "k11")
        k23 = grid(opts["k23"] or DEFAULT_RANGE, True, "k23")
    weight = effort_weight_from(opts)
    # None: run_sweep's default (k22 = 5 with the sign the reference's direction needs).
    base = None if opts["base_gains"] is None else gain_rows(opts["base_gains"], "base-gains")
    noise = noise_from(opts)
    ref = reference_from(opts)
    robot = robot_from(opts)
    plant, spread = plant_from(opts, ref.ts)
    on_axes = robot_axes(axes or ())
    if on_axes and spread is not None:
        raise UsageError(
            f"axis: a map over the robot's {' and '.join(on_axes)} takes single values of "
            "--delay, --wheel-base-scale and --wheel-scale for the rest, not LO:HI ranges"
        )
    out = out_dir(opts["out"])
    # The writers' imports (matplotlib ~0.4 s, netCDF4 ~0.1 s) overlap the tiles, which run in
    # Rust without the GIL; a short switch interval hands the GIL back to the sweep between its
    # Rust calls at once rather than after up to 5 ms of importing.
    sys.setswitchinterval(0.0005)
    writers = threading.Thread(target=_import_writers, daemon=True)
    writers.start()
    client = client_from(opts["scheduler"])
    try:
        ds = run_sweep(
            ref,
            k11,
            k23,
            axes=axes,
            effort_weight=weight,
            samples=opts["samples"] if opts["samples"] is not None else 128,
            seed=opts["seed"] if opts["seed"] is not None else 0,
            base_gains=base,
            robot=robot,
            law=law_from(opts),
            init_spread=triple(opts, "init_spread", (0.2, 0.2, 0.5)),
            noise=noise,
            criteria=criteria_from(opts),
            threads=opts["threads"],
            executor=client,
            checkpoint=str(out / "checkpoint"),
            progress=opts["progress"],
            tile_cells=opts["tile_cells"],
            resume=bool(opts["resume"]),
            plant=plant,
            plant_spread=spread,
        )
    except KeyboardInterrupt:
        raise KeyboardInterrupt(resume_hint(out)) from None
    finally:
        if client is not None:
            client.close()
        # Not left inside a C library's import at exit (Ctrl-C, an error): a daemon thread
        # stopped there can hold a lock the library's exit handler waits for.
        writers.join(timeout=60)
    t_map = time.perf_counter()
    best = best_cell(ds)
    tmp = out / ".map.nc.tmp"
    try:
        ds.to_netcdf(tmp)
        os.replace(tmp, out / "map.nc")
        plot_map(ds, out / "map.png", best=best)
    except OSError as exc:
        raise UsageError(f"out: cannot write to {str(out)!r}: {exc.strerror or exc}") from None
    t_end = time.perf_counter()
    timings = json.loads(ds.attrs["timings"])
    timings.update(
        {"files_s": t_end - t_map, "total_s": t_end - t0,
         "robot_steps_per_s": timings["robot_steps_run"] / max(timings["tiles_s"], 1e-9)}
    )  # fmt: skip
    if "rollouts_s" in timings:  # tiles run here (not on a cluster)
        timings["non_rollout_share_of_sweep"] = 1.0 - timings["rollouts_s"] / timings["sweep_s"]
        timings["non_rollout_share_of_total"] = 1.0 - timings["rollouts_s"] / timings["total_s"]
    gains = best_gains(ds, best)
    xn, yn = ds.names
    law = best_law(ds, best)
    law_out = {"name": law.name, **law.params()}
    best_out: dict[str, Any] = {
        **best,
        "gains": gains if law.uses_gains else None,
        "law": law_out,
    }
    held = holds_for(ds, best)
    if held is not None:  # a map over the robot: the robots the star's choice holds for
        best_out["holds_for"] = held
    cautions = best_cell_warnings(ds, best)
    summary = {
        "best": best_out,
        "warnings": cautions,
        "score": score_text(weight),
        "effort_weight": weight,
        "axes": [xn, yn],
        "timings": timings,
        "inputs": {k: map_attr(ds.attrs, k) for k in ("reference", "robot", "law", "criteria",
                   "noise", "seed", "samples", "init_spread", "base_gains", "plant",
                   "linear_delay_steps", "version", "engine")},
        "grid": {xn: ds.x.tolist(), yn: ds.y.tolist()},
        "files": {"map": "map.nc", "picture": "map.png"},
    }  # fmt: skip
    atomic_write_bytes(out / "summary.json", json.dumps(json_safe(summary), indent=2).encode())
    b = best_out
    run, total = timings["tiles_run"], timings["tiles_total"]
    print(
        f"map of {ds.x.size}x{ds.y.size} cells over ({xn}, {yn}) x {ds.initial_pose.shape[0]} "
        f"scenarios in {timings['tiles_s']:.2f} s ("
        + (
            "every tile from the checkpoint"
            if run == 0
            else f"{timings['robot_steps_per_s'] / 1e6:.0f} M robot-steps/s"
            + ("" if run == total else f"; {total - run} of {total} tiles from the checkpoint")
        )
        + ")"
    )
    what = "best gains" if b["converged_fraction"] > 0 else "least bad gains (none converged)"
    robot = robot_axes((xn, yn))
    what = "the map's gains" if len(robot) == 2 else what
    cell = " ".join(f"{n}={b[n]:.4g}" for n in (xn, yn) if n not in robot)
    if robot:  # the robot is not a choice: its worst on the map, where the choice is shown
        worst = " ".join(f"{n}={b[n]:.4g}" for n in robot)
        cell = (f"{cell} at their worst robot " if cell else "at the worst robot ") + worst
    print(
        f"{what}: {cell} "
        f"(converged {percent(b['converged_fraction'])}, ISE p95 {b['ise_p95']:.3g}"
        + (
            f", saturated {percent(b['saturated_fraction_mean'])}, score {b['score']:.3g}"
            if weight
            else ""
        )
        + "); "
        + (
            f"K = {format_gains(gains)}, law {law.name}"
            if law.uses_gains
            else f"law {law.name}("
            + ", ".join(f"{k}={v:.4g}" for k, v in law.params().items())
            + ")"
        )
    )
    if (held_text := holds_text(ds, best)) is not None:
        print(held_text)
    for text in cautions:
        if not text.startswith(INFEASIBLE):  # the FeasibilityWarning says it on stderr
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
