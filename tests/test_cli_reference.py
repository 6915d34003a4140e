"""``--reference figure-eight|circle|line|PATH.csv|PATH.toml|PATH.json`` and the shape flags
(issue 12)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast.cli import main
from wmr_fast.cli.options import reference_from, robot_from

TOML = """
[reference]
waypoints = [[0, 0, 0], [1.5, 0.8, 0.8], [2.5, 2.0, 1.57]]
v_max = 0.4
a_max = 0.5
centripetal_max = 0.5
use_robot = true
"""


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_shape_flags() -> None:
    c = reference_from({"reference": "circle", "radius": 0.5, "center": "1,2", "speed": 0.25})
    assert c.params[:3] == [("center_x", 1.0), ("center_y", 2.0), ("radius", 0.5)]
    assert np.allclose(c.v, 0.25)
    line = reference_from({"reference": "line", "speed": 0.2, "center": "1, 2"})
    assert line.x[0] == 1.0 and line.y[0] == 2.0 and np.allclose(line.v, 0.2)
    f8 = reference_from({"reference": "figure-eight", "radius": 0.5, "speed": 0.3})
    assert f8.v[0] == pytest.approx(0.3)
    assert dict(f8.params)["amplitude_x"] == 0.5
    # --speed sets the period, and the run is one period of it (the whole path) unless
    # --duration says otherwise; the same for Python's constructors.
    for ref in (f8, c):
        assert ref.period is not None and abs(ref.t[-1] - ref.period) <= ref.ts / 2
    slow = reference_from({"reference": "figure-eight", "speed": 0.15, "duration": 12.0})
    assert slow.period == pytest.approx(65.56, abs=0.01) and abs(slow.t[-1] - 12.0) <= slow.ts / 2
    assert w.Reference.circle(period=40.0).steps == round(40.0 / 0.033)
    assert w.Reference.figure_eight(period=60.0, duration=30.0).steps == round(30.0 / 0.033)


def test_toml_and_csv_references(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "path.toml"
    path.write_text(TOML)
    rc, out, _ = run(capsys, "analyze", "--reference", str(path), "--json")
    assert rc == 0
    r = json.loads(out)
    assert r["reference"]["kind"] == "samples" and r["floquet_multipliers"] is None
    want = w.Reference.from_waypoints(
        [[0, 0, 0], [1.5, 0.8, 0.8], [2.5, 2.0, 1.57]], v_max=0.4, a_max=0.5,
        centripetal_max=0.5, robot=w.Robot.small(),
    )  # fmt: skip
    assert r["reference"]["steps"] == want.steps
    fig = w.Reference.figure_eight(ts=0.02)
    log = tmp_path / "log.csv"
    cols = np.column_stack([fig.t + 1.7e9, fig.x, fig.y])
    np.savetxt(log, cols, delimiter=",", header="t,x,y", comments="", fmt="%.17g")
    rc, out, _ = run(capsys, "simulate", "--reference", str(log), "--pose", "1.1,0.85,1.1")
    assert rc == 0 and "converged=True" in out
    # A csv inside the table, relative to the TOML file.
    (tmp_path / "t2.toml").write_text('[reference]\ncsv = "log.csv"\nsmooth = 0.0\n')
    assert reference_from({"reference": str(tmp_path / "t2.toml")}).steps == fig.steps


def test_a_logs_heading_column_is_used(tmp_path: Path) -> None:
    # A log from rest with 2 mm of position noise: its direction of motion is noise where it is
    # slow, its heading column is not. The command line uses the column where there is one, in
    # --reference log.csv and in a [reference] table's csv (unless the table names another).
    rng = np.random.default_rng(5)
    t = np.arange(0, 10, 0.02)
    u = t / 10
    arc = 1.5 * (3 * u * u - 2 * u**3)  # along a unit circle, from rest to rest
    noisy = np.column_stack([t, np.sin(arc) + rng.normal(0, 0.002, t.size),
                             1 - np.cos(arc) + rng.normal(0, 0.002, t.size),
                             arc + rng.normal(0, 0.002, t.size), arc])  # fmt: skip
    log = tmp_path / "log.csv"
    np.savetxt(log, noisy, delimiter=",", header="t,x,y,theta,yaw", comments="", fmt="%.17g")
    with_heading = w.Reference.from_csv(log, theta="theta")
    without = w.Reference.from_csv(log)
    assert np.abs(with_heading.w).max() < 0.5 < 5 < np.abs(without.w).max()  # true peak 0.225
    (tmp_path / "t.toml").write_text('[reference]\ncsv = "log.csv"\n')
    (tmp_path / "yaw.toml").write_text('[reference]\ncsv = "log.csv"\ntheta = "yaw"\n')
    for spec in (log, tmp_path / "t.toml"):
        got = reference_from({"reference": str(spec)})
        np.testing.assert_array_equal(got.w, with_heading.w)
        assert got.origin is not None and got.origin["columns"]["theta"] == "theta"
    yaw = reference_from({"reference": str(tmp_path / "yaw.toml")})
    assert yaw.origin is not None and yaw.origin["columns"]["theta"] == "yaw"
    # A log without the column: the direction of motion, as before.
    np.savetxt(log, noisy[:, :3], delimiter=",", header="t,x,y", comments="", fmt="%.17g")
    np.testing.assert_array_equal(reference_from({"reference": str(log)}).w, without.w)


def test_a_toml_table_gives_a_logs_units(tmp_path: Path) -> None:
    t = np.arange(0, 6, 0.02)
    x, y = np.sin(0.3 * t), 0.5 * np.sin(0.6 * t)
    si = np.column_stack([t, x, y])
    np.savetxt(tmp_path / "si.csv", si, delimiter=",", header="t,x,y", comments="", fmt="%.17g")
    ms = np.column_stack([t * 1000, x * 100, y * 100])
    np.savetxt(tmp_path / "ms.csv", ms, delimiter=",", header="t,x,y", comments="", fmt="%.17g")
    (tmp_path / "ms.toml").write_text(
        '[reference]\ncsv = "ms.csv"\ntime_unit = "ms"\nlength_unit = "cm"\n'
    )
    got = reference_from({"reference": str(tmp_path / "ms.toml")})
    want = w.Reference.from_csv(tmp_path / "si.csv")
    assert got.ts == pytest.approx(0.02) and got.origin is not None
    assert got.origin["time_unit"] == "ms" and got.origin["length_unit"] == "cm"
    np.testing.assert_allclose(got.x, want.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.w, want.w, rtol=0, atol=1e-9)
    # A quaternion's columns instead of a heading (ROS odometry); a 'theta' column is then not
    # taken by default.
    yaw = np.arctan2(np.gradient(y, t), np.gradient(x, t))
    q = np.column_stack([t, x, y, np.sin(yaw / 2), np.cos(yaw / 2), 0 * t, yaw])
    np.savetxt(tmp_path / "q.csv", q, delimiter=",", header="t,x,y,qz,qw,theta,yaw",
               comments="", fmt="%.17g")  # fmt: skip
    (tmp_path / "q.toml").write_text('[reference]\ncsv = "q.csv"\nquaternion = ["qz", "qw"]\n')
    got = reference_from({"reference": str(tmp_path / "q.toml")})
    want = w.Reference.from_csv(tmp_path / "q.csv", theta="yaw")
    np.testing.assert_allclose(got.w, want.w, rtol=0, atol=1e-9)
    (tmp_path / "bad.toml").write_text('[reference]\ncsv = "ms.csv"\ntime_unit = "msec"\n')
    with pytest.raises(ValueError, match=r"time_unit: .*got 'msec' \(did you mean ms\?\)"):
        reference_from({"reference": str(tmp_path / "bad.toml")})


def test_sweep_on_a_waypoint_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "cfg.toml"
    cfg.write_text('k11 = "1:10:2"\nk23 = "1:10:2"\nsamples = 4\n' + TOML)
    rc, out, err = run(capsys, "sweep", "--config", str(cfg), "--out", str(tmp_path / "o"),
                       "--no-progress")  # fmt: skip
    assert rc == 0, err
    assert (tmp_path / "o" / "map.nc").exists()
    # Provenance: the map and the summary say which waypoints and limits made the reference.
    from wmr_fast.maps import MapData

    ref = json.loads(MapData.from_netcdf(tmp_path / "o" / "map.nc").attrs["reference"])
    assert ref["kind"] == "samples"
    o = ref["origin"]
    assert o["from"] == "waypoints" and o["waypoints"][1] == [1.5, 0.8, 0.8]
    assert (o["v_max"], o["a_max"], o["centripetal_max"]) == (0.4, 0.5, 0.5)
    assert o["robot"]["wheel_speed_max"] == w.Robot.small().wheel_speed_max
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["inputs"]["reference"]["origin"]["from"] == "waypoints"


def test_continuous_curvature_from_toml(tmp_path: Path) -> None:
    path = tmp_path / "path.toml"
    path.write_text(TOML + "continuous_curvature = true\n")
    got = reference_from({"reference": str(path)})
    want = w.Reference.from_waypoints(
        [[0, 0, 0], [1.5, 0.8, 0.8], [2.5, 2.0, 1.57]], v_max=0.4, a_max=0.5,
        centripetal_max=0.5, robot=w.Robot.small(), continuous_curvature=True,
    )  # fmt: skip
    assert got == want and got.origin is not None and got.origin["continuous_curvature"] is True
    # The default is WPILib's path, another one.
    (tmp_path / "wpilib.toml").write_text(TOML)
    assert got != reference_from({"reference": str(tmp_path / "wpilib.toml")})


def test_analyze_sees_the_reference_sweep_and_simulate_see(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A TOML path with use_robot = true is shaped by the robot flags in analyze too (before,
    analyze took no robot flags and timed the path for the small robot), and --ts reaches it."""
    path = tmp_path / "path.toml"
    path.write_text(TOML)
    flags = ["--wheel-base", "0.43", "--wheel-speed-max", "0.3", "--a-max", "0.2"]
    rc, out, err = run(capsys, "analyze", "--reference", str(path), *flags, "--json")
    assert rc == 0, err
    robot = robot_from({"wheel_base": 0.43, "wheel_speed_max": 0.3, "a_max": 0.2})
    want = w.Reference.from_waypoints(
        [[0, 0, 0], [1.5, 0.8, 0.8], [2.5, 2.0, 1.57]], v_max=0.4, a_max=0.5,
        centripetal_max=0.5, robot=robot,
    )  # fmt: skip
    small = reference_from({"reference": str(path)})
    assert json.loads(out)["reference"]["steps"] == want.steps != small.steps
    # The sampled bound k11 Ts = 2 at the --ts given (the figure-eight, the other gains' defaults).
    base = ["analyze", "--ts", "0.02", "--json"]
    radius = [json.loads(run(capsys, *base, "--k11", k)[1])["sampled_spectral_radius"]
              for k in ("99", "101")]  # fmt: skip
    assert radius[0] < 1 < radius[1], radius
    rc, out, err = run(capsys, "analyze", "--gains", "[[1.5, 0, 0], [0, 4, 6]]", "--json")
    assert rc == 0 and json.loads(out)["gains"] == [[1.5, 0, 0], [0, 4, 6]], err
    # The same from a --config file (a sweep's or simulate's keys), the flags winning.
    cfg = tmp_path / "cfg.toml"
    cfg.write_text('gains = [[1.5, 0, 0], [0, 4, 6]]\ndelay = 1\nts = 0.02\nlaw = "nonlinear"\n')
    rc, out, err = run(capsys, "analyze", "--config", str(cfg), "--json", "--delay", "2")
    r = json.loads(out)
    assert rc == 0 and r["gains"] == [[1.5, 0, 0], [0, 4, 6]] and r["delay_steps"] == 2, err
    assert r["law"] == "nonlinear" and r["reference"]["ts"] == 0.02
    cfg.write_text("delay = 1.5\n")
    rc, _, err = run(capsys, "analyze", "--config", str(cfg))
    assert rc == 2 and "delay: expected a whole number" in err
    cfg.write_text("json = true\n")
    rc, _, err = run(capsys, "analyze", "--config", str(cfg))
    assert rc == 2 and "unknown key(s) json" in err
    # A [robot] table around top-level options, and a misspelt key of the [reference] table.
    cfg.write_text("samples = 8\n[robot]\nwheel_base = 0.16\nv_max = 0.22\n")
    rc, _, err = run(capsys, "sweep", "--config", str(cfg))
    assert rc == 2 and "robot (a [robot] table: the options are top-level keys" in err, err
    assert "v_max = ... above every table" in err, err
    cfg.write_text("[reference]\nwaypoints = [[0, 0], [1, 1]]\nvmax = 1\na_max = 1\n")
    rc, _, err = run(capsys, "analyze", "--reference", str(cfg))
    assert rc == 2 and "unknown key(s) vmax (did you mean v_max?)" in err, err


