"""The ``wmr-fast`` command line: ``sweep``, ``simulate`` and ``analyze``.

Errors in the user's input print one line on stderr and exit with status 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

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


# --- entry point ---------------------------------------------------------------------------------

_COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [_add_simulate]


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
