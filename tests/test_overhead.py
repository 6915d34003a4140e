"""The Python wrapper of a small ``simulate`` call does no needless work: its input checks on a
few gains and poses run no NumPy reduction (each costs ~1 us, against the ~5 us of a one-step
Rust call), and the feasibility check, which reads the whole reference, runs once for a loop
over one reference even when the loop builds an equal robot per call. Every check still runs:
tests/test_bad_input.py holds the messages."""

from __future__ import annotations

import cProfile
import pstats
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import wmr_fast as w

REF = w.Reference.line(ts=0.033, duration=0.033)  # one step
GAINS = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]


def _numpy_reductions(f: Callable[[], object], calls: int = 5) -> int:
    """How many NumPy reductions (``ufunc.reduce`` and the ndarray methods that wrap it) run in
    ``calls`` calls of ``f``."""
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(calls):
        f()
    prof.disable()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    names = {"reduce", "all", "any", "max", "min", "_all", "_any", "_amax", "_amin"}
    n = 0
    for (file, _line, name), (_cc, ncalls, *_rest) in stats.items():
        bare = name.split("'")[1] if name.startswith("<method '") else name
        if bare in names and ("numpy" in name or "numpy" in file):
            n += ncalls
    return n


@pytest.mark.parametrize("robot", [None, w.Robot.small()])
@pytest.mark.parametrize(
    ("gains", "poses"),
    [
        (GAINS, [0.0, 0.1, 0.0]),
        (np.array(GAINS), np.array([[0.0, 0.1, 0.0], [0.1, 0.0, 0.2]])),
    ],
)
def test_a_small_call_runs_no_numpy_reduction(
    robot: w.Robot | None, gains: Any, poses: Any
) -> None:
    w.simulate(REF, gains, poses, robot=robot)  # the reference's unit check is cached
    n = _numpy_reductions(lambda: w.simulate(REF, gains, poses, robot=robot))
    assert n == 0, f"{n} NumPy reductions in 5 one-step calls"


def test_the_checks_still_read_every_value() -> None:
    with pytest.raises(ValueError, match=r"gains: must be finite, got nan at index \(1, 2\)"):
        w.simulate(REF, [[2.0, 0.0, 0.0], [0.0, 5.0, np.nan]], [0.0, 0.1, 0.0])
    with pytest.raises(ValueError, match=r"initial_poses: must be finite, got inf at index \(2,\)"):
        w.simulate(REF, GAINS, [0.0, 0.1, np.inf])
    with pytest.warns(w.UnitWarning, match="initial_poses: heading -90 rad"):
        w.simulate(REF, GAINS, [[0.0, 0.1, 0.0], [0.0, 0.0, -90.0]])


def test_feasibility_is_checked_once_for_equal_robots(monkeypatch: pytest.MonkeyPatch) -> None:
    feas = sys.modules["wmr_fast.feasibility"]
    ref = w.Reference.figure_eight()
    calls = []
    real = feas._core.feasibility

    def counting(*args: object) -> object:
        calls.append(args)
        return real(*args)

    monkeypatch.setattr(feas._core, "feasibility", counting)
    for _ in range(5):
        w.simulate(ref, GAINS, [1.1, 0.8, 0.0], robot=w.Robot.small())
    assert len(calls) == 1
    # A different robot is checked (and warned about: the figure-eight needs 0.33 m/s).
    with pytest.warns(w.FeasibilityWarning):
        w.simulate(ref, GAINS, [1.1, 0.8, 0.0], robot=w.Robot(0.16, v_max=0.2))
    assert len(calls) == 2
