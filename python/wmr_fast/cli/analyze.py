"""``wmr-fast analyze``: the linear analysis of one set of gains."""

from __future__ import annotations

import argparse
from typing import Any

from ..config import BOOK_LAWS, Law
from .options import (
    add_gain_options,
    add_law_options,
    add_path_options,
    add_robot_options,
    command_options,
    gains_from,
    law_from,
    plant_value,
    reference_from,
)
from .parser import Parser, UsageError


def add(sub: argparse._SubParsersAction[Parser]) -> None:
    """Adds ``analyze`` and its options to the subcommands."""
    p = sub.add_parser(
        "analyze",
        help="linear analysis: controllability, frozen poles, the paper's rule, exact verdicts",
        description="Every flag but --json may also come from --config FILE.toml (keys named "
        "like the flags, with underscores); flags win.",
    )
    p.add_argument("--config", help="a TOML file of options")
    add_gain_options(p)
    g = p.add_argument_group("reference")
    add_path_options(g)
    # The linear analysis has no limits; the robot shapes a TOML path with use_robot = true, so
    # that analyze sees the reference sweep and simulate see with the same flags.
    g = p.add_argument_group(
        "robot (only for a TOML path with use_robot = true: the linear analysis has no limits)"
    )
    add_robot_options(g)
    add_law_options(p.add_argument_group("law"))
    p.add_argument(
        "--json",
        action="store_true",
        help="print the results as JSON (an overflowed radius as Infinity, as Python writes it)",
    )
    p.add_argument(
        "--delay", metavar="N",
        help="actuation delay in whole steps, or a time with its unit (40ms: rounded to whole "
        "steps of Ts) (default 0)",
    )  # fmt: skip
    keys = {a.dest for a in p._actions if a.option_strings} - {"help", "config", "json"}
    p.set_defaults(run=run, config_keys=frozenset(keys))


def _analysis(args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from .. import analysis

    opts = command_options(args, args.config_keys)
    ref = reference_from(opts)
    gains = gains_from(opts, ref)
    law = law_from(opts)
    delay = 0 if opts["delay"] is None else plant_value("delay", opts["delay"], True, ref.ts)
    if not isinstance(delay, int):  # a range: analyze takes one robot
        raise UsageError(f"delay: expected one whole number of steps, got {opts['delay']!r}")
    if delay < 0:
        raise UsageError(f"delay: must be >= 0, got {delay}")
    rank = analysis.controllability_rank(ref.v, ref.w)
    frozen = analysis.frozen_poles(gains, ref, law=law)
    paper = analysis.paper_criterion(gains, ref, law=law)
    sampled = analysis.sampled_spectral_radius(gains, ref, law=law, delay_steps=delay)
    # Floquet multipliers need gains continuous in time: not LTV's and LQR's per-sample ones.
    per_sample = law.name in ("ltv", "lqr")
    floquet = (
        None
        if ref.period is None or per_sample
        else analysis.floquet_multipliers(gains, ref, law=law)
    )
    worst_bound = int(np.argmax(paper.bound))
    return {
        "reference": {
            "kind": ref.kind,
            "ts": ref.ts,
            "steps": ref.steps,
            "period": ref.period,
        },
        "law": law.name,
        "law_params": law.params(),
        "gains": gains,
        "controllability_rank": {"min": int(rank.min()), "max": int(rank.max())},
        "frozen": {
            "worst_real": frozen.worst_real,
            "worst_time": frozen.worst_time,
            "stable_samples": int(paper.frozen_ok.sum()),
        },
        # The paper's rule is on the k11 of the laws that take the book's gains.
        "paper_rule": {
            "holds": paper.holds,
            "ok_samples": int(paper.ok.sum()),
            "max_bound": float(paper.bound[worst_bound]),
            "max_bound_time": float(ref.t[worst_bound]),
        }
        if law.name in BOOK_LAWS
        else None,
        "samples": len(ref),
        "sampled_spectral_radius": sampled,
        "delay_steps": delay,
        "floquet_multipliers": None
        if floquet is None
        else [{"re": float(z.real), "im": float(z.imag), "abs": float(abs(z))} for z in floquet],
    }


def _verdict(stable: bool) -> str:
    return "stable" if stable else "UNSTABLE"


def run(args: argparse.Namespace) -> int:
    """Runs ``wmr-fast analyze``: 0, or an exception that :func:`main` reports in one line."""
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
    own = ", ".join(f"{n}={v:g}" for n, v in r["law_params"].items())
    law = f"{r['law']} ({own})" if own else r["law"]
    if Law(r["law"]).uses_gains:
        print(f"gains            K = {k}, law {law}")
    else:
        print(f"law              {law}")
    rank = r["controllability_rank"]
    print(
        f"controllability  rank of [B, AB, A^2B] along the reference: min {rank['min']}, "
        f"max {rank['max']}"
    )
    print(
        f"frozen poles     worst real part {fr['worst_real']:.4g} 1/s at "
        f"t={fr['worst_time']:.3f} s; stable at {fr['stable_samples']} of {n} samples"
    )
    if pr is None:
        print(f"paper's rule     n/a (a rule on the book's k11; the {r['law']} law sets its own)")
    else:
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
        why = (
            "the reference is not periodic"
            if ref["period"] is None
            else f"the {r['law']} law's gains are per sample, not continuous in time"
        )
        print(f"Floquet          n/a ({why})")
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
