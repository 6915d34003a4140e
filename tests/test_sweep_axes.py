"""Maps over any two gains (``axes=``, ``--axis``) and the effort weight of the best cell's score:
each cell of a (k22, k23) map is a simulate run to the bit, the positional (k11, k23) form is
unchanged, the names follow into the Dataset, map.nc, the picture, summary.json and the report,
and bad input gets a clear error."""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wmr_fast as w
from wmr_fast import cli
from wmr_fast.maps import (
    GAIN_NAMES,
    LAW_PARAMETERS,
    PLANT_AXES,
    MapData,
    best_cell,
    best_cell_warnings,
)
from wmr_fast.sweep import run_sweep, sweep

REF = w.Reference.figure_eight(duration=6.0)
K22 = np.array([1.0, 5.0, 30.0])
K23 = np.array([2.0, 12.0])
BASE = [[1.2, 0.0, 0.0], [0.0, 5.0, 0.0]]
ROBOT = w.Robot.small()


def _map(**kw: Any) -> Any:
    args: dict[str, Any] = dict(samples=12, seed=3, base_gains=BASE, robot=ROBOT)
    args.update(kw)
    return sweep(REF, **args)


def _same_data(a: Any, b: Any) -> None:
    assert list(a.data_vars) == list(b.data_vars)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_a_k22_k23_map_is_simulate_runs_to_the_bit() -> None:
    ds = _map(axes={"k22": K22, "k23": K23})
    assert ds["converged_fraction"].dims == ("k22", "k23")
    assert ds["k22"].attrs["units"] == "1/(m s)" and ds["k23"].attrs["units"] == "1/s"
    assert "k11" not in ds.coords
    assert ds.attrs["title"].endswith("over (k22, k23)")
    poses = ds["initial_pose"].values
    for k22 in K22:
        for k23 in K23:
            gains = np.array(BASE)
            gains[1, 1], gains[1, 2] = k22, k23
            r = w.simulate(REF, gains, poses, robot=ROBOT)
            cell = ds.sel(k22=k22, k23=k23)
            assert float(cell["converged_fraction"]) == r.converged.mean()
            assert float(cell["saturated_fraction_mean"]) == r.saturated_fraction.mean()
            assert float(cell["ise_median"]) == np.median(r.ise)
            assert float(cell["ise_p95"]) == np.quantile(r.ise, 0.95)
            lin = w.analysis.linear_map(REF, gains.reshape(1, 2, 3))
            assert float(cell["sampled_spectral_radius"]) == lin["sampled_spectral_radius"][0]


def test_the_order_of_the_axes_is_the_order_of_the_dims() -> None:
    a = _map(axes={"k22": K22, "k23": K23})
    b = _map(axes={"k23": K23, "k22": K22})
    assert b["converged_fraction"].dims == ("k23", "k22")
    for name in ("converged_fraction", "ise_p95", "sampled_spectral_radius"):
        np.testing.assert_array_equal(a[name].values, b[name].values.T, err_msg=name)


def test_the_positional_form_is_unchanged_to_the_bit() -> None:
    k11 = np.array([0.5, 2.0, 8.0])
    pos = _map(k11=k11, k23=K23)
    named = _map(axes={"k11": k11, "k23": K23})
    _same_data(pos, named)
    assert pos["converged_fraction"].dims == ("k11", "k23")
    assert pos.attrs["title"] == "wmr_fast Monte-Carlo stability map over (k11, k23)"
    # The classic map keeps its fingerprint (a checkpoint of it stays valid); the axes form of
    # the same grid differs from neither but is written as (k11, k23) too.
    assert pos.attrs["fingerprint"] == named.attrs["fingerprint"]
    assert pos.attrs["effort_weight"] == 0.0
    # The effort weight changes no cell and no fingerprint.
    heavy = _map(k11=k11, k23=K23, effort_weight=3.0)
    _same_data(pos, heavy)
    assert heavy.attrs["fingerprint"] == pos.attrs["fingerprint"]


def test_other_axes_have_their_own_fingerprint(tmp_path: Path) -> None:
    a = _map(axes={"k22": K22, "k23": K23}, checkpoint=str(tmp_path / "c"))
    b = _map(axes={"k12": K22, "k23": K23})
    assert a.attrs["fingerprint"] != b.attrs["fingerprint"]
    with pytest.raises(ValueError, match="checkpoint"):
        _map(axes={"k12": K22, "k23": K23}, checkpoint=str(tmp_path / "c"))


