"""What counts as converged, from the command line (--position-tol, --heading-tol, --window,
--divergence-bound), and the map's word when the tolerance is tighter than the pose noise."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast.cli import main
from wmr_fast.maps import best_cell_warnings

REF = w.Reference.figure_eight(duration=8.0)
K = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
LOOSE = ["--position-tol", "0.1", "--heading-tol", "0.2", "--window", "0.5",
         "--divergence-bound", "3"]  # fmt: skip


def test_the_criteria_flags_reach_simulate_sweep_and_tune(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    crit = w.Criteria(position_tol=0.1, heading_tol=0.2, window=0.5, divergence_bound=3.0)
    assert main(["simulate", "--duration", "8", "--pose=1.1,0.85,0.3", *LOOSE,
                 "--out", str(tmp_path / "s")]) == 0  # fmt: skip
    out = capsys.readouterr().out
    want = w.simulate(REF, K, [1.1, 0.85, 0.3], robot=w.Robot.small(), criteria=crit)
    assert f"settling={want.settling_time[0]:.3f} s" in out
    default = w.simulate(REF, K, [1.1, 0.85, 0.3], robot=w.Robot.small())
    assert want.settling_time[0] != default.settling_time[0]
    for cmd, extra in (
        ("sweep", ["--k11", "1:2:2", "--k23", "1:2:2"]),
        ("tune", ["--budget", "8"]),
    ):
        folder = tmp_path / cmd
        argv = [cmd, "--duration", "8", "--samples", "4", *extra, *LOOSE, "--out", str(folder),
                "--no-progress"]  # fmt: skip
        assert main(argv) == 0, capsys.readouterr().err
        summary = folder / ("summary.json" if cmd == "sweep" else "tuned.json")
        text = json.loads(summary.read_text())
        got = text["inputs"]["criteria"] if cmd == "sweep" else text["criteria"]
        assert got == {"position_tol": 0.1, "heading_tol": 0.2, "window": 0.5,
                       "divergence_bound": 3.0}  # fmt: skip
    capsys.readouterr()
    assert main(["sweep", "--position-tol", "-1"]) == 2
    assert "position_tol" in capsys.readouterr().err


def test_a_noisy_map_that_does_not_converge_gives_its_final_errors_against_the_tolerances() -> None:
    from wmr_fast.maps import best_cell

    noise = w.Noise(pose_std=(0.1, 0.1, 0.01))
    grid = np.array([1.0, 3.0])
    tight = w.sweep(REF, grid, grid, samples=4, noise=noise, base_gains=K)
    assert float(tight.converged_fraction.max()) < 1.0
    best = best_cell(tight)
    (text,) = [t for t in best_cell_warnings(tight) if "converged" in t]
    assert "with noise on" in text and "--position-tol" in text
    assert f"median final error is {best['final_error_median']:.3g} m" in text
    loose = w.sweep(REF, grid, grid, samples=4, noise=noise, base_gains=K,
                    criteria=w.Criteria(position_tol=0.3, heading_tol=0.5))  # fmt: skip
    assert float(loose.converged_fraction.max()) == 1.0
    assert not any("with noise on" in t for t in best_cell_warnings(loose))
    # Without noise the usual advice, with the best cell's medians against the tolerances.
    plain = w.sweep(REF, np.array([0.01, 0.02]), grid, samples=4, base_gains=K)
    assert float(plain.converged_fraction.max()) < 1.0
    assert not any("with noise on" in t for t in best_cell_warnings(plain))
    (text,) = [t for t in best_cell_warnings(plain) if "converged" in t]
    best = best_cell(plain)
    assert text.endswith(
        f" (the best cell's median final error is {best['final_error_median']:.3g} m and "
        f"{best['final_heading_error_median']:.3g} rad against position_tol 0.02 m and "
        "heading_tol 0.05 rad)"
    )


def test_a_map_whose_robot_cannot_drive_the_reference_says_so_first(tmp_path) -> None:
    """The FeasibilityWarning of the sweep is also the map's first caution, so the report and
    summary.json say it; the CLI prints it once (on stderr, as the warning)."""
    import warnings

    from wmr_fast.feasibility import INFEASIBLE

    grid = np.array([1.0, 3.0])
    tb3 = w.Robot(0.16, v_max=0.22, w_max=2.84)  # the figure-eight needs 0.328 m/s
    with pytest.warns(w.FeasibilityWarning) as rec:
        ds = w.sweep(REF, grid, grid, samples=4, robot=tb3)
    texts = best_cell_warnings(ds)
    assert texts[0] == str(rec[0].message) and texts[0].startswith(INFEASIBLE)
    assert "speed |v_r| 0.328 m/s at t=0.00 s is 1.49x v_max=0.22" in texts[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.FeasibilityWarning)
        fine = w.sweep(REF, grid, grid, samples=4, robot=w.Robot.small())
    assert not any(t.startswith(INFEASIBLE) for t in best_cell_warnings(fine))
    # Read back from its NetCDF (by xarray, and as the report reads it), it still says it.
    import xarray as xr

    from wmr_fast.maps import MapData

    ds.to_netcdf(tmp_path / "map.nc")
    assert best_cell_warnings(xr.load_dataset(tmp_path / "map.nc"))[0] == texts[0]
    assert best_cell_warnings(MapData.from_netcdf(tmp_path / "map.nc"))[0] == texts[0]


def test_a_best_cell_that_converges_only_just_says_its_final_errors_are_the_tolerance() -> None:
    """A path that ends at rest, tracked with one step of delay: every scenario ends with the
    same few centimetres of error, whatever its initial one. With a tolerance just above it
    the map converges everywhere, and the caution says how little room there is."""
    robot = w.Robot(0.69, v_max=4.0, w_max=10.0, a_max=20.0)
    ref = w.Reference.from_waypoints([[0, 0], [2, 1], [4, -1], [6, 0]], v_max=3.0, a_max=2.5,
                                     ts=0.02)  # fmt: skip
    gains, plant = [[5.47, 0.0, 0.0], [0.0, 5.0, 10.84]], w.Plant(delay_steps=1)
    own = float(np.hypot(*w.simulate(ref, gains, [0, 0, 0], robot=robot, plant=plant)
                         .final_error[0][:2]))  # fmt: skip
    assert 0.01 < own < 0.05

    def cautions(tol: float) -> list[str]:
        ds = w.sweep(ref, np.array([5.47]), np.array([10.84]), samples=8, robot=robot,
                     plant=plant, criteria=w.Criteria(position_tol=tol, window=0.5))  # fmt: skip
        assert float(ds.converged_fraction.min()) == 1.0
        return [t for t in best_cell_warnings(ds) if "only just" in t]

    (text,) = cautions(1.1 * own)
    assert "of position_tol" in text and "the loop's own error on this path" in text
    assert f"the median is {own:.3g} m" in text
    assert cautions(3.0 * own) == []
