"""The ``wmr-fast`` command line: ``sweep``, ``tune``, ``compare``, ``simulate``, ``analyze`` and
``report``.

Errors in the user's input print one line on stderr and exit with status 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable, Sequence

from .. import __version__
from . import analyze, compare, report, simulate, sweep, tune
from .parser import Parser, UsageError

__all__ = ["UsageError", "build_parser", "main"]

Command = Callable[[argparse.Namespace], int]


_COMMANDS: list[Callable[[argparse._SubParsersAction[Parser]], None]] = [
    sweep.add,
    tune.add,
    compare.add,
    simulate.add,
    analyze.add,
    report.add,
]


def build_parser() -> Parser:
    parser = Parser(prog="wmr-fast", description=__doc__)
    parser.add_argument("--version", action="version", version=f"wmr-fast {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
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
        # One line, whatever the message holds (user text may carry newlines). pyo3 names the
        # argument of a failed conversion in a note ("while processing 'reversed'"), not in the
        # message: keep it.
        notes = getattr(exc, "__notes__", None) or []
        text = " ".join([str(exc), *(f"({n})" for n in notes)])
        print("wmr-fast: error: " + " ".join(text.split()), file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print("wmr-fast: interrupted" + (f"; {exc}" if str(exc) else ""), file=sys.stderr)
        return 130
