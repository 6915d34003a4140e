"""Maps over the robot: the actuation delay and the calibration scales as a map's axes
(``axes={"k11": ..., "delay_steps": ...}``, ``--axis delay_steps=0:3``). Each cell is the map of
one fixed Plant to the bit; the delay axis finds the sampled bounds ``k11 Ts = 2 sin(pi / (2 (2d
+ 1)))``; the best cell is the best choice at its worst robot; the report re-runs that robot."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import cli
from wmr_fast.maps import (
    ROLLOUT_VARS,
    best_cell,
    best_cell_warnings,
    cell_plant,
    holds_for,
    holds_text,
    ranked_cells,
)

LINE = w.Reference.line(speed=0.5, duration=10.0)
FIG = w.Reference.figure_eight(duration=8.0)
BASE = [[1.2, 0.0, 0.0], [0.0, 5.0, 8.0]]


def _bound(d: int) -> float:
    return 2.0 * np.sin(np.pi / (2 * (2 * d + 1)))


def test_a_delay_axis_finds_each_delay_s_sampled_bound() -> None:
    # On a line with no limits the e1 channel is alone: e_{k+1} = e_k - k11 Ts e_{k-d}. Each
    # delay's row must turn unstable (linear radius > 1, rollouts diverging) at its own bound.
    k11 = np.arange(10.0, 70.0, 0.5)
    ds = w.sweep(LINE, axes={"k11": k11, "delay_steps": [0, 1, 2, 3]}, samples=4, robot=None,
                 base_gains=[[0, 0, 0], [0, 5, 5]])  # fmt: skip
    assert ds["converged_fraction"].dims == ("k11", "delay_steps")
    ts = LINE.ts
    for j, d in enumerate(range(4)):
        at = _bound(d) / ts
        rho = ds["sampled_spectral_radius"].values[:, j]
        first = k11[np.argmax(rho > 1.0)]
        assert at < first <= at + 0.5, (d, first, at)
        assert np.all(rho[k11 < at] < 1.0), d
        div = ds["diverged_fraction"].values[:, j]
        assert div[k11 < at].max() == 0.0 and div[k11 > 1.12 * at].min() == 1.0, d
    assert ds.attrs["linear_delay_comment"].startswith("the linear verdicts are computed with each")


@pytest.mark.parametrize(
    ("name", "values", "plant"),
    [
        ("delay_steps", [0.0, 2.0], lambda v: w.Plant(delay_steps=int(v))),
        ("wheel_base_scale", [0.9, 1.1], lambda v: w.Plant(wheel_base_scale=v)),
        ("wheel_scale", [0.95, 1.05], lambda v: w.Plant(wheel_scale=v)),
        ("wheel_scale_left", [0.97], lambda v: w.Plant(wheel_scale=(1.02, v))),
    ],
)
def test_each_robot_column_is_the_map_of_that_fixed_plant(name: str, values: list, plant) -> None:
    base = w.Plant(wheel_scale=(1.02, 1.0), delay_steps=1) if name == "wheel_scale_left" else None
    k11 = np.array([0.8, 3.0, 20.0])
    kw: dict[str, Any] = dict(samples=6, seed=5, robot=w.Robot.small(), base_gains=BASE)
    m = w.run_sweep(FIG, axes={"k11": k11, name: values}, plant=base, **kw)
    for j, v in enumerate(values):
        fixed = plant(v)
        if base is not None:
            fixed = w.Plant(delay_steps=1, wheel_scale=fixed.table[0, 2:].tolist())
        one = w.run_sweep(FIG, axes={"k11": k11, "k23": [8.0]}, plant=fixed, **kw)
        for var in (*ROLLOUT_VARS, "sampled_spectral_radius"):
            np.testing.assert_array_equal(m.cells[var][:, j], one.cells[var][:, 0], err_msg=var)


def test_the_best_cell_is_the_best_choice_at_its_worst_robot() -> None:
    k11 = np.geomspace(0.5, 60, 10)
    ds = w.sweep(FIG, axes={"delay_steps": [0, 1, 2, 3], "k11": k11}, samples=8,
                 robot=w.Robot.small(), base_gains=BASE)  # fmt: skip
    conv = ds["converged_fraction"].values  # (delay, k11)
    best = best_cell(ds)
    i = int(np.flatnonzero(k11 == best["k11"])[0])
    # The best k11's worst robot is where the star sits, and no k11 has a better worst case.
    assert best["converged_fraction"] == conv[:, i].min() == conv.min(axis=0).max()
    assert conv[int(best["delay_steps"]), i] == conv[:, i].min()
    ranked = ranked_cells(ds)
    assert ranked.size == k11.size and int(ranked[0]) == np.ravel_multi_index(
        (int(best["delay_steps"]), i), conv.shape
    )
    text = " ".join(best_cell_warnings(ds, best))
    assert "delay_steps is the robot's, not a choice" in text, text
    assert "delay_steps =" in text and "edge (delay_steps" not in text, text
    # Two robot axes: the gains are fixed; the star is the robot they fare worst on.
    two = w.sweep(FIG, axes={"delay_steps": [0, 3], "wheel_base_scale": [0.9, 1.1]}, samples=4,
                  robot=w.Robot.small(), base_gains=BASE)  # fmt: skip
    b = best_cell(two)
    full = two["converged_fraction"].values == 1.0
    assert len(holds_for(two, b)) == full.sum()
    assert holds_text(two, b).endswith(f"for {full.sum()} of the map's 4 robots")
    flat = np.argsort(two["ise_p95"].values, axis=None)[-1]
    assert two["converged_fraction"].values.min() == b["converged_fraction"]
    assert "both axes are the robot's" in best_cell_warnings(two, b)[0]
    assert int(ranked_cells(two)[0]) in (flat, int(np.argmin(two["converged_fraction"].values)))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(axes={"k11": [1.0], "delay_steps": [0.5]}), r"whole numbers of steps >= 0, got 0.5"),
        (dict(axes={"k11": [1.0], "delay_steps": [-1.0, 0.0]}), r"delay_steps.*got -1"),
        (dict(axes={"k11": [1.0], "delay_steps": [0.0, 9999.0]}), r"delay_steps: must be < \d+"),
        (dict(axes={"k11": [1.0], "wheel_base_scale": [-1.0, 1.0]}), r"a scale must be > 0"),
        (dict(axes={"wheel_scale": [1.0], "wheel_scale_left": [1.0]}), r"both set a wheel"),
        (
            dict(axes={"k11": [1.0], "delay_steps": [0.0]},
                 plant_spread=w.PlantSpread(wheel_base_scale=(0.9, 1.1))),
            r"plant_spread: a map over the robot's delay_steps takes one fixed plant",
        ),
        (
            dict(axes={"k11": [1.0], "delay_steps": [0.0]},
                 plant=w.Plant(wheel_base_scale=[1.0, 1.1])),
            r"plant: a map over the robot takes one Plant",
        ),
        (
            dict(axes={"k11": [1.0], "delay_steps": [0.0]}, plant=w.Plant(delay_steps=1)),
            r"plant: it sets delay_steps \(1\), which the axis 'delay_steps' varies",
        ),
    ],
)  # fmt: skip
def test_bad_robot_axes_raise(kw: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        w.sweep(FIG, samples=2, **kw)


def test_the_cli_maps_the_robot_and_the_report_reruns_its_worst_robot(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from wmr_fast.maps import MapData
    from wmr_fast.report import build_report

    out = tmp_path / "m"
    argv = ["sweep", "--axis", "k11=0.5:40:6", "--axis", "delay_steps=0:3", "--samples", "6",
            "--duration", "8", "--wheel-scale", "1.0,0.98", "--base-gains", "0,0,0,0,5,6",
            "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "at their worst robot delay_steps=" in text, text
    assert "converges in every scenario for delay_steps = " in text, text
    m = MapData.from_netcdf(out / "map.nc")
    assert m.names == ("k11", "delay_steps") and m.y.tolist() == [0.0, 1.0, 2.0, 3.0]
    summary = json.loads((out / "summary.json").read_text())
    best = summary["best"]
    assert summary["warnings"][0].startswith("delay_steps is the robot's"), summary["warnings"]
    # The cell's robot: the fixed wheels of the command line with the cell's delay. Re-run
    # with it, the map's scenarios give the cell's statistics to the bit.
    table = cell_plant(m, best)
    assert table.tolist() == [[best["delay_steps"], 1.0, 1.0, 0.98]]
    r = w.simulate(FIG, best["gains"], m.initial_pose, robot=w.Robot.small(),
                   plant=w.Plant.from_table(table))  # fmt: skip
    assert np.median(r.ise) == best["ise_median"]
    # The robots the best k11 holds for: every delay whose cell converged in every scenario.
    i = int(np.flatnonzero(m.x == best["k11"])[0])
    held = [d for d, c in zip(m.y, m.cells["converged_fraction"][i], strict=True) if c == 1.0]
    assert [h["delay_steps"] for h in best["holds_for"]] == held and held
    page = build_report(out)
    assert "converges in every scenario for delay_steps = " in page
    assert f"plant = w.Plant(delay_steps={int(best['delay_steps'])}" in page
    assert "best values of k11, each at its worst robot" in page
    # A delay axis written as a time, or as a range the CLI cannot read: one line, exit 2.
    for bad, why in (
        (["--axis", "delay_steps=0:40ms"], "(a time? delay_steps counts control steps"),
        (["--axis", "delay_steps=3:1"], "need 0 <= LO <= HI"),
        (["--axis", "delay=0:3"], "unknown name 'delay' (did you mean delay_steps?)"),
        (["--axis", "delay_steps=0:3", "--delay", "1:2"], "not LO:HI ranges"),
        (["--axis", "delay_steps=0:3", "--delay", "1"], "which the axis 'delay_steps' varies"),
    ):
        assert cli.main(["sweep", "--axis", "k11=1:2:2", *bad, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and why in err, err


def test_a_checkpointed_map_over_the_robot_resumes_to_the_bit(tmp_path: Path) -> None:
    c = str(tmp_path / "c")
    kw: dict[str, Any] = dict(samples=4, robot=w.Robot.small(), base_gains=BASE, tile_cells=3)
    axes = {"k11": [1.0, 3.0], "delay_steps": [0, 1, 2]}
    first = w.run_sweep(FIG, axes=axes, checkpoint=c, **kw)
    again = w.run_sweep(FIG, axes=axes, checkpoint=c, **kw)
    assert json.loads(again.attrs["timings"])["tiles_run"] == 0
    for name, cells in first.cells.items():
        np.testing.assert_array_equal(again.cells[name], cells, err_msg=name)
    with pytest.raises(ValueError, match="checkpoint"):  # other robots: not this map's tiles
        w.run_sweep(FIG, axes={"k11": [1.0, 3.0], "delay_steps": [0, 1, 3]}, checkpoint=c, **kw)
