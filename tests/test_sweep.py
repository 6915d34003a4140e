"""Maps: each cell is a simulate run of the map's own scenarios, and a map is the same to the bit
whatever the threads, tiles, executor or interruptions."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

import wmr_fast as w
from wmr_fast import _core
from wmr_fast.maps import ROLLOUT_VARS
from wmr_fast.sweep import run_sweep, sweep

REF = w.Reference.figure_eight(duration=6.0)
K11 = np.array([0.5, 2.0, 8.0])
K23 = np.array([1.0, 5.0])
BASE = [[0.0, 0.0, 0.0], [0.0, 5.0, 0.0]]


def small_map(**kw: object) -> xr.Dataset:
    args: dict[str, object] = dict(samples=12, seed=3, base_gains=BASE, robot=w.Robot.small())
    args.update(kw)
    return sweep(REF, K11, K23, **args)  # type: ignore[arg-type]


def assert_same_map(a: xr.Dataset, b: xr.Dataset) -> None:
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def _quantiles(a: np.ndarray, qs: tuple[float, ...]) -> np.ndarray:
    """NumPy's default quantiles of each row, with the map's rule for inf (maps.STATISTICS):
    where NumPy's interpolation gives NaN from inf - inf, the map keeps inf, or the lower
    element when its weight is exactly 0."""
    with np.errstate(invalid="ignore"):
        got = np.quantile(a, qs, axis=1)
    s = np.sort(a, axis=1)
    n = a.shape[1]
    for i, q in enumerate(qs):
        h = (n - 1) * q
        lo = min(int(np.floor(h)), n - 1)
        fallback = s[:, lo] if h == lo else np.full(a.shape[0], np.inf)
        fix = np.isnan(got[i]) & ~np.isnan(a).any(axis=1)
        got[i] = np.where(fix, fallback, got[i])
    return got


def _medians(a: np.ndarray) -> np.ndarray:
    return np.median(a, axis=1)  # exactly NumPy's: its mean of inf and a number is inf


def reduce_tile(out: dict[str, Any], cells: int, samples: int) -> dict[str, np.ndarray]:
    """The per-cell statistics in plain NumPy from a grid tile's rollouts (cell-major): the
    oracle of ``_core.grid_stats``."""
    div = out["diverged"].reshape(cells, samples)
    conv = out["converged"].reshape(cells, samples)
    fe = out["final_error"].reshape(cells, samples, 3)
    pos = np.where(div, np.inf, np.hypot(fe[..., 0], fe[..., 1]))
    head = np.where(div, np.inf, np.abs(fe[..., 2]))
    ise = out["ise"].reshape(cells, samples)
    settle = out["settling_time"].reshape(cells, samples)
    return {
        "converged_fraction": conv.mean(axis=1),
        "diverged_fraction": div.mean(axis=1),
        "ise_median": _medians(ise),
        "ise_p95": _quantiles(ise, (0.95,))[0],
        "final_error_median": _medians(pos),
        "final_error_p95": _quantiles(pos, (0.95,))[0],
        "final_heading_error_median": _medians(head),
        "settling_time_median": _medians(settle),
        "settling_time_p95": _quantiles(settle, (0.95,))[0],
        "saturated_fraction_mean": out["saturated_fraction"].reshape(cells, samples).mean(axis=1),
    }


@pytest.mark.parametrize("threads", [1, 2])
def test_grid_stats_agree_with_numpy_reductions_of_the_rollouts(threads: int) -> None:
    # S = 128 as the default map; gains reach past k11 Ts = 2 (diverged scenarios, inf order
    # statistics) and k23 = 0 (cells that never settle).
    ref = w.Reference.figure_eight(duration=8.0)
    gains = np.zeros((6, 6))
    gains[:, 0] = [0.3, 2.0, 9.0, 40.0, 70.0, 200.0]
    gains[:, 4] = 5.0
    gains[:, 5] = [0.0, 3.0, 10.0, 30.0, 0.5, 80.0]
    poses = _core.initial_poses(ref, (0.3, 0.3, 1.0), 11, 128)
    opts = dict(robot=None, law="linear", threads=threads)
    out = _core.simulate(ref, gains, poses, grid=True, **opts)
    assert out["diverged"].any() and not out["diverged"].all()
    want = reduce_tile(out, 6, 128)
    got = _core.grid_stats(ref, gains, poses, **opts)
    assert set(got) == set(want) == set(ROLLOUT_VARS)
    for name in want:  # to the bit: Rust sorts and sums as NumPy does
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)


def test_every_cell_is_a_simulate_run_of_its_scenarios() -> None:
    ds = small_map()
    poses = ds["initial_pose"].values
    assert poses.shape == (12, 3)
    for k11 in K11:
        for k23 in K23:
            gains = np.array(BASE)
            gains[0, 0], gains[1, 2] = k11, k23
            r = w.simulate(REF, gains, poses, robot=w.Robot.small())
            cell = ds.sel(k11=k11, k23=k23)
            assert float(cell["converged_fraction"]) == r.converged.mean()
            assert float(cell["diverged_fraction"]) == r.diverged.mean()
            assert float(cell["saturated_fraction_mean"]) == r.saturated_fraction.mean()
            # What a user checks a cell with: np.median and np.quantile of simulate's output.
            assert float(cell["ise_median"]) == np.median(r.ise)
            assert float(cell["ise_p95"]) == np.quantile(r.ise, 0.95)
            fe = np.hypot(r.final_error[:, 0], r.final_error[:, 1])
            assert float(cell["final_error_median"]) == np.median(fe)
            lin = w.analysis.linear_map(REF, gains.reshape(1, 2, 3))
            assert float(cell["sampled_spectral_radius"]) == lin["sampled_spectral_radius"][0]


def test_a_cell_is_np_median_of_a_simulate_run_even_with_diverged_scenarios() -> None:
    # k11 Ts > 2 without limits: some of the scenarios diverge (ISE inf), some do not.
    ref = w.Reference.figure_eight(duration=4.0)
    ds = sweep(
        ref, [5.0, 70.0], [5.0], samples=16, seed=1, base_gains=BASE, init_spread=(0.5, 0.5, 1.5)
    )
    assert "numpy.median" in ds["ise_median"].attrs["statistic"]
    assert "inf" in ds.attrs["statistics"]
    for k11 in (5.0, 70.0):
        gains = np.array(BASE)
        gains[0, 0], gains[1, 2] = k11, 5.0
        r = w.simulate(ref, gains, ds["initial_pose"].values)
        cell = ds.sel(k11=k11, k23=5.0)
        assert float(cell["ise_median"]) == np.median(r.ise)
        want = _quantiles(r.ise.reshape(1, -1), (0.95,))[0, 0]
        assert float(cell["ise_p95"]) == want
        if not np.isinf(r.ise).any():
            assert float(cell["ise_p95"]) == np.quantile(r.ise, 0.95)
    r = w.simulate(ref, [[70.0, 0, 0], [0, 5.0, 5.0]], ds["initial_pose"].values)
    assert np.isinf(r.ise).any(), "the test needs a cell with diverged scenarios"


def test_scenarios_lie_in_the_spread_and_depend_on_the_seed() -> None:
    a = small_map()["initial_pose"].values
    b = small_map(seed=4)["initial_pose"].values
    assert not np.array_equal(a, b)
    e = np.array([w.simulate(REF, np.zeros((2, 3)), p, record=True).poses[0, 0] for p in a])
    np.testing.assert_array_equal(e, a)


def test_bit_identical_across_threads_and_tiles() -> None:
    ref = small_map(threads=1, tile_cells=1)
    assert_same_map(ref, small_map(threads=2, tile_cells=4))
    assert_same_map(ref, small_map(threads=None, tile_cells=6))


def test_noise_is_common_across_cells_and_reproducible() -> None:
    noise = w.Noise(pose_std=(0.002, 0.002, 0.01), slip_std=0.05, lag_tau=0.05)
    a = small_map(noise=noise, tile_cells=1, threads=1)
    assert_same_map(a, small_map(noise=noise, tile_cells=5, threads=2))
    assert not np.array_equal(a["ise_median"].values, small_map()["ise_median"].values)


def test_dask_local_cluster_gives_the_same_map() -> None:
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        got = small_map(executor=client, tile_cells=2)
    assert_same_map(small_map(), got)


def test_checkpoint_resume_skips_finished_tiles(tmp_path: Path) -> None:
    full = small_map(checkpoint=str(tmp_path / "c"), tile_cells=2)
    files = sorted((tmp_path / "c").glob("tile-*.npz"))
    assert len(files) == 3
    # A resumed run reads the tiles instead of running them.
    again = small_map(checkpoint=str(tmp_path / "c"), tile_cells=2)
    assert json.loads(again.attrs["timings"])["tiles_run"] == 0
    assert_same_map(full, again)
    # A different sweep refuses the folder rather than mixing tiles.
    with pytest.raises(ValueError, match="checkpoint"):
        small_map(checkpoint=str(tmp_path / "c"), tile_cells=2, seed=99)


def _default_sigint() -> None:
    # A shell's background job (`cmd &`) starts with SIGINT ignored, and a child inherits that:
    # give the CLI the default, which Python turns into KeyboardInterrupt.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _run_cli(out: Path, *extra: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "wmr_fast", "sweep", "--out", str(out), "--k11", "0.5:80:6",
         "--k23", "1:20:4", "--log", "--samples", "48", "--tile-cells", "1", "--threads", "1",
         "--duration", "10", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=_default_sigint,
        # Where a run hangs, SIGABRT (_wait) prints every thread's stack on stderr.
        env={**os.environ, "PYTHONFAULTHANDLER": "1"},
    )  # fmt: skip


def _wait(p: subprocess.Popen[bytes], timeout: float) -> int:
    """``p``'s exit status; if it is still running after ``timeout`` s, a failure that shows
    what its threads were doing (faulthandler's dump on SIGABRT) and what it wrote."""
    try:
        return p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGABRT)
        _, err = p.communicate(timeout=30)
        raise AssertionError(
            f"still running after {timeout} s; its stderr:\n{err.decode()}"
        ) from None