def test_map_nc_round_trip_keeps_the_axes(tmp_path: Path) -> None:
    m = run_sweep(REF, axes={"k22": K22, "k23": K23}, samples=6, base_gains=BASE, robot=ROBOT)
    assert m.names == ("k22", "k23")
    m.to_netcdf(tmp_path / "m.nc")
    back = MapData.from_netcdf(tmp_path / "m.nc")
    assert back.names == ("k22", "k23")
    np.testing.assert_array_equal(back.x, K22)
    np.testing.assert_array_equal(back.y, K23)
    for name, a in m.cells.items():
        np.testing.assert_array_equal(back.cells[name], a, err_msg=name)
    assert best_cell(back) == best_cell(m)


def test_the_effort_weight_moves_the_best_cell_off_a_saturated_one() -> None:
    # Pose noise makes the large gains chatter at the limits: with weight 0 the pick spends two
    # thirds of its steps saturated; a small weight trades a little ISE for half the saturation.
    noise = w.Noise(pose_std=(0.01, 0.01, 0.03))
    ref = w.Reference.figure_eight(duration=8.0)
    axes = {"k22": [5.0, 20.0, 60.0], "k23": [4.0, 12.0, 40.0]}
    args: dict[str, Any] = dict(samples=16, seed=1, base_gains=BASE, robot=ROBOT, noise=noise)
    plain = sweep(ref, axes=axes, **args)
    weighted = sweep(ref, axes=axes, effort_weight=0.1, **args)
    _same_data(plain, weighted)
    b0, b1 = best_cell(plain), best_cell(weighted)
    assert b0["converged_fraction"] == b1["converged_fraction"] == 1.0
    assert b0["saturated_fraction_mean"] > 0.6 and b1["saturated_fraction_mean"] < 0.35
    assert (b0["k22"], b0["k23"]) != (b1["k22"], b1["k23"])
    assert b1["ise_p95"] > b0["ise_p95"]  # the price: a somewhat larger worst-case ISE
    assert b0["score"] == b0["ise_p95"]
    assert b1["score"] == b1["ise_p95"] + 0.1 * b1["saturated_fraction_mean"]
    # The weight is the map's: best_cell uses it unless told otherwise.
    assert best_cell(plain, effort_weight=0.1) == b1
    assert best_cell(weighted, effort_weight=0.0) == b0
    # Convergence stays first: no weight picks a cell that converged less.
    assert best_cell(plain, effort_weight=1e6)["converged_fraction"] == 1.0


def test_edge_and_convergence_warnings_follow_the_axes() -> None:
    ds = _map(axes={"k22": K22, "k23": K23}, init_spread=(1.5, 1.5, 3.0))
    b = best_cell(ds)
    text = " ".join(best_cell_warnings(ds, b))
    assert b["converged_fraction"] < 1.0
    assert "no cell converged in every scenario" in text
    edge = [n for n in ("k22", "k23") if b[n] in (ds[n].values[0], ds[n].values[-1])]
    assert edge, "the test needs a best cell on the edge"
    for n in edge:
        assert f"({n} = " in text and f"--axis {n}=" in text
    assert "--k11" not in text


def test_the_picture_follows_the_axes() -> None:
    from wmr_fast.plot import map_figure

    fig = map_figure(_map(axes={"k22": K22, "k23": K23}))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "k22 [1/(m s)]" and ax.get_ylabel() == "k23 [1/s]"
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert not any("k11·Ts" in t for t in labels)  # no k11 axis: no k11 line
    assert any(t.startswith("best cell: k22 = ") for t in labels)
    # k11 on the second axis: the k11 Ts bound is a horizontal line there.
    fig = map_figure(_map(axes={"k23": K23, "k11": [20.0, 59.0, 62.0, 80.0]}))
    assert any("k11·Ts" in t.get_text() for t in fig.legends[0].get_texts())
    ax = fig.axes[0]
    assert ax.get_ylabel() == "k11 [1/s]"
    flat = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    assert flat and all(np.ptp(ln.get_ydata()) == 0 for ln in flat)


