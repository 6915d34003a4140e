"""Recorded paths (issue 12): ``Reference.from_samples`` on real logs and ``Reference.from_csv``.

Logs start anywhere in time (epoch stamps), jitter, carry noise, drive backwards and stop; the
reference must come out smooth and right, or the error must name the bad index or line.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wmr_fast as w

RNG = np.random.default_rng(12)


def fig8_log(ts: float = 0.02, noise: float = 0.002, jitter: float = 0.0, t0: float = 0.0):
    """The book's figure-eight logged at 1/ts Hz: jittered stamps, noisy positions."""
    n = round(30.0 / ts)
    t = np.arange(n + 1) * ts
    if jitter:
        t = t + RNG.uniform(-jitter, jitter, t.size)
        t[0] = 0.0
    om = 2 * math.pi / 30
    x = 1.1 + 0.7 * np.sin(om * t) + RNG.normal(0, noise, t.size)
    y = 0.9 + 0.7 * np.sin(2 * om * t) + RNG.normal(0, noise, t.size)
    return t + t0, x, y


def analytic_w(t: np.ndarray) -> np.ndarray:
    om = 2 * math.pi / 30
    dx, dy = 0.7 * om * np.cos(om * t), 1.4 * om * np.cos(2 * om * t)
    ddx, ddy = -0.7 * om**2 * np.sin(om * t), -2.8 * om**2 * np.sin(2 * om * t)
    return (dx * ddy - dy * ddx) / (dx**2 + dy**2)


def test_noisy_50hz_log_gives_a_small_w_error() -> None:
    """50 Hz, 2 mm noise on x and y, no heading: w_r against the analytic figure-eight.

    Without a heading, w_r comes from second derivatives of the positions, so the window must be
    wide: smooth=0.5 s gives an rms error of about 0.09 rad/s (0.07 away from the ends, where the
    window is one-sided) against 32 rad/s for the unsmoothed gradient rule.
    """
    t, x, y = fig8_log()
    raw = w.Reference.from_samples(t, x, y)  # no smoothing: the plain gradient rule
    r = w.Reference.from_samples(t, x, y, smooth=0.5)
    err = r.w - analytic_w(r.t)
    rms, worst = float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))
    inner = err[25:-25]  # 0.5 s from each end
    raw_rms = float(np.sqrt(np.mean((raw.w - analytic_w(raw.t)) ** 2)))
    print(f"\nw_r error, 50 Hz + 2 mm: rms {rms:.4f}, max {worst:.4f} rad/s; 0.5 s from the ends "
          f"rms {np.sqrt(np.mean(inner**2)):.4f}, max {np.max(np.abs(inner)):.4f} "
          f"(unsmoothed gradient rule: rms {raw_rms:.3f})")  # fmt: skip
    assert rms < 0.15 and np.sqrt(np.mean(inner**2)) < 0.1 and np.max(np.abs(inner)) < 0.5
    assert raw_rms > 100 * rms  # the smoothing is what makes it small
    fig = w.Reference.figure_eight(ts=0.02)
    assert np.max(np.hypot(r.x - fig.x, r.y - fig.y)) < 0.003


def test_epoch_stamps_start_at_zero_and_stay_uniform() -> None:
    t, x, y = fig8_log(noise=0.0, t0=1.7e9)
    r = w.Reference.from_samples(t, x, y)
    # The stamps' mean step is 0.02 only to ~1e-10 s at 1.7e9 s; the step meant is 0.02.
    assert r.t[0] == 0.0 and r.ts == 0.02
    for ts in (0.01, 0.005, 0.033, 0.02):
        for n in (999, 1000, 1234, 1500):
            t = np.arange(n + 1) * ts + 1.7e9
            assert w.Reference.from_samples(t, np.cos(t - 1.7e9), np.sin(t - 1.7e9)).ts == ts
    fig = w.Reference.figure_eight(ts=0.02)
    assert np.max(np.abs(r.w - fig.w)) < 2e-3