def test_kill_9_then_resume_gives_the_same_map(tmp_path: Path) -> None:
    clean = _run_cli(tmp_path / "clean")
    assert clean.wait(timeout=120) == 0, clean.stderr.read()  # type: ignore[union-attr]
    want = xr.load_dataset(tmp_path / "clean" / "map.nc")
    out = tmp_path / "killed"
    rng = np.random.default_rng(1)
    for _ in range(3):
        p = _run_cli(out, "--resume")
        time.sleep(float(rng.uniform(0.8, 2.0)))
        p.send_signal(signal.SIGKILL)
        p.wait()
        # Never a partial file under a final name: every tile there loads.
        for f in (out / "checkpoint").glob("tile-*.npz"):
            np.load(f)
        assert not (out / "map.nc").exists() or xr.load_dataset(out / "map.nc").equals(want)
    done = _run_cli(out, "--resume")
    stdout, stderr = done.communicate(timeout=120)
    assert done.returncode == 0, stderr
    got = xr.load_dataset(out / "map.nc")
    assert_same_map(want, got)
    # The speed is that of the tiles it ran, and it says the rest came from the checkpoint.
    first = stdout.decode().splitlines()[0]
    assert first.endswith("(every tile from the checkpoint)") or re.search(
        r"\(\d+ M robot-steps/s; \d+ of 24 tiles from the checkpoint\)$", first
    ), first
    summary = json.loads((out / "summary.json").read_text())["timings"]
    assert summary["robot_steps_run"] < summary["robot_steps"]


