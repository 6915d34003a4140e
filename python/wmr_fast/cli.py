"""The ``wmr-fast`` command line: ``sweep``, ``simulate`` and ``analyze``.

Errors in the user's input print one line on stderr and exit with status 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

from . import __version__

Command = Callable[[argparse.Namespace], int]


class UsageError(Exception):
    """Bad command-line input: reported on one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


# --- simulate ------------------------------------------------------------------------------------


def _add_simulate(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("simulate", help="run one rollout and print its metrics")
    p.add_argument("--k11", type=float, default=2.0, help="gain k11 [1/s] (default 2)")
    p.add_argument("--k22", type=float, default=5.0, help="gain k22 [1/m s] (default 5)")
    p.add_argument("--k23", type=float, default=5.0, help="gain k23 [1/s] (default 5)")
    p.add_argument(
        "--pose",
        type=float,
        nargs=3,
        default=(1.1, 0.8, 0.0),
        metavar=("X", "Y", "THETA"),
        help="initial pose (default: the book's 1.1 0.8 0)",
    )
    p.add_argument("--no-limits", action="store_true", help="drive without the robot's limits")
    p.set_defaults(run=_run_simulate)


def _run_simulate(args: argparse.Namespace) -> int:
    from . import Reference, Robot, simulate

    ref = Reference.figure_eight()
    gains = [[args.k11, 0.0, 0.0], [0.0, args.k22, args.k23]]
    robot = None if args.no_limits else Robot.small()
    r = simulate(ref, gains, args.pose, robot=robot)
    e = r.final_error[0]
    print(f"reference      figure-eight, Ts={ref.ts} s, N={ref.steps}")
    print(f"ise            {r.ise[0]:.6g} m^2 s")
    print(f"final error    e1={e[0]:.3e} m  e2={e[1]:.3e} m  e3={e[2]:.3e} rad")
    print(f"converged      {bool(r.converged[0])}   diverged {bool(r.diverged[0])}")
    print(f"settling time  {r.settling_time[0]:.3f} s")
    print(f"saturated      {100 * r.saturated_fraction[0]:.1f}% of steps")
    return 0


# --- analyze -------------------------------------------------------------------------------------

_REFERENCES = ("figure-eight", "circle", "line")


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
    p.set_defaults(run=_run_analyze)


def _analysis(args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from . import Reference, analysis

    if args.reference == "figure-eight":
        ref = Reference.figure_eight()
    elif args.reference == "circle":
        ref = Reference.circle()
    else:
        ref = Reference.line()
    gains = [[args.k11, args.k12, args.k13], [args.k21, args.k22, args.k23]]
    rank = analysis.controllability_rank(ref.v, ref.w)
    frozen = analysis.frozen_poles(gains, ref, law=args.law)
    paper = analysis.paper_criterion(gains, ref, law=args.law)
    sampled = analysis.sampled_spectral_radius(gains, ref, law=args.law)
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
    rho = r["sampled_spectral_radius"]
    print(
        f"sampled loop     spectral radius of the {ref['steps']}-step product {rho:.4g}: "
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


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        run: Command = args.run
        return run(args)
    except UsageError as exc:
        print(f"wmr-fast: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError) as exc:
        print(f"wmr-fast: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wmr-fast: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