@pytest.mark.parametrize(
    ("axes", "match"),
    [
        ({"k32": K22, "k23": K23}, r"unknown name 'k32' \(did you mean k23\?\).*k11, k12"),
        (
            {"zeta": K22, "k23": K23},
            r"'zeta' is a parameter of the 'scheduled' and 'ramsete' law.*not of 'linear'.*"
            r"available are k11, k12, k13",
        ),
        ({"q1": K22, "k23": K23}, r"'q1' is a parameter of the 'ltv' and 'lqr' law"),
        ([("k22", K22), ("k22", K23)], "'k22' given twice"),
        ({"k22": K22}, "expected two axes, got 1"),
        ({"k22": K22, "k23": K23, "k11": K23}, "expected two axes, got 3"),
        ({"k22": [], "k23": K23}, r"axes\['k22'\]: the grid is empty"),
        ({"k22": [5.0, 1.0], "k23": K23}, r"axes\['k22'\]: must be strictly increasing"),
        ({"k22": K22, "k23": [1.0, np.nan]}, r"axes\['k23'\]: must be finite, got nan"),
        ({"k22": K22, "k23": [np.inf]}, r"axes\['k23'\]: must be finite, got inf"),
        ({1: K22, "k23": K23}, "a name must be a str"),
        ("k22", "expected a dict"),
    ],
)
def test_bad_axes_raise(axes: Any, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        sweep(REF, axes=axes, samples=2)


def test_axes_and_the_positional_grids_do_not_mix() -> None:
    with pytest.raises(TypeError, match="not both"):
        sweep(REF, K22, K23, axes={"k22": K22, "k23": K23}, samples=2)
    with pytest.raises(TypeError, match="k11, k23: give both grids"):
        sweep(REF, K22, samples=2)


@pytest.mark.parametrize("weight", [-1.0, np.nan, np.inf, "1", True, None])
def test_bad_effort_weights_raise(weight: Any) -> None:
    with pytest.raises((ValueError, TypeError), match="effort_weight"):
        sweep(REF, K22, K23, samples=2, effort_weight=weight)


NAMES = st.sampled_from([*GAIN_NAMES, *LAW_PARAMETERS, *PLANT_AXES, "k32", "K22", "", "b2"])
VALUES = st.lists(
    st.one_of(st.floats(-1e3, 1e3), st.sampled_from([np.nan, np.inf, -np.inf])), max_size=3
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(NAMES, VALUES), max_size=3), st.floats(allow_nan=True))
def test_fuzz_axes(pairs: list[tuple[str, list[float]]], weight: float) -> None:
    ref = w.Reference.line(duration=0.2)
    try:
        m = run_sweep(ref, axes=pairs, samples=1, effort_weight=weight, threads=1)
    except (ValueError, TypeError) as exc:
        text = str(exc)
        assert text.startswith(("axes", "effort_weight", "delay_steps")), text
        assert "\n" not in text
        return
    names = tuple(p[0] for p in pairs)
    assert m.names == names and set(names) <= {*GAIN_NAMES, *PLANT_AXES}
    assert m.cells["converged_fraction"].shape == (len(pairs[0][1]), len(pairs[1][1]))
    assert m.attrs["effort_weight"] == weight


# --- the command line ---------------------------------------------------------------------------