def test_origin_of_csv_and_pickled_references(tmp_path: Path) -> None:
    import pickle

    fig = w.Reference.figure_eight(ts=0.02)
    log = tmp_path / "log.csv"
    cols = np.column_stack([fig.t, fig.x, fig.y])
    np.savetxt(log, cols, delimiter=",", header="t,x,y", comments="", fmt="%.17g")
    r = w.Reference.from_csv(log, smooth=0.1)
    o = r.origin
    assert o is not None and o["from"] == "csv" and o["path"] == str(log.resolve())
    assert o["columns"] == {"t": "t", "x": "x", "y": "y", "theta": None} and o["smooth"] == 0.1
    assert o["rows"] == len(fig)
    back = pickle.loads(pickle.dumps(r))
    assert back == r and back.origin == o
    assert fig.origin is None
    assert w.Reference.from_arrays(r.t, r.x, r.y, r.theta, r.v, r.w).origin is None
    m = w.run_sweep(r, [1.0, 2.0], [1.0, 2.0], samples=2)
    assert json.loads(m.attrs["reference"])["origin"] == o


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--reference", "spiral"], "reference: expected one of"),
        (["--reference", "nope.toml"], "cannot read"),
        (["--reference", "nope.csv"], "No such file"),
        (["--reference", "line", "--radius", "1"], "radius"),
        (["--reference", "circle", "--speed", "-1"], "speed"),
        (["--reference", "circle", "--center", "1"], "center"),
        (["--reference", "{tmp}/bad.toml"], "unknown key"),
        (["--reference", "{tmp}/nov.toml"], "v_max"),
        (["--reference", "{tmp}/rep.toml"], "waypoints"),
        (["--reference", "{tmp}/empty.csv"], "empty"),
        (["--reference", "{tmp}/quoted.toml"], "use_robot must be true or false, got 'false'"),
        (["--reference", "{tmp}/cc.toml"], "continuous_curvature"),
    ],
)
def test_errors_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], match: str
) -> None:
    (tmp_path / "bad.toml").write_text("[reference]\nwaypoints = [[0, 0], [1, 0]]\nvmax = 1\n")
    (tmp_path / "nov.toml").write_text("[reference]\nwaypoints = [[0, 0], [1, 0]]\na_max = 1\n")
    (tmp_path / "rep.toml").write_text(
        "[reference]\nwaypoints = [[0, 0], [0, 0]]\nv_max = 1\na_max = 1\n"
    )
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "quoted.toml").write_text(TOML.replace("use_robot = true", 'use_robot = "false"'))
    (tmp_path / "cc.toml").write_text(TOML + 'continuous_curvature = "yes"\n')
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    rc, _, err = run(capsys, "analyze", *argv)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("wmr-fast: error: ")
    assert match in err, err


