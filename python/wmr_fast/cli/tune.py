"""``wmr-fast tune``: robust gains by CMA-ES, compared on held-out scenarios."""

from __future__ import annotations

import argparse
from typing import Any

from .. import __version__
from .options import (
    add_criteria_options,
    add_model_options,
    add_noise_options,
    client_from,
    command_options,
    criteria_from,
    effort_weight_from,
    format_gains,
    gain_rows,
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


def add(sub: argparse._SubParsersAction[Parser]) -> None:
    """Adds ``tune`` and its options to the subcommands."""
    p = sub.add_parser(
        "tune",
        help="robust gains by CMA-ES over Monte-Carlo scenarios, compared on fresh ones, and "
        "their margins: tuned.json, tune.png, margins.png",
        description="With no flags: the figure-eight, the small robot's limits, all six gains "
        "of the linear law from the default map's best cell, 128 training scenarios, then a "
        "table against the map's best cell, the book's scheduled law, LTV, RAMSETE and LQR on "
        "1024 held-out scenarios (seed + 1), and the tuned gains' margins on them (a map over "
        "the delay and the wheel base). Every flag may also come from --config FILE.toml "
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
    add_noise_options(p)
    add_criteria_options(p)
    add_model_options(p)
    law = next(a for a in p._actions if a.dest == "law")
    law.help = (
        "the law to tune: linear (its gains, the default), or scheduled, ramsete, ltv, lqr "
        "(their constants, from --law-param's values or the defaults); nonlinear is refused"
    )
    p.add_argument("--out", help="output folder (default ./out)")
    p.add_argument(
        "--resume", action="store_true", default=None,
        help="go on from what an interrupted run with the same inputs left in OUT/checkpoint",
    )  # fmt: skip
    p.add_argument("--scheduler", help="address of a Dask scheduler to evaluate generations on")
    p.add_argument("--threads", type=int, help="threads per call (default: every core)")
    p.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None,
        help="progress bars (default: when stderr is a terminal)",
    )  # fmt: skip
    keys = {a.dest for a in p._actions if a.option_strings and a.dest not in ("help", "config")}
    p.set_defaults(run=run, config_keys=frozenset(keys))


def _names(value: Any) -> Any:
    """``--params k11,k22`` (or a TOML list) as a list of names; checked by tune."""
    if value is None or isinstance(value, list):
        return value
    return str(value).replace(",", " ").split()


def run(args: argparse.Namespace) -> int:
    """Runs ``wmr-fast tune``: 0, or an exception that :func:`main` reports in one line."""
    import json

    from ..checkpoint import atomic_write_bytes
    from ..feasibility import INFEASIBLE
    from ..margins import margins, margins_record
    from ..plot import plot_map, plot_tune
    from ..signature import engine_signature
    from ..tune import tune

    opts = command_options(args, args.config_keys)
    start = None if opts["start"] is None else gain_rows(opts["start"], "start")
    weight = effort_weight_from(opts)
    ref = reference_from(opts)
    robot = robot_from(opts)
    plant, spread = plant_from(opts, ref.ts)
    noise = noise_from(opts)
    criteria = criteria_from(opts)
    init_spread = triple(opts, "init_spread", (0.2, 0.2, 0.5))
    law = law_from(opts)
    out = out_dir(opts["out"])
    seed = opts["seed"] if opts["seed"] is not None else 0
    client = client_from(opts["scheduler"])
    try:
        r = tune(
            ref,
            law=law,
            params=_names(opts["params"]),
            robot=robot,
            plant=plant,
            plant_spread=spread,
            noise=noise,
            criteria=criteria,
            init_spread=init_spread,
            samples=opts["samples"] if opts["samples"] is not None else 128,
            seed=seed,
            budget=opts["budget"],
            executor=client,
            progress=opts["progress"],
            effort_weight=weight,
            start=start,
            threads=opts["threads"],
            validation_samples=opts["validation_samples"],
            checkpoint=str(out / "checkpoint"),
            resume=bool(opts["resume"]),
        )
    except KeyboardInterrupt:
        raise KeyboardInterrupt(resume_hint(out)) from None
    finally:
        if client is not None:
            client.close()
    doc = {
        **r.as_dict(),
        **inputs_record(ref, robot, plant, spread, noise, criteria, init_spread),
        "effort_weight": weight,
        "version": __version__,
        "engine": engine_signature(),
        "files": {"picture": "tune.png", "margins": "margins.png"},
    }
    margin_map = margins(
        ref, r.gains, law=r.law, robot=robot, plant=plant, plant_spread=spread, noise=noise,
        criteria=criteria, init_spread=init_spread, samples=r.validation_samples,
        seed=r.validation_seed, threads=opts["threads"],
    )  # fmt: skip
    doc["margins"] = {
        "scenarios": f"the {r.validation_samples} held-out scenarios (seed {r.validation_seed})",
        **margins_record(margin_map),
    }
    margin_lines = doc["margins"]["every_scenario_converges"]
    try:
        atomic_write_bytes(out / "tuned.json", json.dumps(json_safe(doc), indent=2).encode())
        text = subtitle(ref, robot, plant, spread, scenarios_record(doc, seed))
        plot_tune(r, out / "tune.png", subtitle=text)
        plot_map(margin_map, out / "margins.png")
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
        print(f"K = {format_gains(r.gains.tolist())}, law {r.law.name}")
    else:
        consts = ", ".join(f"{k}={v:.6g}" for k, v in r.law.params().items())
        print(f"law {r.law.name}: {consts}")
    for text in r.warnings:
        if not text.startswith(INFEASIBLE):  # the FeasibilityWarning says it on stderr
            print(f"warning: {text}")
    print(
        f"margins, the robots on which these {'gains' if r.law.uses_gains else 'constants'} "
        f"converge in every held-out scenario ({len(margin_lines)} delays, the wheel base a "
        "multiple of the one given):"
    )
    for line in margin_lines:
        print(f"  {line}")
    print(f"wrote {out / 'tuned.json'}, {out / 'tune.png'}, {out / 'margins.png'}")
    return 0


def inputs_record(
    ref: Any, robot: Any, plant: Any, spread: Any, noise: Any, criteria: Any, init_spread: Any
) -> dict[str, Any]:
    """What ``tuned.json`` and ``compare.json`` record of a run's inputs, JSON-ready."""
    from dataclasses import asdict

    from ..sweep import _plant_state, _reference_state, _robot_state

    return {
        "robot": _robot_state(robot),
        "plant": _plant_state(plant, spread),
        "reference": _reference_state(ref),
        "noise": asdict(noise),
        "criteria": asdict(criteria),
        "init_spread": list(init_spread),
    }


def scenarios_record(doc: dict[str, Any], seed: int) -> dict[str, Any]:
    """The ``scenarios`` of :func:`subtitle` from an :func:`inputs_record` and the seed."""
    return {"init_spread": doc["init_spread"], "noise": doc["noise"], "seed": seed,
            "criteria": doc["criteria"]}  # fmt: skip


def subtitle(
    ref: Any, robot: Any, plant: Any, spread: Any, scenarios: dict[str, Any] | None = None
) -> str:
    """The reference (with its peak speed) and the robot's limits as the map's subtitle gives
    them, the plant on a line of its own, and the scenarios' initial errors, noise and seed
    (``scenarios``: ``init_spread``, ``noise``, ``seed``) on another."""
    import numpy as np

    from ..plot import plant_text, reference_text, robot_text, scenario_text
    from ..sweep import _plant_state, _reference_state, _robot_state

    speed = float(np.abs(ref.v).max())
    line = f"{reference_text(_reference_state(ref), speed)} · {robot_text(_robot_state(robot))}"
    state = _plant_state(plant, spread)
    plant_line = plant_text({"plant": state}) if state is not None else ""
    scen = scenario_text(scenarios) if scenarios else ""
    return "\n".join(p for p in (line, plant_line, scen) if p)
