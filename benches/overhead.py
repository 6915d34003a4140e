"""The per-call overhead of ``wmr_fast.simulate``: a one-step call (nearly all overhead) beside
the bare ``_core.simulate`` call it makes, and the Python wrapper alone (the core replaced by a
stub that returns a prepared result). Best of ``--repeat`` runs of ``--calls`` calls, in us.

    python benches/overhead.py [--calls 20000] [--repeat 7]

The first line is ``benches/peers.py``'s N=1 figure (a 1-step figure-eight, gains and pose as
arrays, ``robot=w.Robot.small()`` built in the call, ``threads=1``).
"""

from __future__ import annotations

import argparse
import sys
import time
import types
from collections.abc import Callable
from typing import Any

import numpy as np

import wmr_fast as w
from wmr_fast import _core

sim = sys.modules["wmr_fast.simulate"]


def best(f: Callable[[], object], calls: int, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(calls):
            f()
        times.append((time.perf_counter() - t) / calls)
    return min(times) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    n, rep = a.calls, a.repeat
    one = w.Reference.figure_eight(duration=0.033)
    gains = np.array([[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]])
    pose = np.array([1.1, 0.8, 0.0])
    robot = w.Robot.small()
    peers = best(lambda: w.simulate(one, gains, pose, robot=w.Robot.small(), threads=1), n, rep)
    print(f"peers.py's N=1 call (Robot.small() per call, threads=1): {peers:6.2f} us")
    as_lists = (gains.tolist(), pose.tolist())
    opts = sim.core_options(robot=robot, law="linear", criteria=None, noise=None, seed=0)
    k, p = gains.reshape(1, 6), pose.reshape(1, 3)

    def core() -> Any:
        return _core.simulate(
            one, k, p, record=False, threads=None, record_limit=1 << 30, plant=None, **opts
        )

    out = core()
    stub = types.SimpleNamespace(
        Reference=_core.Reference, Robot=_core.Robot, simulate=lambda *_a, **_k: dict(out)
    )
    for name, rb in (("robot=Robot.small()", robot), ("robot=None", None)):
        full = best(lambda rb=rb: w.simulate(one, *as_lists, robot=rb), n, rep)
        sim._core = stub
        try:
            alone = best(lambda rb=rb: w.simulate(one, *as_lists, robot=rb), n, rep)
        finally:
            sim._core = _core
        print(
            f"{name:20s} simulate(ref, lists, ...) {full:6.2f} us; the wrapper alone (stub core) "
            f"{alone:6.2f} us"
        )
    print(f"_core.simulate alone (arrays ready, robot=Robot.small()): {best(core, n, rep):6.2f} us")


if __name__ == "__main__":
    main()