def test_jittered_log_is_refused_without_ts_and_resampled_with_it() -> None:
    t, x, y = fig8_log(noise=0.0, jitter=0.004)
    with pytest.raises(w.InputError, match="ts="):
        w.Reference.from_samples(t, x, y)
    r = w.Reference.from_samples(t, x, y, ts=0.02)
    assert r.ts == 0.02 and r.t[0] == 0.0
    fig = w.Reference.figure_eight(ts=0.02)
    n = min(len(r), len(fig))
    assert np.max(np.hypot(r.x[:n] - fig.x[:n], r.y[:n] - fig.y[:n])) < 1e-4
    assert np.max(np.abs(r.w[:n] - fig.w[:n])) < 0.01


def test_milliseconds_warn() -> None:
    t, x, y = fig8_log(ts=0.033, noise=0.0)
    with pytest.warns(UserWarning, match="milliseconds"):
        w.Reference.from_samples(t * 1000, x, y)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w.Reference.from_samples(t, x, y)


@pytest.mark.parametrize(
    ("t", "index", "what"),
    [([0, 0.1, 0.1, 0.2, 0.3], 2, "repeats"), ([0, 0.1, 0.05, 0.2, 0.3], 2, "before"),
     ([0, 0.1, 0.2, 0.3, 0.3], 4, "repeats")],
)  # fmt: skip
def test_bad_timestamps_name_the_first_bad_index(t: list[float], index: int, what: str) -> None:
    with pytest.raises(w.InputError, match=rf"^t: .*index {index} {what}|^t: .*index {index} \("):
        w.Reference.from_samples(t, np.arange(5.0), np.zeros(5))


def test_backward_theta_gives_negative_speed_and_a_cusp_stops() -> None:
    # Forward along +x until t = 1, then back, facing +x throughout: v = 2 - 2t.
    t = np.linspace(0, 2, 101)
    x, y, th = t * (2 - t), np.zeros_like(t), np.zeros_like(t)
    r = w.Reference.from_samples(t, x, y, theta=th)
    assert np.allclose(r.v, 2 - 2 * t, atol=1e-9)
    assert r.direction == -1 and np.all(r.w == 0)
    # Facing -x while driving toward +x: backwards all along.
    t = np.linspace(0, 2, 101)
    r = w.Reference.from_samples(t, 0.3 * t, 0 * t, theta=np.full_like(t, math.pi))
    assert np.allclose(r.v, -0.3)


def write_csv(path: Path, cols: dict[str, np.ndarray], header: str | None = None) -> None:
    names = list(cols)
    rows = np.column_stack([cols[n] for n in names])
    head = header if header is not None else ",".join(names)
    np.savetxt(path, rows, delimiter=",", header=head, comments="", fmt="%.17g")


def test_round_trip_through_a_noisy_csv_log(tmp_path: Path) -> None:
    """A waypoint path, logged at ~50 Hz with jitter, epoch stamps, 2 mm and 2 mrad noise."""
    pts = [[0, 0], [1.0, 0.6], [2.0, 0.0], [3.0, 0.6], [3.5, 1.5]]
    fine = w.Reference.from_waypoints(pts, ts=0.002, v_max=0.8, a_max=0.8)
    n = int(fine.t[-1] / 0.02)
    t = np.arange(n + 1) * 0.02 + RNG.uniform(-0.003, 0.003, n + 1)
    t[0], t[-1] = 0.0, min(t[-1], fine.t[-1])
    x = np.interp(t, fine.t, fine.x) + RNG.normal(0, 0.002, t.size)
    y = np.interp(t, fine.t, fine.y) + RNG.normal(0, 0.002, t.size)
    th = np.interp(t, fine.t, np.unwrap(fine.theta)) + RNG.normal(0, 0.002, t.size)
    log = tmp_path / "odometry.csv"
    write_csv(log, {"stamp": t + 1.7e9, "px": x, "py": y, "yaw": th})
    r = w.Reference.from_csv(log, t="stamp", x="px", y="py", theta="yaw", ts=0.02)
    assert r.t[0] == 0.0 and r.ts == 0.02
    xt, yt = np.interp(r.t, fine.t, fine.x), np.interp(r.t, fine.t, fine.y)
    dpos = float(np.max(np.hypot(r.x - xt, r.y - yt)))
    wt = np.interp(r.t, fine.t, fine.w)
    werr = r.w - wt
    rms, worst = float(np.sqrt(np.mean(werr**2))), float(np.max(np.abs(werr)))
    vt = np.interp(r.t, fine.t, fine.v)
    dv = float(np.max(np.abs(r.v - vt)[15:-15]))  # the one-sided fits at the very ends miss
    # the kink of starting and stopping (up to 0.2 m/s there)
    print(f"\nround trip: positions within {dpos * 1000:.2f} mm, w_r rms {rms:.4f} max "
          f"{worst:.4f} rad/s, v_r max {dv:.4f} m/s 0.3 s from the ends")  # fmt: skip
    assert dpos < 0.005
    assert rms < 0.05 and worst < 0.2
    assert dv < 0.05


