"""``wmr-fast compare``: your gains (or a law's constants) beside the controllers users already
run, on the same scenarios, and their margins."""

from __future__ import annotations

import argparse
from typing import Any

from .. import __version__
from ..maps import GAIN_NAMES
from .options import (
    add_criteria_options,
    add_gain_options,
    add_model_options,
    add_noise_options,
    command_options,
    criteria_from,
    format_gains,
    gains_from,
    json_safe,
    law_from,
    noise_from,
    out_dir,
    plant_from,
    reference_from,
    robot_from,
    triple,
)
from .parser import Parser, UsageError


def add(sub: argparse._SubParsersAction[Parser]) -> None:
    """Adds ``compare`` and its options to the subcommands."""
    p = sub.add_parser(
        "compare",
        help="your gains beside the book's scheduled law, WPILib's LTV and RAMSETE and the LQR "
        "on the same scenarios, and their margins",
        description="The table of wmr-fast tune for gains you already have (--gains or "
        "--k11..--k23; or --law with its constants), on --samples scenarios from --seed, then "
        "their margins: per delay, the wheel bases for which every scenario converges. Every "
        "flag may also come from --config FILE.toml; flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    add_gain_options(p)
    p.add_argument("--samples", type=int, help="scenarios (default 1024)")
    p.add_argument("--seed", type=int, help="seed of the scenarios (default 0)")
    p.add_argument("--init-spread", help="along,across,heading half-widths (default 0.2,0.2,0.5)")
    p.add_argument(
        "--margins", action=argparse.BooleanOptionalAction, default=None,
        help="also the margins map (default on)",
    )  # fmt: skip
    add_noise_options(p)
    add_criteria_options(p)
    add_model_options(p)
    p.add_argument("--threads", type=int, help="threads per call (default: every core)")
    p.add_argument(
        "--out", help="folder for compare.json, compare.png and margins.png (default: print only)"
    )
    keys = {a.dest for a in p._actions if a.option_strings and a.dest not in ("help", "config")}
    p.set_defaults(run=run, config_keys=frozenset(keys))


def run(args: argparse.Namespace) -> int:
    """Runs ``wmr-fast compare``: 0, or an exception that :func:`main` reports in one line."""
    import json
    from dataclasses import asdict

    import numpy as np

    from ..checkpoint import atomic_write_bytes
    from ..compare import against_peers, format_table
    from ..margins import margins, margins_record
    from ..plot import plot_compare, plot_map
    from ..tune import ahead_caution
    from .tune import inputs_record, scenarios_record, subtitle

    opts = command_options(args, args.config_keys)
    ref = reference_from(opts)
    law = law_from(opts)
    gains = gains_from(opts, ref) if law.uses_gains else None
    given = [n for n in ("gains", *GAIN_NAMES) if opts.get(n) is not None]
    if given and not law.uses_gains:
        raise UsageError(f"gains: the {law.name} law sets its own gains; give its --law-param")
    robot = robot_from(opts)
    plant, spread = plant_from(opts, ref.ts)
    noise, criteria = noise_from(opts), criteria_from(opts)
    init_spread = triple(opts, "init_spread", (0.2, 0.2, 0.5))
    samples = opts["samples"] if opts["samples"] is not None else 1024
    seed = opts["seed"] if opts["seed"] is not None else 0
    common: dict[str, Any] = dict(
        robot=robot, plant=plant, plant_spread=spread, noise=noise, criteria=criteria,
        init_spread=init_spread, samples=samples, seed=seed, threads=opts["threads"],
    )  # fmt: skip
    rows = against_peers(ref, gains, law=law, **common)
    yours = f"K = {format_gains(gains)}, law linear" if gains is not None else (
        f"law {law.name}: " + ", ".join(f"{k}={v:.6g}" for k, v in law.params().items())
    )  # fmt: skip
    print(f"on {samples} scenarios (seed {seed}), yours: {yours}")
    print(format_table(rows))
    if ahead := ahead_caution(rows, samples, first_row="yours", where=""):
        print(f"warning: {ahead}")
    doc: dict[str, Any] = {
        "gains": gains, "law": asdict(law), "samples": samples, "seed": seed,
        "table": [r.as_dict() for r in rows],
        **inputs_record(ref, robot, plant, spread, noise, criteria, init_spread),
        "version": __version__,
    }  # fmt: skip
    margin_map = None
    if opts["margins"] is not False:
        margin_map = margins(ref, np.zeros((2, 3)) if gains is None else gains, law=law, **common)
        doc["margins"] = margins_record(margin_map)
        print("margins, the robots on which yours converge in every scenario:")
        for line in doc["margins"]["every_scenario_converges"]:
            print(f"  {line}")
    if opts["out"]:
        out = out_dir(opts["out"])
        try:
            atomic_write_bytes(out / "compare.json", json.dumps(json_safe(doc), indent=2).encode())
            plot_compare(
                rows, out / "compare.png",
                title=f"yours: {yours}; {samples} scenarios (seed {seed}); red: p95",
                subtitle=subtitle(ref, robot, plant, spread, scenarios_record(doc, seed)),
            )  # fmt: skip
            if margin_map is not None:
                plot_map(margin_map, out / "margins.png")
        except OSError as exc:
            raise UsageError(f"out: cannot write to {str(out)!r}: {exc.strerror or exc}") from None
        wrote = [out / "compare.json", out / "compare.png"]
        wrote += [out / "margins.png"] if margin_map is not None else []
        print("wrote " + ", ".join(str(f) for f in wrote))
    return 0