def test_ctrl_c_exits_130_and_keeps_finished_tiles(tmp_path: Path) -> None:
    p = _run_cli(tmp_path / "o")
    deadline = time.time() + 60
    while time.time() < deadline and not list((tmp_path / "o" / "checkpoint").glob("tile-*")):
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    assert _wait(p, 60) == 130
    assert list((tmp_path / "o" / "checkpoint").glob("tile-*.npz"))


def test_divergence_starts_at_the_sampled_bound() -> None:
    ts = 0.033
    k11 = np.arange(50.0, 72.0, 1.0)  # cells 1 apart around 2/Ts = 60.6
    ds = sweep(
        w.Reference.figure_eight(),
        k11,
        [5.0],
        samples=16,
        base_gains=[[0, 0, 0], [0, 5.0, 0]],
        robot=None,
    )
    div = ds["diverged_fraction"].values[:, 0]
    first = k11[np.argmax(div > 0.5)]
    assert div.max() == 1.0 and div.min() == 0.0
    assert abs(first - 2 / ts) <= 1.0 + 1e-9, (first, 2 / ts)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(k11=[]), "k11"),
        (dict(k11=[1.0, np.nan]), "k11"),
        (dict(k23=[2.0, 1.0]), "k23"),
        (dict(k23=[[1.0, 2.0]]), "k23"),
        (dict(samples=0), "samples"),
        (dict(samples=2.5), "samples"),
        (dict(base_gains=np.zeros(6)), "base_gains"),
        (dict(init_spread=(0.1, -1.0, 0.0)), "init_spread"),
        (dict(law="scheduled"), "law"),
        (dict(law="pid"), "law"),
        (dict(threads=0), "threads"),
        (dict(executor=object()), "executor"),
        (dict(tile_cells=0), "tile_cells"),
    ],
)
def test_bad_sweeps_raise(kw: dict[str, object], match: str) -> None:
    args: dict[str, object] = dict(k11=K11, k23=K23, samples=4)
    args.update(kw)
    with pytest.raises((ValueError, TypeError), match=match):
        sweep(REF, **args)  # type: ignore[arg-type]