SMALL = ["--samples", "6", "--duration", "6", "--threads", "1"]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_axis_round_trip_summary_and_report(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from wmr_fast.report import build_report

    out = tmp_path / "o"
    rc, text, err = _run(
        capsys, "sweep", "--out", str(out), "--axis", "k22=1:30:3", "--axis", "k23=2:12:2:lin",
        "--base-gains", "1.2,0,0,0,5,0", "--effort-weight", "0.25", *SMALL,
    )  # fmt: skip
    assert rc == 0, err
    assert "cells over (k22, k23)" in text and "best gains: k22=" in text
    m = MapData.from_netcdf(out / "map.nc")
    assert m.names == ("k22", "k23")
    np.testing.assert_allclose(m.x, np.geomspace(1, 30, 3))
    np.testing.assert_array_equal(m.y, [2.0, 12.0])
    # The same map from Python, to the bit.
    want = run_sweep(
        cli.options.reference_from({"duration": 6.0}), axes={"k22": m.x, "k23": m.y}, samples=6,
        base_gains=BASE, robot=ROBOT, threads=1, effort_weight=0.25,
    )  # fmt: skip
    for name, a in want.cells.items():
        np.testing.assert_array_equal(m.cells[name], a, err_msg=name)
    s = json.loads((out / "summary.json").read_text())
    b = s["best"]
    assert s["axes"] == ["k22", "k23"] and s["effort_weight"] == 0.25
    assert "ise_p95 + 0.25 * saturated_fraction_mean" in s["score"]
    assert s["grid"] == {"k22": m.x.tolist(), "k23": [2.0, 12.0]}
    assert b["gains"] == [[1.2, 0.0, 0.0], [0.0, b["k22"], b["k23"]]]
    assert b["score"] == pytest.approx(b["ise_p95"] + 0.25 * b["saturated_fraction_mean"])
    assert {k: b[k] for k in ("k22", "k23")} == {
        k: v for k, v in best_cell(want).items() if k in ("k22", "k23")
    }
    assert "k11" not in b
    page = build_report(out)
    assert "over k22 ∈" in page and "k22 [1/(m s)]" in page and "effort weight 0.25" in page
    # The CLI snippet carries the swept k22 (and every other gain).
    gains = f"[[1.2, 0.0, 0.0], [0.0, {float(b['k22'])!r}, {float(b['k23'])!r}]]"
    assert f'--gains "{gains}"' in html.unescape(page)


def test_cli_axis_from_toml(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text('axis = ["k12=0:1:3:lin", "k23=1:10:2"]\neffort_weight = 1\n')
    out = tmp_path / "o"
    rc, _, err = _run(capsys, "sweep", "--config", str(cfg), "--out", str(out), *SMALL)
    assert rc == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["axes"] == ["k12", "k23"] and s["grid"]["k12"] == [0.0, 0.5, 1.0]
    assert s["effort_weight"] == 1.0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--axis", "k22=1:2:2", "--axis", "k23=1:2:2", "--k11", "1:2:2"], "not both"),
        (["--axis", "k22=1:2:2", "--k23", "1:2:2"], "not both"),
        (["--axis", "k22=1:2:2"], "give two --axis"),
        (["--axis", "k22=1:2:2", "--axis", "k22=3:4:2"], "'k22' given twice"),
        (["--axis", "k32=1:2:2", "--axis", "k23=1:2:2"], "did you mean k23"),
        (["--axis", "zeta=0.5:0.9:2", "--axis", "k23=1:2:2"], "'zeta' is a parameter of"),
        (["--axis", "k22=5:1:3", "--axis", "k23=1:2:2"], "axis k22: need finite START < STOP"),
        (["--axis", "k22=nan:1:3", "--axis", "k23=1:2:2"], "axis k22"),
        (["--axis", "k22=1:2:0", "--axis", "k23=1:2:2"], "COUNT must be >= 1"),
        (["--axis", "k22", "--axis", "k23=1:2:2"], "NAME=START:STOP:COUNT"),
        (["--effort-weight", "-1"], "effort_weight: must be finite and >= 0"),
        (["--effort-weight", "nan"], "effort_weight"),
        (["--effort-weight", "x"], "effort-weight"),
    ],
)
def test_cli_bad_axes(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], match: str
) -> None:
    rc, _, err = _run(capsys, "sweep", "--out", str(tmp_path / "o"), *SMALL, *argv)
    assert rc == 2, err
    assert err.startswith("wmr-fast: error:") and err.count("\n") == 1, err
    assert match in err, err


def test_cli_toml_axis_and_k11_do_not_mix(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text('axis = ["k22=1:2:2", "k23=1:2:2"]\nk11 = "1:2:2"\n')
    rc, _, err = _run(capsys, "sweep", "--config", str(cfg), "--out", str(tmp_path / "o"))
    assert rc == 2 and "not both" in err and err.count("\n") == 1, err


def test_cli_summary_says_plainly_when_nothing_converges_with_any_axes(tmp_path: Path) -> None:
    # In a fresh interpreter: the --axis path imports neither xarray nor pyplot (nor pandas).
    import subprocess
    import sys

    out = tmp_path / "o"
    code = (
        "import sys; from wmr_fast import cli; "
        f"rc = cli.main(['sweep', '--out', {str(out)!r}, '--axis', 'k22=1:30:3', '--axis', "
        "'k23=1:10:2', '--samples', '4', '--duration', '2', '--threads', '1', "
        "'--effort-weight', '0.5']); "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('xarray', 'pandas') "
        "or m == 'matplotlib.pyplot']; "
        "print('IMPORTED', bad); sys.exit(rc)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "IMPORTED []" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    warnings = s["warnings"]
    # 2 s of the figure-eight: no scenario can converge (1 s window, large initial errors).
    assert s["best"]["converged_fraction"] == 0.0
    assert any("no scenario converged in any cell" in t for t in warnings)
    assert any("grid's edge (k23 = 10" in t and "--axis k23=" in t for t in warnings)
    assert "least bad gains (none converged): k22=" in r.stdout
    for t in warnings:
        assert f"warning: {t}\n" in r.stdout
