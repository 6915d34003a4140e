"""``wmr-fast report``: one HTML page from a sweep's output folder."""

from __future__ import annotations

import argparse

from .parser import Parser


def add(sub: argparse._SubParsersAction[Parser]) -> None:
    """Adds ``report`` and its options to the subcommands."""
    p = sub.add_parser(
        "report",
        help="one self-contained HTML page from a sweep's output folder",
        description="Reads DIR/map.nc and DIR/summary.json (and DIR/map.png) written by "
        "'wmr-fast sweep --out DIR' and writes one HTML file with every image inlined: the map, "
        "the best gains ready to paste, rollouts of the best cell's worst scenarios, a table of "
        "the best cells.",
    )
    p.add_argument("dir", metavar="DIR", help="a sweep's output folder")
    p.add_argument("--out", help="the HTML file (default DIR/report.html)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``wmr-fast report``: 0, or an exception that :func:`main` reports in one line."""
    from ..report import write_report

    path = write_report(args.dir, args.out)
    print(f"wrote {path}")
    return 0
