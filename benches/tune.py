"""Robust tuning on the problem of issue 13's "done when": the figure-eight, ``Robot.small()``, one
step of actuation delay and ±5 % wheel-base mismatch, every option of ``wmr_fast.tune`` at its
default. Prints the wall time and the held-out table, whether the tuned row converges at least
as often as every other row with a smaller p95 ISE, and the same table on a second, larger set
of fresh scenarios (not timed) so that a win is not the luck of one draw.

    python benches/tune.py [--fresh 8192] [--fresh-seed 1000]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import wmr_fast as w
from wmr_fast import _core
from wmr_fast.compare import Contender, Row, compare, format_table
from wmr_fast.simulate import core_options


def verdict(rows: list[Row]) -> str:
    tuned, others = rows[0], rows[1:]
    lines = []
    for r in others:
        conv = tuned.converged_fraction >= r.converged_fraction
        p95 = tuned.ise_p95 < r.ise_p95
        ok = "ok  " if conv and p95 else "FAIL"
        lines.append(
            f"{ok} tuned vs {r.name}: converged {100 * tuned.converged_fraction:.1f}% >= "
            f"{100 * r.converged_fraction:.1f}%: {conv}; p95 ISE {tuned.ise_p95:.4g} < "
            f"{r.ise_p95:.4g}: {p95} ({100 * (1 - tuned.ise_p95 / r.ise_p95):+.1f}%)"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fresh", type=int, default=8192, help="scenarios of the untimed re-check")
    ap.add_argument("--fresh-seed", type=int, default=1000, help="their seed")
    args = ap.parse_args()

    ref = w.Reference.figure_eight()
    robot = w.Robot.small()
    spread = w.PlantSpread(delay_steps=(1, 1), wheel_base_scale=(0.95, 1.05))
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
        f"wmr_fast {w.__version__}, NumPy {np.__version__}"
    )
    t0 = time.perf_counter()
    r = w.tune(ref, robot=robot, plant_spread=spread, progress=False)
    wall = time.perf_counter() - t0
    t = r.timings
    print(
        f"tune: {wall:.2f} s wall (map {t['map_s']:.2f} s, search {t['search_s']:.2f} s, "
        f"{r.evaluations} evaluations in {len(r.history)} generations, table "
        f"{t['validation_s']:.2f} s)"
    )
    print(f"K = {r.gains.round(4).tolist()}")
    print(f"\n{r.validation_samples} held-out scenarios (seed {r.validation_seed}):")
    print(r.table_text())
    print(verdict(r.table))

    poses = _core.initial_poses(ref, (0.2, 0.2, 0.5), args.fresh_seed, args.fresh)
    rows = compare(
        ref,
        [Contender(row.name, row.law, row.gains) for row in r.table],
        poses,
        plant=spread.draw(args.fresh_seed, args.fresh),
        options=core_options(
            robot=robot, law="linear", criteria=None, noise=None, seed=args.fresh_seed
        ),
    )
    print(f"\nre-check on {args.fresh} other fresh scenarios (seed {args.fresh_seed}):")
    print(format_table(rows))
    print(verdict(rows))


if __name__ == "__main__":
    main()