def test_netcdf_written_without_xarray_reads_as_xarray_writes_it(tmp_path: Path) -> None:
    import netCDF4

    m = run_sweep(REF, K11, K23, samples=12, seed=3, base_gains=BASE, robot=w.Robot.small())
    ds = m.to_dataset()
    assert_same_map(ds, small_map())
    m.to_netcdf(tmp_path / "direct.nc")
    ds.to_netcdf(tmp_path / "xarray.nc", engine="netcdf4")
    xr.testing.assert_identical(
        xr.load_dataset(tmp_path / "direct.nc"), xr.load_dataset(tmp_path / "xarray.nc")
    )
    # The files themselves, as a netCDF tool sees them: dims, dtypes, fill values, attributes.
    with netCDF4.Dataset(tmp_path / "direct.nc") as a, netCDF4.Dataset(tmp_path / "xarray.nc") as b:
        assert a.file_format == b.file_format
        assert {k: len(d) for k, d in a.dimensions.items()} == {
            k: len(d) for k, d in b.dimensions.items()
        }
        assert list(a.variables) == list(b.variables)
        for name, va in a.variables.items():
            vb = b.variables[name]
            assert (va.dtype, va.dimensions) == (vb.dtype, vb.dimensions), name
            assert va.ncattrs() == vb.ncattrs(), name
            for k in va.ncattrs():
                np.testing.assert_array_equal(va.getncattr(k), vb.getncattr(k), err_msg=name)
        assert {k: a.getncattr(k) for k in a.ncattrs()} == {k: b.getncattr(k) for k in b.ncattrs()}


