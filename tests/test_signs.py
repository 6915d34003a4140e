"""The linear law's k22 against the driving direction (``wmr_fast._signs``): the claim checked on
the linearised loop (NumPy's eigenvalues) and on rollouts, and the warning given when it bites."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast.maps import map_attr

FORWARD = w.Reference.from_waypoints([[0, 0, 0], [1.5, 0.5, 0.6], [2.0, 1.5, 1.5708]],
                                     v_max=0.2, a_max=0.3)  # fmt: skip
REVERSE = w.Reference.from_waypoints([[2.0, 0, 0], [0.5, 0.5, 0.3], [0, 1.5, -1.5708]],
                                     v_max=0.2, a_max=0.3, reversed=True)  # fmt: skip


def _k(k22: float) -> list[list[float]]:
    return [[1.5, 0.0, 0.0], [0.0, k22, 6.0]]


@pytest.mark.parametrize("v_r", [0.2, -0.2])
@pytest.mark.parametrize("k22", [5.0, -5.0])
def test_the_linearised_loop_is_stable_only_for_k22_v_r_positive(v_r: float, k22: float) -> None:
    a = w.closed_loop_matrix(_k(k22), v_r, 0.0)
    stable = bool(np.linalg.eigvals(a).real.max() < 0)
    assert stable == (k22 * v_r > 0)


@pytest.mark.parametrize(
    "ref", [w.Reference.circle(direction=-1), w.Reference.line(direction=-1, duration=20.0)]
)
def test_driving_in_reverse_with_k22_positive_fails_and_is_warned(ref: w.Reference) -> None:
    poses = [[ref.x[0] + 0.1, ref.y[0] - 0.1, ref.theta[0] + 0.2]]
    with pytest.warns(w.GainSignWarning, match=r"k22 = 5 with the reference driving in reverse"):
        bad = w.simulate(ref, _k(5.0), poses)
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.GainSignWarning)
        good = w.simulate(ref, _k(-5.0), poses)
        # The laws whose k22 = g v_r follow the direction.
        w.simulate(ref, _k(5.0), poses, law="scheduled")
    assert good.converged[0] and not bad.converged[0]
    assert np.hypot(*bad.final_error[0, :2]) > 1.0 > 1000 * np.hypot(*good.final_error[0, :2])


def test_the_paths_and_gains_that_work_are_not_warned() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.GainSignWarning)
        w.simulate(FORWARD, _k(5.0), [0.0, 0.05, 0.0])
        w.simulate(REVERSE, _k(-5.0), [2.0, 0.05, 0.0])
        w.simulate(REVERSE, _k(0.0), [2.0, 0.05, 0.0])  # no lateral feedback: nothing to say
        w.simulate(REVERSE, _k(5.0), [2.0, 0.05, 0.0], law=w.Law.ramsete())


def test_forward_with_k22_negative_and_a_path_both_ways_are_warned() -> None:
    with pytest.warns(w.GainSignWarning, match=r"k22 = -5 with the reference driving forward"):
        w.simulate(FORWARD, _k(-5.0), [0.0, 0.05, 0.0])
    # Forward along +x until t = 1, then back facing +x: both ways.
    t = np.linspace(0, 2, 101)
    both = w.Reference.from_samples(t, t * (2 - t), 0 * t, theta=0 * t)
    with pytest.warns(w.GainSignWarning, match=r"drives both ways \(v_r < 0 on 5\d%"):
        w.simulate(both, _k(5.0), [0.0, 0.0, 0.0])
    # A map's k22 axis: the values with the wrong sign are named.
    with pytest.warns(w.GainSignWarning, match=r"k22 = -4 to -1 with the reference driving"):
        w.sweep(FORWARD, axes={"k22": [-4.0, -1.0, 2.0], "k23": [1.0, 4.0]}, samples=2)


def test_the_cli_sweep_s_default_k22_follows_the_direction(tmp_path) -> None:
    import json

    from wmr_fast.cli import main

    for direction, want in (("-1", -5.0), ("1", 5.0)):
        out = tmp_path / direction
        with warnings.catch_warnings():
            warnings.simplefilter("error", w.GainSignWarning)
            rc = main(["sweep", "--reference", "circle", "--direction", direction, "--k11",
                       "1:2:2", "--k23", "1:2:2", "--samples", "2", "--out", str(out),
                       "--no-progress"])  # fmt: skip
        assert rc == 0
        summary = json.loads((out / "summary.json").read_text())
        assert summary["inputs"]["base_gains"][1][1] == want


def test_python_sweep_s_default_k22_is_the_cli_s_and_follows_the_direction() -> None:
    """``w.sweep`` without ``base_gains`` keeps a sideways offset dying out: ``k22 = 5`` (-5 in
    reverse), as the CLI's, not 0 (the lateral loop's pole at 0, so no cell of a line converges)."""
    grid = np.geomspace(0.5, 20.0, 4)
    for direction, want in ((1, 5.0), (-1, -5.0)):
        ref = w.Reference.line(speed=0.22, duration=20.0, direction=direction)
        with warnings.catch_warnings():
            warnings.simplefilter("error", w.GainSignWarning)
            ds = w.sweep(ref, grid, grid, samples=16, robot=w.Robot.small())
        assert map_attr(ds.attrs, "base_gains") == [[0.0, 0.0, 0.0], [0.0, want, 0.0]]
        assert float(ds.converged_fraction.max()) == 1.0
    # k22 = 0, given: no cell converges in half its scenarios on the line.
    zero = w.sweep(ref, grid, grid, samples=16, base_gains=np.zeros((2, 3)), robot=w.Robot.small())
    assert float(zero.converged_fraction.max()) < 0.5


def test_simulate_and_analyze_default_k22_follows_the_direction(tmp_path, capsys) -> None:
    import json

    from wmr_fast.cli import main

    back = ["--reference", "circle", "--direction", "-1"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.GainSignWarning)
        assert main(["simulate", *back, "--pose=1.05,0,-1.5", "--out", str(tmp_path)]) == 0
    assert "converged=True" in capsys.readouterr().out
    assert main(["analyze", *back, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["gains"][1][1] == -5.0
    # Given, it is taken as given, and warned about on stderr.
    assert main(["simulate", *back, "--k22", "5", "--pose=1.05,0,-1.5", "--out",
                 str(tmp_path)]) == 0  # fmt: skip
    out, err = capsys.readouterr()
    assert "converged=False" in out and "wmr-fast: warning: k22 = 5 with the reference" in err
