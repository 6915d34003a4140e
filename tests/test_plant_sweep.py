"""Plants in maps (SPEC §9): fixed or drawn per scenario from ``(seed, sample)``, the same in every
cell, stored in map.nc beside ``initial_pose``, so that any cell re-runs to the bit with
``simulate``; the checkpoint, Dask, the CLI and TOML carry them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import wmr_fast as w
from wmr_fast import _core, cli
from wmr_fast.maps import MapData

REF = w.Reference.figure_eight(duration=6.0)
K11 = np.array([0.5, 2.0, 8.0])
K23 = np.array([1.0, 5.0])
BASE = [[0.0, 0.0, 0.0], [0.0, 5.0, 0.0]]
SPREAD = w.PlantSpread(delay_steps=(0, 3), wheel_base_scale=(0.95, 1.05), wheel_scale=(0.97, 1.03))


def plant_map(**kw: object) -> MapData:
    args: dict[str, object] = dict(samples=12, seed=3, base_gains=BASE, robot=w.Robot.small())
    args.update(kw)
    return w.run_sweep(REF, K11, K23, **args)  # type: ignore[arg-type]


def assert_same_map(a: MapData, b: MapData) -> None:
    for name, x in a.cells.items():
        np.testing.assert_array_equal(x, b.cells[name], err_msg=name)
    if a.plant is None:
        assert b.plant is None
    else:
        assert b.plant is not None
        np.testing.assert_array_equal(a.plant, b.plant)


def test_plant_scenarios_are_drawn_per_sample_and_in_range() -> None:
    t = SPREAD.draw(seed=3, samples=400)
    assert t.shape == (400, 4) and t.dtype == np.float64
    d = t[:, 0]
    assert set(np.unique(d)) == {0.0, 1.0, 2.0, 3.0}  # lo..=hi inclusive
    assert np.all((t[:, 1] >= 0.95) & (t[:, 1] <= 1.05))
    assert np.all((t[:, 2:] >= 0.97) & (t[:, 2:] <= 1.03))
    assert not np.array_equal(t[:, 2], t[:, 3])  # each wheel independently
    # Counter-based: sample s is the same whatever the count, and the seed changes it.
    np.testing.assert_array_equal(SPREAD.draw(seed=3, samples=7), t[:7])
    assert not np.array_equal(SPREAD.draw(seed=4, samples=7), t[:7])
    # Independent of the initial-pose draws: the map's poses do not move with a spread.
    a = plant_map()
    b = plant_map(plant_spread=SPREAD)
    np.testing.assert_array_equal(a.initial_pose, b.initial_pose)


@pytest.mark.parametrize(
    "kind",
    ["spread", "fixed", "per_scenario"],
)
def test_every_cell_re_runs_to_the_bit_with_simulate(kind: str, tmp_path: Path) -> None:
    plants = {
        "spread": {"plant_spread": SPREAD},
        "fixed": {"plant": w.Plant(delay_steps=1, wheel_base_scale=1.05, wheel_scale=(1.02, 0.99))},
        "per_scenario": {
            "plant": w.Plant(np.arange(12) % 3, wheel_base_scale=np.linspace(0.9, 1.1, 12))
        },
    }
    noise = w.Noise(lag_tau=0.04)
    m = plant_map(noise=noise, **plants[kind])
    m.to_netcdf(tmp_path / "map.nc")
    ds = xr.open_dataset(tmp_path / "map.nc")
    assert ds["delay_steps"].dims == ("sample",) and ds["delay_steps"].dtype == np.int64
    assert ds["wheel_base_scale"].dims == ("sample",)
    assert ds["wheel_scale"].dims == ("sample", "wheel")
    assert list(ds["wheel"].values) == ["right", "left"]
    # What a user does: the scenarios and their robots from map.nc, into simulate.
    plant = w.Plant(
        delay_steps=ds["delay_steps"].values,
        wheel_base_scale=ds["wheel_base_scale"].values,
        wheel_scale=ds["wheel_scale"].values,
    )
    poses = ds["initial_pose"].values
    for k11 in K11:
        for k23 in K23:
            gains = np.array(BASE)
            gains[0, 0], gains[1, 2] = k11, k23
            r = w.simulate(REF, gains, poses, robot=w.Robot.small(), plant=plant, noise=noise)
            cell = ds.sel(k11=k11, k23=k23)
            assert float(cell["converged_fraction"]) == r.converged.mean()
            assert float(cell["saturated_fraction_mean"]) == r.saturated_fraction.mean()
            assert float(cell["ise_median"]) == np.median(r.ise)
            assert float(cell["ise_p95"]) == np.quantile(r.ise, 0.95)
            fe = np.hypot(r.final_error[:, 0], r.final_error[:, 1])
            assert float(cell["final_error_median"]) == np.median(fe)
            # The linear panel: the largest delay of the scenarios (the worst case).
            d = int(ds["delay_steps"].values.max())
            lin = w.linear_map(REF, gains.reshape(1, 2, 3), delay_steps=d)
            assert float(cell["sampled_spectral_radius"]) == lin["sampled_spectral_radius"][0]
    assert json.loads(ds.attrs["linear_delay_steps"]) == int(ds["delay_steps"].values.max())
    # MapData reads the plant back without xarray.
    back = MapData.from_netcdf(tmp_path / "map.nc")
    assert back.plant is not None
    np.testing.assert_array_equal(back.plant, m.plant)
    ds.close()


def test_the_plant_changes_the_map_and_an_ideal_one_does_not() -> None:
    ideal = plant_map()
    assert ideal.plant is None and "delay_steps" not in ideal
    same = plant_map(plant=w.Plant())
    for name, x in ideal.cells.items():
        np.testing.assert_array_equal(x, same.cells[name], err_msg=name)
    delayed = plant_map(plant_spread=SPREAD)
    assert not np.array_equal(delayed.cells["ise_median"], ideal.cells["ise_median"])
    assert not np.array_equal(
        delayed.cells["sampled_spectral_radius"], ideal.cells["sampled_spectral_radius"]
    )
    assert "worst case" in delayed.attrs["linear_delay_comment"]
    plant = json.loads(delayed.attrs["plant"])
    assert plant == {"kind": "spread", "delay_steps": [0, 3], "wheel_base_scale": [0.95, 1.05],
                     "wheel_scale": [0.97, 1.03]}  # fmt: skip
    from wmr_fast.plot import map_subtitle

    sub = map_subtitle(delayed.attrs)
    assert "delay 0–3 steps" in sub and "wheel base ×0.95–1.05" in sub
    assert (
        "linear panel with 3 steps of delay (the largest of the scenarios': the worst case)" in sub
    )


def test_bit_identical_across_threads_tiles_and_dask() -> None:
    a = plant_map(plant_spread=SPREAD, threads=1, tile_cells=1)
    assert_same_map(a, plant_map(plant_spread=SPREAD, threads=2, tile_cells=4))
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        got = plant_map(plant_spread=SPREAD, executor=client, tile_cells=2)
        # A map over the robot: each tile's cells carry their robot to the workers.
        axes = {"k11": [1.0, 4.0], "delay_steps": [0, 2, 3]}
        over = w.run_sweep(REF, axes=axes, samples=6, tile_cells=2, executor=client)
    assert_same_map(a, got)
    here = w.run_sweep(REF, axes=axes, samples=6, tile_cells=5, threads=1)
    for name, cells in here.cells.items():
        np.testing.assert_array_equal(over.cells[name], cells, err_msg=name)


def test_checkpoint_fingerprint_includes_the_plant(tmp_path: Path) -> None:
    c = str(tmp_path / "c")
    plant_map(plant_spread=SPREAD, checkpoint=c, tile_cells=2)
    again = plant_map(plant_spread=SPREAD, checkpoint=c, tile_cells=2)
    assert json.loads(again.attrs["timings"])["tiles_run"] == 0
    for other in (
        {"plant_spread": w.PlantSpread(delay_steps=(0, 2))},
        {"plant": w.Plant(delay_steps=1)},
        {},
    ):
        with pytest.raises(ValueError, match="checkpoint"):
            plant_map(checkpoint=c, tile_cells=2, **other)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"plant": w.Plant(), "plant_spread": SPREAD}, "plant_spread"),
        ({"plant_spread": w.Plant()}, "plant_spread"),
        ({"plant": SPREAD}, "plant"),
        ({"plant": "delay"}, "plant"),
        ({"plant": w.Plant(delay_steps=[0, 1, 2])}, "plant"),  # 3 values, 12 scenarios
        ({"plant": w.Plant(delay_steps=REF.steps)}, "delay_steps"),
        ({"plant_spread": w.PlantSpread(delay_steps=(0, REF.steps))}, "delay_steps"),
    ],
)
def test_bad_plants_in_a_sweep(kw: dict[str, object], match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        plant_map(**kw)


# --- CLI and TOML --------------------------------------------------------------------------------


def test_cli_plant_options_parse() -> None:
    assert cli.options.plant_from({}) == (None, None)
    p, s = cli.options.plant_from({"delay": "2"})
    assert s is None and p == w.Plant(delay_steps=2)
    p, s = cli.options.plant_from(
        {"delay": 1, "wheel_base_scale": 1.05, "wheel_scale": "1.02,0.98"}
    )
    assert s is None and p == w.Plant(1, 1.05, (1.02, 0.98))
    p, s = cli.options.plant_from({"wheel_scale": [1.02, 0.98]})  # TOML list
    assert p == w.Plant(wheel_scale=(1.02, 0.98))
    p, s = cli.options.plant_from({"delay": "0:3", "wheel_base_scale": "0.95:1.05"})
    assert p is None
    assert s == w.PlantSpread(delay_steps=(0, 3), wheel_base_scale=(0.95, 1.05))
    p, s = cli.options.plant_from({"delay": "1", "wheel_scale": "0.97:1.03"})
    assert s == w.PlantSpread(delay_steps=(1, 1), wheel_scale=(0.97, 1.03))


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (["--delay", "-1"], "delay_steps"),
        (["--delay", "1.5"], "delay"),
        (["--delay", "3:1"], "reversed"),
        (["--delay", "1:2:3"], "delay"),
        (["--delay", "x"], "delay"),
        (["--delay", "100000"], "delay_steps"),
        (["--wheel-base-scale", "0"], "wheel_base_scale"),
        (["--wheel-base-scale", "nan"], "wheel_base_scale"),
        (["--wheel-base-scale", "1.1:0.9"], "reversed"),
        (["--wheel-scale", "abc"], "wheel-scale"),
        (["--wheel-scale", "1,2,3"], "wheel-scale"),
        (["--wheel-scale", "-1"], "wheel_scale"),
        (["--wheel-scale", "1.02,0.98", "--delay", "0:2"], "wheel-scale"),
    ],
)
@pytest.mark.parametrize("command", ["simulate", "sweep"])
def test_cli_bad_plant_options_are_one_line_exit_2(
    command: str, args: list[str], word: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    extra = ["--k11", "1:2:2", "--k23", "1:2:2", "--samples", "2", "--out", str(tmp_path)]
    rc = cli.main([command, "--duration", "2", *args, *(extra if command == "sweep" else [])])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("wmr-fast: error:"), err
    assert word in err, err


def test_cli_config_keys_and_did_you_mean(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("dealy = 1\n")
    for command in ("simulate", "sweep"):
        assert cli.main([command, "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
        assert "did you mean delay?" in capsys.readouterr().err
    cfg.write_text('wheel_base_scale = "0.95:1.05"\ndelay = 1\nk11 = "1:2:2"\nk23 = "1:2:2"\n'
                   'samples = 4\nduration = 2.0\nprogress = false\n')  # fmt: skip
    out = tmp_path / "o"
    assert cli.main(["sweep", "--config", str(cfg), "--out", str(out)]) == 0
    m = MapData.from_netcdf(out / "map.nc")
    assert m.plant is not None
    assert np.all(m.plant[:, 0] == 1) and np.all(np.abs(m.plant[:, 1] - 1) <= 0.05)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["plant"]["kind"] == "spread"
    assert summary["inputs"]["linear_delay_steps"] == 1
    # The report re-runs the worst scenarios with their robots, and its snippets carry them.
    assert cli.main(["report", str(out)]) == 0
    import html

    page = html.unescape((out / "report.html").read_text())
    scale = re.search(r"plant = w\.Plant\(delay_steps=1, wheel_base_scale=([^,]+),", page)
    assert scale is not None and abs(float(scale.group(1)) - 1) <= 0.05
    # The command line runs the same scenario's robot, not a new draw from the spread.
    assert f"--delay 1 --wheel-base-scale {scale.group(1)} --out run" in page
    i = page.index("import wmr_fast as w")
    ns: dict[str, object] = {}
    exec(page[i : page.index("</pre>", i)].replace("math.inf", "float('inf')"), ns)
    capsys.readouterr()


def test_cli_simulate_draws_a_range_per_rollout_as_a_sweep_does(
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ["simulate", "--duration", "3", "--delay", "0:3", "--wheel-scale", "0.97:1.03",
            "--pose", "1.1,0.8,0", "--pose", "1.0,0.9,0.1", "--seed", "5"]  # fmt: skip
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    want = w.PlantSpread(delay_steps=(0, 3), wheel_scale=(0.97, 1.03)).draw(5, 2)
    for b, row in enumerate(want):
        d = int(row[0])
        assert f"plant      rollout {b}: delay {d} step{'' if d == 1 else 's'}," in out
    # The same numbers as a direct simulate with the drawn plant.
    ref = w.Reference.figure_eight(duration=3.0)
    r = w.simulate(
        ref, [[2, 0, 0], [0, 5, 5]], [[1.1, 0.8, 0], [1.0, 0.9, 0.1]], robot=w.Robot.small(),
        plant=w.Plant.from_table(want), seed=5,
    )  # fmt: skip
    assert f"rollout 1: ise={r.ise[1]:.6g}" in out
    assert cli.main(["simulate", "--duration", "3", "--delay", "2"]) == 0
    assert "every rollout: delay 2 steps," in capsys.readouterr().out


def test_core_plant_table_is_checked_by_the_core_too() -> None:
    """The core's own checks name the argument (the Python layer checks first)."""
    k = np.array([[2.0, 0, 0, 0, 5, 5]])
    p = np.array([[1.1, 0.8, 0.0]])
    for table, name in (
        (np.array([[1.5, 1, 1, 1]]), "delay_steps"),
        (np.array([[-1.0, 1, 1, 1]]), "delay_steps"),
        (np.array([[float(REF.steps), 1, 1, 1]]), "delay_steps"),
        (np.array([[0.0, 0.0, 1, 1]]), "wheel_base_scale"),
        (np.array([[0.0, 1, np.nan, 1]]), "wheel_scale"),
    ):
        with pytest.raises(ValueError, match=name):
            _core.simulate(REF, k, p, plant=table)


def test_the_picture_draws_the_delayed_bound_and_says_worst_case() -> None:
    from matplotlib.lines import Line2D
    from matplotlib.text import Text

    from wmr_fast.plot import map_figure

    k11 = np.geomspace(5.0, 80.0, 6)
    m = w.run_sweep(REF, k11, K23, samples=12, seed=3, base_gains=BASE, plant_spread=SPREAD)
    assert m.plant is not None and m.plant[:, 0].max() == 3 and m.plant[:, 0].min() < 3
    fig = map_figure(m)
    text = " ".join(t.get_text() for t in fig.findobj(Text))
    bound = 2 * np.sin(np.pi / 14)  # d = 3, the largest delay of the scenarios
    assert f"k11·Ts = {bound:.3g} (sampled-loop bound of the e1 channel, 3 steps of delay)" in text
    assert "the worst case)" in text
    xs = {
        round(float(line.get_xdata()[0]), 6)
        for line in fig.findobj(Line2D)
        if line.get_linestyle() == ":" and len(line.get_xdata()) == 2
    }
    assert round(bound / REF.ts, 6) in xs