@pytest.mark.parametrize("pad", [0, 50])
@pytest.mark.parametrize("smooth", [0.0, 0.2, 0.5])
def test_a_log_without_heading_from_rest_to_rest_holds_its_heading(
    tmp_path: Path, pad: int, smooth: float
) -> None:
    """A waypoint path from rest to rest, logged at 50 Hz with x and y only (as a CSV prints
    them, 9 decimals), with or without 1 s of standing still before and after: at rest the
    heading of the nearest moving sample is held with w_r = 0, and w_r stays near the path's."""
    path = w.Reference.from_waypoints(
        [[0, 0, 0], [1.5, 0.8, 0.8], [2.5, 2.0, 1.57]], ts=0.02, v_max=0.4, a_max=0.5
    )
    x = np.concatenate([np.full(pad, path.x[0]), path.x, np.full(pad, path.x[-1])])
    y = np.concatenate([np.full(pad, path.y[0]), path.y, np.full(pad, path.y[-1])])
    t = np.arange(x.size) * 0.02 + 1.7e9
    log = tmp_path / "log.csv"
    np.savetxt(log, np.c_[t, x, y], delimiter=",", header="t,x,y", comments="", fmt="%.9f")
    r = w.Reference.from_csv(log, smooth=smooth)
    speed = np.abs(r.v)
    moving = np.flatnonzero(speed >= 0.02 * speed.max())
    first, last = moving[0], moving[-1]
    assert first > 0 and last < len(r.t) - 1
    np.testing.assert_array_equal(r.w[:first], 0.0)
    np.testing.assert_array_equal(r.w[last + 1 :], 0.0)
    np.testing.assert_array_equal(r.theta[:first], r.theta[first])
    np.testing.assert_array_equal(r.theta[last + 1 :], r.theta[last])
    peak = float(np.abs(path.w).max())  # 0.83 rad/s
    assert float(np.abs(r.w).max()) < 1.1 * peak
    assert abs(r.theta[0]) < 0.05 and abs(r.theta[-1] - 1.57) < 0.05
    # The robot can track it from rest to rest.
    res = w.simulate(r, [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]], [r.x[0], r.y[0], r.theta[0]])
    assert res.converged[0]


def test_a_log_without_heading_that_ends_at_rest_is_accepted() -> None:
    """Once a ReferenceStopError; a stop between moving samples still is one (test_bad_input)."""
    r = w.Reference.from_samples([0, 1, 2, 3], [0, 1, 1, 1], [0, 0, 0, 0])
    np.testing.assert_array_equal(r.theta, 0.0)
    np.testing.assert_array_equal(r.w, 0.0)
    np.testing.assert_array_equal(r.v, [1.5, 0.5, 0.0, 0.0])


def test_csv_defaults_and_a_jittered_log_resampled_at_its_median_step(tmp_path: Path) -> None:
    t, x, y = fig8_log(noise=0.002, jitter=0.002)
    log = tmp_path / "log.csv"
    write_csv(log, {"t": t, "x": x, "y": y})
    r = w.Reference.from_csv(log)
    assert r.ts == pytest.approx(0.02, rel=0.01)
    fig = w.Reference.figure_eight(ts=r.ts)
    n = min(len(r), len(fig))
    assert np.max(np.hypot(r.x[:n] - fig.x[:n], r.y[:n] - fig.y[:n])) < 0.003


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty"),
        ("t,x,y\n", "no data rows"),
        ("t,x\n0,1\n0.1,2\n0.2,3\n", r"missing column\(s\) 'y'"),
        ("t,x,y\n0,0,0\n0.1,0.1\n0.2,0.2,0\n", "line 3: expected 3 fields, got 2"),
        ("t,x,y\n0,0,0\n0.1,abc,0\n0.2,0.2,0\n", "line 3: column 'x' is not a number"),
        ("t,x,y\n0,0,0\n0.1,nan,0\n0.2,0.2,0\n", "line 3: column 'x' is not finite"),
        ("# a comment\nt,x,y\n0,0,0\n0.1,0.1,0\n0.1,0.2,0\n0.2,0.3,0\n", r"index 2 \(line 5"),
    ],
)
def test_bad_csv_names_the_line(tmp_path: Path, text: str, match: str) -> None:
    log = tmp_path / "bad.csv"
    log.write_text(text)
    with pytest.raises(w.InputError, match=match):
        w.Reference.from_csv(log)


