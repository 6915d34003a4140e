"""``wmr-fast simulate``: one or a few rollouts, their metrics, a PNG and a CSV."""

from __future__ import annotations

import argparse
from typing import Any

from .options import (
    add_criteria_options,
    add_gain_options,
    add_model_options,
    add_noise_options,
    command_options,
    criteria_from,
    floats,
    gains_from,
    law_from,
    noise_from,
    plant_from,
    reference_from,
    robot_from,
)
from .parser import Parser, UsageError

_SIMULATE_DEFAULTS: dict[str, Any] = {"pose": ["1.1,0.8,0"], "seed": 0}


def add(sub: argparse._SubParsersAction[Parser]) -> None:
    """Adds ``simulate`` and its options to the subcommands."""
    p = sub.add_parser(
        "simulate",
        help="one or a few rollouts: metrics, a PNG and a CSV",
        description="Every flag may also come from --config FILE.toml (keys named like the "
        'flags, with underscores; pose as a list of "X,Y,THETA" strings or of triples); '
        "flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    add_gain_options(p)
    p.add_argument(
        "--pose",
        action="append",
        help="initial pose X,Y,THETA [m, m, rad]; repeat for more rollouts (default the book's "
        "1.1,0.8,0)",
    )
    add_noise_options(p)
    add_criteria_options(p)
    p.add_argument("--seed", type=int, help="seed of the noise streams (default 0)")
    p.add_argument(
        "--first-sample",
        type=int,
        help="the noise streams' sample of the first rollout (default 0); a sweep's scenario S "
        "is sample S, so --pose of scenario S with --first-sample S reruns it",
    )
    add_model_options(p)
    p.add_argument("--out", help="folder for rollout.png and rollout.csv (default: print only)")
    keys = {a.dest for a in p._actions if a.option_strings and a.dest not in ("help", "config")}
    p.set_defaults(run=run, config_keys=frozenset(keys))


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
            rows.append(floats(item, 3, "pose"))
    if not rows:
        raise UsageError("pose: expected at least one X,Y,THETA")
    return np.array(rows)


def run(args: argparse.Namespace) -> int:
    """Runs ``wmr-fast simulate``: 0, or an exception that :func:`main` reports in one line."""
    from .. import simulate
    from .._format import percent

    opts = command_options(args, args.config_keys)
    opts = {k: (v if v is not None else _SIMULATE_DEFAULTS.get(k)) for k, v in opts.items()}
    ref = reference_from(opts)
    gains = gains_from(opts, ref)
    robot = robot_from(opts)
    poses = _poses(opts["pose"])
    law = law_from(opts)
    seed = opts["seed"]
    plant, spread = plant_from(opts, ref.ts)
    if spread is not None:  # one robot per rollout, drawn as a sweep draws its scenarios'
        from ..plant import Plant

        plant = Plant.from_table(spread.draw(seed, poses.shape[0]))
    r = simulate(
        ref, gains, poses, robot=robot, law=law, record=True, noise=noise_from(opts), seed=seed,
        criteria=criteria_from(opts),
        plant=plant, first_sample=opts.get("first_sample") or 0,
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
            f"  settling={r.settling_time[b]:.3f} s  "
            f"saturated={percent(r.saturated_fraction[b], 1)}"
        )
    if opts["out"]:
        _write_rollouts(opts["out"], ref, robot, r, plant, criteria_from(opts))
    return 0


def _default_wheel_base() -> float:
    from .. import Robot

    return float(Robot().wheel_base)


def _write_rollouts(
    folder: str, ref: Any, robot: Any, r: Any, plant: Any = None, criteria: Any = None
) -> None:
    from pathlib import Path

    import numpy as np

    from ..checkpoint import atomic_write_bytes
    from ..plot import plot_rollout
    from ..tracking import tracking_errors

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
        scale = 1.0 if plant is None else float(plant.table[0, 1])
        plot_rollout(
            ref, r.poses, r.inputs, robot, out / "rollout.png", wheel_base_scale=scale,
            criteria=criteria,
        )  # fmt: skip
    except OSError as exc:
        raise UsageError(f"out: cannot write to {folder!r}: {exc.strerror or exc}") from None
    print(f"wrote {out / 'rollout.png'} and {out / 'rollout.csv'}")
