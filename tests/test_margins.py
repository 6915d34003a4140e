"""The margins of chosen gains: a map over (delay_steps, wheel_base_scale) around the robot they
were chosen for, checked cell by cell against simulate with that robot's Plant, its axes, its
lines, and what wmr-fast tune writes and prints."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import cli
from wmr_fast.margins import margin_axes, margins_lines

REF = w.Reference.figure_eight(duration=8.0)
K = [[2.0, 0.0, 0.0], [0.0, 5.0, 12.0]]


def test_each_cell_is_simulate_on_that_robot() -> None:
    """Independent of the sweep's tiles and robot groups: each cell's converged fraction and
    median ISE from simulate, one Plant at a time, on the map's own scenarios."""
    spread = w.PlantSpread(delay_steps=(0, 1), wheel_base_scale=(0.97, 1.03))
    m = w.margins(REF, K, robot=w.Robot.small(), plant_spread=spread, samples=16, seed=3)
    assert list(m["delay_steps"]) == [0, 1, 2, 3, 4]
    np.testing.assert_allclose(m["wheel_base_scale"], [0.9, 0.95, 1.0, 1.05, 1.1])
    conv = np.asarray(m["converged_fraction"])
    ise = np.asarray(m["ise_median"])
    for i, d in enumerate(m["delay_steps"]):
        for j, s in enumerate(m["wheel_base_scale"]):
            plant = w.Plant(delay_steps=int(d), wheel_base_scale=float(s))
            r = w.simulate(REF, K, m.initial_pose, robot=w.Robot.small(), plant=plant)
            assert conv[i, j] == np.mean(r.converged), (d, s)
            assert ise[i, j] == np.median(r.ise), (d, s)
    # Four steps of delay break what no delay holds (the sampled loop is unstable there), and
    # at three a wheel base shorter than measured (turning faster) loses more.
    assert conv[-1].max() < 0.2 < 0.7 < conv[0].min()
    radius = np.asarray(m["sampled_spectral_radius"])
    assert radius[-1].min() > 1.0 > radius[0].max()
    assert conv[3, 0] < conv[3, -1]


def test_the_axes_follow_what_the_gains_were_chosen_for() -> None:
    axes = margin_axes(None, None, 1000)
    assert list(axes["delay_steps"]) == [0, 1, 2, 3]
    np.testing.assert_allclose(axes["wheel_base_scale"], [0.9, 0.95, 1.0, 1.05, 1.1])
    spread = w.PlantSpread(delay_steps=(1, 2), wheel_base_scale=(0.9, 1.02))
    axes = margin_axes(None, spread, 1000)
    assert list(axes["delay_steps"]) == [0, 1, 2, 3, 4, 5]
    np.testing.assert_allclose(axes["wheel_base_scale"][[0, -1]], [0.8, 1.2])
    axes = margin_axes(w.Plant(delay_steps=3, wheel_base_scale=1.1), None, 1000)
    assert axes["delay_steps"][-1] == 6
    np.testing.assert_allclose(axes["wheel_base_scale"][[0, -1]], [0.8, 1.2])
    # Never a delay as long as the reference.
    assert margin_axes(w.Plant(delay_steps=3), None, 5)["delay_steps"][-1] == 4


def test_fixed_wheel_scales_are_kept() -> None:
    """A miscalibrated wheel chosen for stays in every cell: the map equals simulate with it."""
    plant = w.Plant(delay_steps=1, wheel_scale=(1.0, 0.97))
    m = w.margins(REF, K, plant=plant, samples=8)
    cell = w.Plant(delay_steps=2, wheel_base_scale=1.1, wheel_scale=(1.0, 0.97))
    r = w.simulate(REF, K, m.initial_pose, plant=cell)
    assert np.asarray(m["ise_median"])[2, -1] == np.median(r.ise)


def test_the_lines_read_each_delay_s_row() -> None:
    m = w.margins(REF, K, samples=4)
    conv = np.zeros((4, 5))
    conv[0] = 1.0
    conv[1, 2:] = 1.0
    conv[2, [0, 2]] = 1.0
    m.cells["converged_fraction"] = conv
    assert margins_lines(m) == [
        "delay 0 steps: every wheel base from ×0.9 to ×1.1",
        "delay 1 step: wheel base ×1 to ×1.1",
        "delay 2 steps: wheel base ×0.9, ×1",
        "delay 3 steps: none",
    ]


def test_bad_gains_are_refused() -> None:
    with pytest.raises(ValueError, match=r"gains: expected shape \(2, 3\)"):
        w.margins(REF, [1.0, 2.0])
    with pytest.raises(TypeError, match="did you mean plant_spread"):
        w.margins(REF, K, plant_spred=None)  # type: ignore[call-arg]


def test_tune_writes_prints_and_draws_its_margins(tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    argv = ["tune", "--params", "k11,k23", "--budget", "8", "--samples", "4", "--duration", "8",
            "--delay", "1", "--validation-samples", "8", "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "tuned.json").read_text())
    got = doc["margins"]
    assert got["delay_steps"] == [0, 1, 2, 3, 4] and len(got["wheel_base_scale"]) == 5
    # The held-out scenarios, the tuned gains, the fixed plant's delay on the axis.
    m = w.margins(REF, doc["gains"], plant=w.Plant(delay_steps=1), samples=8, seed=1,
                  robot=w.Robot.small())  # fmt: skip
    assert got["converged_fraction"] == np.asarray(m["converged_fraction"]).tolist()
    assert got["every_scenario_converges"] == margins_lines(m)
    for line in margins_lines(m):
        assert f"  {line}\n" in text
    assert (out / "margins.png").stat().st_size > 10_000