def test_missing_file_is_an_oserror(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        w.Reference.from_csv(tmp_path / "nope.csv")


FUZZ = settings(
    max_examples=int(os.environ.get("WMR_FUZZ_EXAMPLES", "100")),
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@FUZZ
@given(
    t=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=0, max_size=12),
    ts=st.one_of(st.none(), st.floats(-1, 1), st.sampled_from([0.0, 1e-12, math.nan, math.inf])),
    smooth=st.one_of(st.floats(0, 2), st.sampled_from([-1.0, math.nan, math.inf])),
    with_theta=st.booleans(),
)
def test_fuzz_logs(t: list[float], ts: float | None, smooth: float, with_theta: bool) -> None:
    n = len(t)
    x, y = np.cos(np.arange(n)), np.sin(np.arange(n) * 0.7)
    th = np.arange(n) * 0.3 if with_theta else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = w.Reference.from_samples(t, x, y, th, ts=ts, smooth=smooth)
    except (ValueError, TypeError):
        return
    assert r.t[0] == 0.0
    for a in (r.x, r.y, r.theta, r.v, r.w):
        assert np.all(np.isfinite(a))


@FUZZ
@given(text=st.text(alphabet="tx,y0123456789.-e#\n nan", max_size=120))
def test_fuzz_csv_text(tmp_path: Path, text: str) -> None:
    log = tmp_path / "fuzz.csv"
    log.write_text(text)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w.Reference.from_csv(log, smooth=0.0)
    except (ValueError, TypeError):
        pass


def test_a_log_in_ms_mm_and_degrees_is_read_in_its_units(tmp_path: Path) -> None:
    """A log in other units, told by time_unit/length_unit/angle_unit, gives the reference of
    the same log in s, m and rad; an epoch in nanoseconds keeps its 20 ms step."""
    t, x, y = fig8_log(noise=0.0)
    theta = np.unwrap(np.arctan2(np.gradient(y, t), np.gradient(x, t)))
    si, other = tmp_path / "si.csv", tmp_path / "other.csv"
    write_csv(si, {"t": t, "x": x, "y": y, "theta": theta})
    stamps = 1_700_000_000_000_000_000 + np.round(t * 1e9).astype(np.int64)
    other.write_text(
        "stamp,x,y,yaw\n"
        + "".join(
            f"{s},{float(a) * 1000!r},{float(b) * 1000!r},{math.degrees(c)!r}\n"
            for s, a, b, c in zip(stamps, x, y, theta, strict=True)
        )  # fmt: skip
    )
    want = w.Reference.from_csv(si, theta="theta")
    got = w.Reference.from_csv(other, t="stamp", theta="yaw", time_unit="ns", length_unit="mm",
                               angle_unit="deg")  # fmt: skip
    assert got.ts == pytest.approx(0.02, rel=1e-12) and len(got) == len(want)
    for name in ("x", "y", "theta", "v", "w"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=0, atol=1e-9)
    # The origin names the units, so the recipe rebuilds the reference to the bit.
    from wmr_fast.recipe import reference_python

    text = reference_python(got)
    assert text is not None and "time_unit='ns', length_unit='mm', angle_unit='deg'" in text
    # Milliseconds not said: the log's own advice, not from_samples's "t / 1000".
    ms = tmp_path / "ms.csv"
    write_csv(ms, {"t": t * 1000, "x": x, "y": y})
    with pytest.warns(UserWarning, match=r"step is 20 s in time_unit='s'.*time_unit='ms'") as rec:
        w.Reference.from_csv(ms)
    assert not any("t / 1000" in str(r.message) for r in rec)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w.Reference.from_csv(ms, time_unit="ms")


@pytest.mark.parametrize(
    ("kw", "err", "match"),
    [({"time_unit": "msec"}, ValueError, r"time_unit: expected one of s, ms, us, ns, got 'msec' "
                                         r"\(did you mean ms\?\)"),
     ({"angle_unit": "degrees"}, ValueError, r"angle_unit: .*\(did you mean deg\?\)"),
     ({"length_unit": 1e-3}, TypeError, r"length_unit: expected a str")],
)  # fmt: skip
def test_a_unit_not_known_is_refused(tmp_path: Path, kw: dict, err: type, match: str) -> None:
    log = tmp_path / "log.csv"
    log.write_text("t,x,y\n0,0,0\n0.1,0.1,0\n0.2,0.2,0\n0.3,0.3,0\n")
    with pytest.raises(err, match=match):
        w.Reference.from_csv(log, **kw)


def test_a_ros_log_s_orientation_quaternion_gives_the_heading(tmp_path: Path) -> None:
    """ROS odometry's ``orientation.{x,y,z,w}`` (a planar yaw, wrapped, not unit-scaled) gives
    the reference of its heading column."""
    t, x, y = fig8_log(noise=0.0)
    yaw = np.unwrap(np.arctan2(np.gradient(y, t), np.gradient(x, t)))
    scale = 1.0 + 1e-3 * np.sin(t)  # quaternions written with a few digits are not unit
    cols = {"t": t, "x": x, "y": y, "yaw": yaw, "qx": 0 * t, "qy": 0 * t,
            "qz": scale * np.sin(yaw / 2), "qw": scale * np.cos(yaw / 2)}  # fmt: skip
    log = tmp_path / "odom.csv"
    write_csv(log, cols)
    want = w.Reference.from_csv(log, theta="yaw")
    for names in (("qz", "qw"), ("qx", "qy", "qz", "qw")):
        got = w.Reference.from_csv(log, quaternion=names)
        np.testing.assert_allclose(got.w, want.w, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.cos(got.theta - want.theta), 1.0, rtol=0, atol=1e-12)
        assert got.origin is not None and got.origin["quaternion"] == list(names)
        from wmr_fast.recipe import reference_python

        assert reference_python(got) is not None
    with pytest.raises(ValueError, match="give theta='yaw' or quaternion"):
        w.Reference.from_csv(log, theta="yaw", quaternion=("qz", "qw"))
    with pytest.raises(ValueError, match="expected 2 column names"):
        w.Reference.from_csv(log, quaternion=("qz",))
    with pytest.raises(TypeError, match="quaternion: expected the column names"):
        w.Reference.from_csv(log, quaternion="qz")
    with pytest.raises(w.InputError, match=r"missing column\(s\) 'oz'"):
        w.Reference.from_csv(log, quaternion=("oz", "qw"))


def test_a_gap_in_a_log_is_named_with_its_sample_and_line(tmp_path: Path) -> None:
    # 50 Hz with 2 ms of jitter, and one second of dropped messages after t = 8 s: bridged by
    # one cubic fit, which a turn during the gap would not follow. Said, with where.
    t, x, y = fig8_log(jitter=0.002, noise=0.0)
    keep = ~((t > 8.01) & (t < 9.0))
    t, x, y = t[keep], x[keep], y[keep]
    with pytest.warns(
        UserWarning, match=r"no sample for 1.0\d s \(5\d median steps\) after sample"
    ):
        w.Reference.from_samples(t, x, y, ts=0.02, smooth=0.2)
    log = tmp_path / "gap.csv"
    np.savetxt(log, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="")
    with pytest.warns(UserWarning, match=r"after line 402 of .*gap.csv.*\(t = 8.00 s from its"):
        w.Reference.from_csv(log)
    # The same log without the gap, and a window wider than the gap: nothing to say.
    t, x, y = fig8_log(jitter=0.002, noise=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w.Reference.from_samples(t, x, y, ts=0.02, smooth=0.2)
        w.Reference.from_samples(t[keep], x[keep], y[keep], ts=0.02, smooth=1.5)