def test_cli_default_files_and_bad_input(tmp_path: Path) -> None:
    out = tmp_path / "o"
    cfg = tmp_path / "c.toml"
    cfg.write_text('k11 = "1:10:3"\nk23 = [2.0, 6.0]\nsamples = 8\nduration = 5.0\n')
    r = subprocess.run(
        [sys.executable, "-m", "wmr_fast", "sweep", "--config", str(cfg), "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    for name in ("map.nc", "map.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    # Atomic writes (temporary file, then rename) keep the permissions any other file gets.
    assert (out / "summary.json").stat().st_mode == (out / "map.nc").stat().st_mode
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["samples"] == 8
    t = summary["timings"]
    assert 0 < t["rollouts_s"] < t["tiles_s"] < t["total_s"] and t["analysis_s"] > 0
    assert t["rollouts_s"] + t["analysis_s"] < t["sweep_s"] < t["total_s"]
    assert t["non_rollout_share_of_sweep"] == pytest.approx(1 - t["rollouts_s"] / t["sweep_s"])
    assert t["non_rollout_share_of_total"] == pytest.approx(1 - t["rollouts_s"] / t["total_s"])
    assert "rollouts" in r.stdout and "linear analysis" in r.stdout
    ds = xr.load_dataset(out / "map.nc")
    assert ds.sizes["k11"] == 3 and ds.sizes["k23"] == 2
    assert set(ROLLOUT_VARS) <= set(ds.data_vars)
    bad = [
        ["--k11", "1:2"],
        ["--k11", "5:1:3"],
        ["--samples", "0"],
        ["--samples", "x"],
        ["--config", str(tmp_path / "missing.toml")],
        ["--out", "/proc/forbidden"],
    ]
    cfg_bad = tmp_path / "bad.toml"
    cfg_bad.write_text("sampels = 3\n")
    bad.append(["--config", str(cfg_bad)])
    cfg_broken = tmp_path / "broken.toml"
    cfg_broken.write_text("k11 = [1, 2\n")
    bad.append(["--config", str(cfg_broken)])
    for extra in bad:
        r = subprocess.run(
            [sys.executable, "-m", "wmr_fast", "sweep", "--out", str(out), *extra],
            capture_output=True, text=True,
        )  # fmt: skip
        assert r.returncode == 2, (extra, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, (extra, r.stderr)
        assert r.stderr.startswith("wmr-fast: error:"), r.stderr


def test_simulate_cli_writes_png_and_csv(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "wmr_fast", "simulate", "--out", str(tmp_path), "--pose",
         "1.1,0.8,0", "--pose", "1.0,0.9,0.5"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = np.genfromtxt(tmp_path / "rollout.csv", delimiter=",", names=True)
    assert data.shape == (2 * 910,)
    assert (tmp_path / "rollout.png").stat().st_size > 0
    os.remove(tmp_path / "rollout.png")


def test_cli_scheduler_matches_local(tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    args = ["--k11", "1:20:3", "--k23", "1:20:2", "--samples", "8", "--duration", "4"]
    local = subprocess.run(
        [sys.executable, "-m", "wmr_fast", "sweep", "--out", str(tmp_path / "a"), *args],
        capture_output=True, text=True,
    )  # fmt: skip
    assert local.returncode == 0, local.stderr
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = subprocess.run(
            [sys.executable, "-m", "wmr_fast", "sweep", "--out", str(tmp_path / "b"),
             "--scheduler", cluster.scheduler_address, *args],
            capture_output=True, text=True,
        )  # fmt: skip
    assert remote.returncode == 0, remote.stderr
    assert_same_map(xr.load_dataset(tmp_path / "a" / "map.nc"),
                    xr.load_dataset(tmp_path / "b" / "map.nc"))  # fmt: skip
    bad = subprocess.run(
        [sys.executable, "-m", "wmr_fast", "sweep", "--out", str(tmp_path / "c"),
         "--scheduler", "tcp://127.0.0.1:9", *args],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