def test_shape_flags_are_refused_on_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "path.toml"
    path.write_text(TOML)
    for flag in (["--duration", "3"], ["--speed", "1"], ["--center", "0,0"]):
        rc, _, err = run(capsys, "simulate", "--reference", str(path), *flag)
        assert rc == 2 and flag[0][2:] in err and "built-in shapes" in err


def test_analyze_a_path_with_stops(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A waypoint path stops at both ends (v_r = w_r = 0): the loop is uncontrollable there, and
    the verdicts say so without a NaN."""
    path = tmp_path / "path.toml"
    path.write_text(TOML)
    rc, text, _ = run(capsys, "analyze", "--reference", str(path))
    assert rc == 0 and "nan" not in text.lower() and "not periodic" in text
    rc, out, _ = run(capsys, "analyze", "--reference", str(path), "--json")
    r = json.loads(out)
    assert "nan" not in out.lower()
    n = r["samples"]
    # Rank 2 of 3 at the stops only; elsewhere the loop is controllable.
    assert r["controllability_rank"] == {"min": 2, "max": 3}
    # Frozen poles: marginal (real part 0) at the two stops, stable at every moving sample.
    assert r["frozen"]["stable_samples"] == n - 2 and r["frozen"]["worst_real"] == 0.0
    assert 0.0 <= r["sampled_spectral_radius"] < 1.0
    assert r["floquet_multipliers"] is None
    assert np.isfinite(r["paper_rule"]["max_bound"])
