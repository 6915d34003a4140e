"""References from waypoints (SPEC §11, issue 12) against robotpy-wpimath's TrajectoryGenerator.

Agreement on the same waypoints and constraints: total time within 1 %, positions within 1 cm and
speeds within 0.02 m/s at the same times. Then bad input, refused with the argument named, and a
hypothesis fuzz of the constructor.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wmr_fast as w
from wmr_fast.feasibility import WARN_TOLERANCE

wpimath = pytest.importorskip("wpimath")
from wpimath.geometry import Pose2d, Rotation2d, Translation2d  # noqa: E402
from wpimath.kinematics import DifferentialDriveKinematics  # noqa: E402
from wpimath.trajectory import TrajectoryConfig, TrajectoryGenerator  # noqa: E402
from wpimath.trajectory.constraint import (  # noqa: E402
    CentripetalAccelerationConstraint,
    DifferentialDriveKinematicsConstraint,
)

TS = 0.01
INF = math.inf


@dataclass
class Case:
    name: str
    waypoints: list[list[float]]
    v_max: float
    a_max: float
    centripetal_max: float = INF
    reversed: bool = False
    robot: Any = None
    wheel_speed_max: float | None = None
    start_speed: float = 0.0
    end_speed: float = 0.0
    kw: dict[str, Any] = field(default_factory=dict)


def _loop(n: int) -> list[list[float]]:
    # Poses on an ellipse, headings along it: many waypoints.
    out = []
    for k in range(n):
        a = 1.5 * math.pi * k / (n - 1)
        x, y = 3.0 * math.sin(a), 2.0 * (1.0 - math.cos(a))
        out.append([x, y, math.atan2(2.0 * math.sin(a), 3.0 * math.cos(a))])
    return out


SMALL = w.Robot(wheel_base=0.16, v_max=0.495, w_max=6.19)  # a_max inf: WPILib has no wheel accel
# A robot with its own wheel limit (and none on v, w, a, which WPILib would not model).
WHEELED = w.Robot(wheel_base=0.3, wheel_speed_max=0.4)
S_POINTS = [[0, 0], [0.5, 0.3], [1.0, 0.0], [1.5, 0.3], [2.0, 0.0]]

CASES = [
    Case("straight", [[0, 0, 0], [4, 0, 0]], 2.0, 1.5),
    Case("s_curve", [[0, 0, 0], [3, 2, 0]], 2.0, 1.5),
    Case("three_poses", [[0, 0, 0], [3, 1, math.radians(45)], [5, 3, math.radians(90)]], 2.0, 1.5,
         centripetal_max=1.0),
    Case("tight_turn_centripetal", [[0, 0, 0], [1, 1, math.pi / 2], [0, 2, math.pi]], 3.0, 2.0,
         centripetal_max=0.5),
    Case("reversed", [[0, 0, 0], [-3, 1, 0]], 2.0, 1.5, reversed=True),
    Case("reversed_cubic", [[0, 0], [-1, 0.5], [-2, 0.0], [-3, 0.6]], 1.5, 1.0, reversed=True),
    Case("wheel_limited_small_robot", [[0, 0], [0.5, 0.3], [1.0, 0.0], [1.5, 0.3], [2.0, 0.0]],
         0.495, 0.5, robot=SMALL, wheel_speed_max=0.495),
    Case("many_waypoints", _loop(9), 1.5, 1.0, centripetal_max=1.5),
    Case("many_points_cubic", [[math.cos(a) * (1 + a), math.sin(a) * (1 + a)]
                               for a in np.linspace(0, 3 * math.pi, 12)], 1.2, 0.8),
    Case("moving_ends", [[0, 0, 0], [4, 1, 0.3]], 2.0, 1.0, start_speed=0.5, end_speed=1.0),
    # robot.wheel_speed_max alone: Robot.small()'s 0.495 m/s wheels (its w_max = 2 v_w/L and v_max
    # never bind before the wheel does; its a_max = 1 on a wheel stays above the path's 0.4).
    Case("robot_wheel_speed_max", S_POINTS, 1.0, 0.4, robot=w.Robot.small()),
    # Both limits given: the smaller wins, whichever side it comes from.
    Case("explicit_wheel_limit_smaller", S_POINTS, 1.0, 0.5, robot=WHEELED, wheel_speed_max=0.3),
    Case("robot_wheel_limit_smaller", [[0, 0, 0], [1, 1, math.pi / 2], [0, 2, math.pi]], 1.0,
         0.5, robot=WHEELED, wheel_speed_max=0.6),
]  # fmt: skip


def wheel_limit(c: Case) -> float:
    """The wheel-speed limit the path must honour: the smaller of the argument and the robot's."""
    lim = INF if c.wheel_speed_max is None else c.wheel_speed_max
    return lim if c.robot is None else min(lim, c.robot.wheel_speed_max)


def wpilib_trajectory(c: Case) -> Any:
    cfg = TrajectoryConfig(c.v_max, c.a_max)
    if math.isfinite(c.centripetal_max):
        cfg.addConstraint(CentripetalAccelerationConstraint(c.centripetal_max))
    if math.isfinite(wheel_limit(c)):
        kin = DifferentialDriveKinematics(c.robot.wheel_base)
        cfg.addConstraint(DifferentialDriveKinematicsConstraint(kin, wheel_limit(c)))
    cfg.setStartVelocity(c.start_speed)
    cfg.setEndVelocity(c.end_speed)
    cfg.setReversed(c.reversed)
    wp = np.asarray(c.waypoints, dtype=float)
    if wp.shape[1] == 3:
        poses = [Pose2d(x, y, Rotation2d(th)) for x, y, th in wp]
        return TrajectoryGenerator.generateTrajectory(poses, cfg)
    flip = math.pi if c.reversed else 0.0
    h0 = math.atan2(*(wp[1] - wp[0])[::-1]) + flip
    h1 = math.atan2(*(wp[-1] - wp[-2])[::-1]) + flip
    start = Pose2d(wp[0][0], wp[0][1], Rotation2d(h0))
    end = Pose2d(wp[-1][0], wp[-1][1], Rotation2d(h1))
    inner = [Translation2d(x, y) for x, y in wp[1:-1]]
    return TrajectoryGenerator.generateTrajectory(start, inner, end, cfg)


def ours(c: Case, ts: float = TS) -> w.Reference:
    return w.Reference.from_waypoints(
        c.waypoints, ts=ts, v_max=c.v_max, a_max=c.a_max, centripetal_max=c.centripetal_max,
        robot=c.robot, wheel_speed_max=c.wheel_speed_max, start_speed=c.start_speed,
        end_speed=c.end_speed, reversed=c.reversed,
    )  # fmt: skip


def differences(ref: w.Reference, traj: Any) -> dict[str, float]:
    total = traj.totalTime()
    t_ours = ref.steps * ref.ts  # the last sample is the first at or past the end
    dpos, dv, dth = 0.0, 0.0, 0.0
    for k, t in enumerate(ref.t):
        s = traj.sample(min(t, total))
        dpos = max(dpos, math.hypot(ref.x[k] - s.pose.X(), ref.y[k] - s.pose.Y()))
        dv = max(dv, abs(ref.v[k] - s.velocity))
        e = ref.theta[k] - s.pose.rotation().radians()
        dth = max(dth, abs(math.atan2(math.sin(e), math.cos(e))))
    return {"time": abs(t_ours - total) / total, "pos": dpos, "v": dv, "theta": dth,
            "total": total}  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_agrees_with_wpimath(case: Case) -> None:
    ref = ours(case)
    d = differences(ref, wpilib_trajectory(case))
    # The sampled duration ends at the first sample at or past the end: within one ts.
    assert d["time"] <= 0.01 + TS / d["total"], d
    assert d["pos"] <= 0.01, d
    assert d["v"] <= 0.02, d
    assert d["theta"] <= 0.02, d
    # Feedforward from the path: w_r = v_r kappa matches the heading's rate, except across the
    # interior knots of quintic paths, where WPILib's curvature pass (kept for agreement) leaves
    # the curvature discontinuous.
    rate = np.diff(np.unwrap(ref.theta)) / ref.ts
    mid = 0.5 * (ref.w[1:] + ref.w[:-1])
    assert np.quantile(np.abs(rate - mid), 0.95) < 0.01
    if case.reversed:
        assert ref.direction == -1 and np.all(ref.v <= 1e-12) and ref.v.min() < -0.5
    if case.robot is not None:
        assert np.all(np.abs(ref.w) <= case.robot.w_max + 1e-9)
        wheel = np.abs(ref.v) + np.abs(ref.w) * case.robot.wheel_base / 2
        # Enforced at the knots; between them the curvature moves on (0.1 % here).
        assert np.all(wheel <= wheel_limit(case) * 1.005)
        # The binding limit is reached: the path is as fast as the wheels allow.
        if math.isfinite(wheel_limit(case)) and case.robot.a_max == INF:
            assert wheel.max() >= wheel_limit(case) * 0.99
    assert ref.v[0] == pytest.approx(-case.start_speed if case.reversed else case.start_speed)
    assert ref.v[-1] == pytest.approx(-case.end_speed if case.reversed else case.end_speed)


def test_worst_differences_summary(capsys: pytest.CaptureFixture[str]) -> None:
    """Prints the worst differences over all cases (run with -s to see the figures)."""
    worst = {"time": 0.0, "pos": 0.0, "v": 0.0, "theta": 0.0}
    for c in CASES:
        d = differences(ours(c), wpilib_trajectory(c))
        for k in worst:
            worst[k] = max(worst[k], d[k])
    with capsys.disabled():
        print(f"\nvs wpimath over {len(CASES)} cases: {worst}")
    assert worst["pos"] <= 0.01 and worst["v"] <= 0.02


def test_from_wpilib_samples_the_trajectory() -> None:
    c = CASES[2]
    traj = wpilib_trajectory(c)
    r = w.Reference.from_wpilib(traj, ts=0.02)
    assert r.ts == pytest.approx(0.02) and r.t[0] == 0.0
    assert r.steps == math.ceil(traj.totalTime() / 0.02 - 1e-9)
    s = traj.sample(1.0)
    k = 50
    assert r.x[k] == pytest.approx(s.pose.X()) and r.v[k] == pytest.approx(s.velocity)
    assert r.w[k] == pytest.approx(s.velocity * s.curvature)
    d = differences(ours(c, 0.02), traj)
    assert d["pos"] <= 0.01
    # A reversed trajectory: v < 0 and w = v kappa with WPILib's signs.
    rr = w.Reference.from_wpilib(wpilib_trajectory(CASES[4]), ts=0.02)
    assert rr.v.min() < -1.0
    mine = ours(CASES[4], 0.02)
    n = min(len(rr), len(mine))
    assert np.max(np.abs(rr.w[:n] - mine.w[:n])) < 0.05


def test_from_wpilib_names_the_missing_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "wpimath.trajectory", None)
    with pytest.raises(ImportError, match="robotpy-wpimath"):
        w.Reference.from_wpilib(object(), ts=0.02)


def test_from_wpilib_bad_arguments() -> None:
    with pytest.raises(TypeError, match="trajectory"):
        w.Reference.from_wpilib([1, 2, 3])
    traj = wpilib_trajectory(CASES[0])
    with pytest.raises(ValueError, match="ts"):
        w.Reference.from_wpilib(traj, ts=0.0)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_a_wpilib_json_samples_as_wpilib_does(case: Case, tmp_path: Any) -> None:
    """A trajectory saved by WPILib's TrajectoryUtil (PathWeaver's *.wpilib.json), read with no
    robotpy, gives what from_wpilib gives on the trajectory robotpy reads back: WPILib's own
    sample (constant acceleration, its Pose2d lerp), to a few ulp."""
    from wpimath.trajectory import TrajectoryUtil

    path = tmp_path / "path.wpilib.json"
    TrajectoryUtil.toPathweaverJson(wpilib_trajectory(case), str(path))
    ts = 0.0137  # not a divisor of the states' times: interpolation everywhere
    want = w.Reference.from_wpilib(TrajectoryUtil.fromPathweaverJson(str(path)), ts=ts)
    got = w.Reference.from_wpilib_json(path, ts=ts)
    assert len(got) == len(want) and got.ts == want.ts == ts  # the step given, not a mean's
    for name in ("x", "y", "theta", "v", "w"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=0, atol=1e-12)
    assert got.origin is not None and got.origin["from"] == "wpilib_json"


def test_a_wpilib_json_from_the_command_line_and_its_recipes(tmp_path: Any) -> None:
    from wpimath.trajectory import TrajectoryUtil

    from wmr_fast.cli.options import reference_from
    from wmr_fast.recipe import reference_cli, reference_python

    path = tmp_path / "auto.wpilib.json"
    TrajectoryUtil.toPathweaverJson(wpilib_trajectory(CASES[2]), str(path))
    ref = reference_from({"reference": str(path), "ts": 0.02})
    assert ref == w.Reference.from_wpilib_json(path, ts=0.02)
    assert eval(reference_python(ref) or "None", {"w": w}) == ref  # noqa: S307
    assert reference_cli(ref, w.Robot.small()) == ([f"--reference {path}", "--ts 0.02"], None)


@pytest.mark.parametrize(
    ("text", "match"),
    [("{", "is not JSON"), ("[]", "holds no trajectory states"), ('{"a": 1}', "no trajectory"),
     ('[{"time": 0}]', "state 0 is not a WPILib trajectory state"),
     ('[{"time": 0, "velocity": 0, "acceleration": 0, "curvature": 0, "pose": {"translation": '
      '{"x": 0, "y": "a"}, "rotation": {"radians": 0}}}]', "state 0 is not"),
     ('[{"time": 1, "velocity": 0, "acceleration": 0, "curvature": 0, "pose": {"translation": '
      '{"x": 0, "y": 0}, "rotation": {"radians": 0}}}, {"time": 0, "velocity": 0, '
      '"acceleration": 0, "curvature": 0, "pose": {"translation": {"x": 1, "y": 0}, '
      '"rotation": {"radians": 0}}}]', "state 1's time comes before")],
)  # fmt: skip
def test_a_file_that_is_not_a_wpilib_trajectory_is_named(
    tmp_path: Any, text: str, match: str
) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(w.InputError, match=match):
        w.Reference.from_wpilib_json(path)
    with pytest.raises(TypeError, match="ts"):
        w.Reference.from_wpilib_json(path, ts="0.02")  # type: ignore[arg-type]


def test_runs_in_the_loop() -> None:
    """A waypoint reference drives simulate and the linear analysis like any other."""
    ref = ours(CASES[2], 0.033)
    r = w.simulate(ref, [[2, 0, 0], [0, 5, 5]], [ref.x[0], ref.y[0] + 0.05, ref.theta[0]])
    assert r.converged[0]
    assert math.isfinite(w.sampled_spectral_radius([[2, 0, 0], [0, 5, 5]], ref))


# ---------------------------------------------------------------------------------------------
# Bad input.

GOOD: dict[str, Any] = {"v_max": 1.0, "a_max": 1.0}
BAD = [
    ("waypoints", [[0, 0, 0]], {}),
    ("waypoints", [], {}),
    ("waypoints", [[0, 0], [0, 0]], {}),  # repeated
    ("waypoints", [[0, 0, 0], [1, 0, 0], [1, 0, 1]], {}),  # repeated position
    ("waypoints", [[0, 0], [math.nan, 1]], {}),
    ("waypoints", [[0, 0], [INF, 1]], {}),
    ("waypoints", [[0, 0, 0, 0], [1, 1, 1, 1]], {}),
    ("waypoints", [0, 1, 2], {}),
    ("waypoints", [[0, 0, 0], [1e-7, 0, math.pi]], {}),  # folds back
    ("waypoints", "abc", {}),
    ("v_max", [[0, 0], [1, 0]], {"v_max": 0.0}),
    ("v_max", [[0, 0], [1, 0]], {"v_max": -1.0}),
    ("v_max", [[0, 0], [1, 0]], {"v_max": INF}),
    ("v_max", [[0, 0], [1, 0]], {"v_max": math.nan}),
    ("a_max", [[0, 0], [1, 0]], {"a_max": 0.0}),
    ("a_max", [[0, 0], [1, 0]], {"a_max": -2.0}),
    ("centripetal_max", [[0, 0], [1, 0]], {"centripetal_max": 0.0}),
    ("ts", [[0, 0], [1, 0]], {"ts": 0.0}),
    ("ts", [[0, 0], [1, 0]], {"ts": -0.01}),
    ("start_speed", [[0, 0], [1, 0]], {"start_speed": 2.0}),
    ("start_speed", [[0, 0], [1, 0]], {"start_speed": -0.1}),
    ("end_speed", [[0, 0], [1, 0]], {"end_speed": 1.5}),
    ("end_speed", [[0, 0], [1, 0]], {"end_speed": 0.99, "a_max": 0.1}),  # unreachable
    ("start_speed", [[0, 0], [1, 0]], {"start_speed": 0.99, "a_max": 0.1}),  # cannot stop
    ("start_speed", [[0, 0], [0.5, 0.3], [1, 0]], {"start_speed": 0.4, "centripetal_max": 0.01}),
    ("wheel_speed_max", [[0, 0], [1, 0]], {"wheel_speed_max": 0.5}),  # needs robot
    ("wheel_speed_max", [[0, 0], [1, 0]], {"wheel_speed_max": 0.0, "robot": w.Robot.small()}),
    # The fuzz's flake: with a robot, a NaN (or inf) v_max became the robot's v_max (Rust's
    # f64::min drops a NaN), and the path was built instead of refused.
    ("v_max", [[0.0, 0.0], [0.0, 1.0]], {"v_max": math.nan, "robot": w.Robot.small()}),
    ("v_max", [[0.0, 0.0], [0.0, 1.0]], {"v_max": INF, "robot": w.Robot.small()}),
    ("a_max", [[0.0, 0.0], [0.0, 1.0]], {"a_max": math.nan, "robot": w.Robot.small()}),
    ("wheel_speed_max", [[0, 0], [1, 0]], {"wheel_speed_max": math.nan, "robot": w.Robot.small()}),
]


@pytest.mark.parametrize(("name", "wp", "kw"), BAD, ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)])
def test_bad_input_is_named(name: str, wp: Any, kw: dict[str, Any]) -> None:
    args = {**GOOD, **kw}
    with pytest.raises((ValueError, TypeError)) as info:
        w.Reference.from_waypoints(wp, **args)
    assert name in str(info.value), str(info.value)
    if isinstance(info.value, ValueError) and name != "waypoints" or "repeats" in str(info.value):
        assert isinstance(info.value, w.InputError)


FUZZ = settings(
    max_examples=int(os.environ.get("WMR_FUZZ_EXAMPLES", "150")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    database=None,
)
edgy = st.one_of(
    st.floats(-20, 20),
    st.sampled_from([0.0, -0.0, 1e-12, -1e-12, 1e6, -1e6, 1e300, math.nan, INF, -INF]),
)
limit = st.one_of(st.floats(0.05, 5.0), st.sampled_from([0.0, -1.0, 1e-9, 1e9, INF, math.nan]))


@FUZZ
@given(
    rows=st.integers(0, 6),
    cols=st.sampled_from([2, 3]),
    data=st.data(),
    v_max=limit,
    a_max=limit,
    ac=limit,
    start=st.one_of(st.floats(0, 2), st.sampled_from([-1.0, math.nan])),
    reversed_=st.booleans(),
    robot=st.sampled_from([None, w.Robot.small()]),
)
def test_fuzz_from_waypoints(
    rows: int, cols: int, data: Any, v_max: float, a_max: float, ac: float, start: float,
    reversed_: bool, robot: Any,
) -> None:  # fmt: skip
    wp = data.draw(st.lists(st.lists(edgy, min_size=cols, max_size=cols), min_size=rows,
                            max_size=rows))  # fmt: skip
    try:
        r = w.Reference.from_waypoints(
            np.asarray(wp, dtype=float).reshape(rows, cols), ts=0.05, v_max=v_max, a_max=a_max,
            centripetal_max=ac, robot=robot, start_speed=start, reversed=reversed_,
        )  # fmt: skip
    except (ValueError, TypeError):
        return
    for a in (r.x, r.y, r.theta, r.v, r.w):
        assert np.all(np.isfinite(a))
    cap = min(v_max, robot.v_max if robot else INF)
    assert np.all(np.abs(r.v) <= cap * (1 + 1e-9))


# ---------------------------------------------------------------------------------------------
# Feasibility of waypoint and log references (issue 12 item 5, issue 11 item 6).

BURGER = w.Robot(wheel_base=0.160, v_max=0.22, w_max=2.84, wheel_speed_max=0.22)
ROBOTS = {
    "small": w.Robot.small(),
    "burger": BURGER,
    "wide": w.Robot(wheel_base=0.3, v_max=1.0, w_max=2.0, a_max=0.5, wheel_speed_max=0.8),
}
# C2 paths: cubics through points, and a single quintic (no interior knot, so no curvature step).
SMOOTH = {
    "s_points": S_POINTS,
    "zigzag": [[0, 0], [0.3, 0.3], [0.6, 0], [0.9, 0.3], [1.2, 0]],
    "one_quintic": [[0, 0, 0], [2, 1, math.pi / 2]],
}
# Poses through interior waypoints, for continuous_curvature=True: an aisle with a U-turn, and
# turns of unequal chords.
POSES = {
    "aisle": [[0, 0, 0], [4, 0, 0], [6, 1.5, math.pi / 2], [4, 3, math.pi], [0, 3, math.pi]],
    "unequal": [[0, 0, 0], [3, 1, math.radians(45)], [5, 3, math.radians(90)]],
    "slalom": [[0, 0, 0.3], [1, 0.5, -0.2], [2.5, 0, 0.4], [3, 0.8, 1.2]],
}


def _ratios(f: w.Feasibility) -> dict[str, float]:
    return {k: getattr(f, k).ratio for k in ("speed", "turn_rate", "wheel_speed",
                                             "wheel_acceleration")}  # fmt: skip


@pytest.mark.parametrize("robot", ROBOTS, ids=list(ROBOTS))
@pytest.mark.parametrize("path", SMOOTH, ids=list(SMOOTH))
@pytest.mark.parametrize("reversed_", [False, True])
def test_a_path_made_for_a_robot_is_feasible_for_it(robot: str, path: str, reversed_: bool) -> None:
    r = ROBOTS[robot]
    ref = w.Reference.from_waypoints(SMOOTH[path], ts=0.02, v_max=2.0, a_max=3.0, robot=r,
                                     reversed=reversed_)  # fmt: skip
    ratios = _ratios(ref.feasibility(r))
    # Speed and the wheel acceleration (|a|(1 + |k|L/2) + v^2 |dk/ds| L/2) hold everywhere.
    assert ratios["speed"] <= 1 + 1e-6 and ratios["wheel_acceleration"] <= 1 + 1e-6, ratios
    # Turn rate and wheel speed hold at the knots; between them the documented overshoot.
    assert max(ratios.values()) <= 1 + WARN_TOLERANCE / 4, ratios
    # The path uses the robot: some limit is reached (within the overshoot).
    assert max(ratios.values()) >= 0.99, ratios
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.FeasibilityWarning)
        w.simulate(ref, [[2, 0, 0], [0, 5, 5]], [ref.x[0], ref.y[0], ref.theta[0]], robot=r)


def test_an_interior_pose_steps_the_curvature() -> None:
    """Documented: across an interior waypoint of (M, 3) poses the curvature steps (WPILib's
    curvature pass), so the sampled wheel acceleration there grows as 1/Ts; the other limits
    keep the between-knot overshoot only."""
    wp = [[0, 0, 0], [3, 1, math.radians(45)], [5, 3, math.radians(90)]]
    r = ROBOTS["wide"]
    worst = {}
    for ts in (0.01, 0.1):
        ref = w.Reference.from_waypoints(wp, ts=ts, v_max=2.0, a_max=3.0, robot=r, reversed=True)
        f = ref.feasibility(r)
        worst[ts] = f.wheel_acceleration.ratio
        for k in ("speed", "turn_rate", "wheel_speed"):
            assert getattr(f, k).ratio <= 1 + WARN_TOLERANCE, (k, f)
    assert worst[0.01] > worst[0.1]
    # Where it peaks: next to the interior waypoint (3, 1).
    ref = w.Reference.from_waypoints(wp, ts=0.01, v_max=2.0, a_max=3.0, robot=r, reversed=True)
    k = int(np.argmin(np.abs(ref.t - ref.feasibility(r).wheel_acceleration.time)))
    assert math.hypot(ref.x[k] - 3, ref.y[k] - 1) < 0.05


def _continuous_quintics(wp: list[list[float]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The continuous-curvature construction in plain NumPy, from its description (the
    ``continuous_curvature`` docs): quintic Hermite segments, tangents 1.2 x the chord, zero
    second derivatives at the ends, and at each interior waypoint ``m_s^2 g`` on both sides with
    ``g = alpha D_a / m_a^2 + beta D_b / m_b^2`` from the cubics' second derivatives ``D``."""
    p = np.asarray(wp, dtype=float)
    chord = np.hypot(*np.diff(p[:, :2], axis=0).T)
    unit = np.stack([np.cos(p[:, 2]), np.sin(p[:, 2])], axis=1)
    t0, t1 = 1.2 * chord[:, None] * unit[:-1], 1.2 * chord[:, None] * unit[1:]
    # The cubic Hermite's second derivatives at u = 0 and u = 1.
    d = p[1:, :2] - p[:-1, :2]
    dd0, dd1 = 6 * d - 4 * t0 - 2 * t1, -6 * d + 2 * t0 + 4 * t1
    acc0, acc1 = np.zeros_like(t0), np.zeros_like(t0)
    for j in range(1, len(p) - 1):
        a, b = j - 1, j
        alpha, beta = chord[b] / (chord[a] + chord[b]), chord[a] / (chord[a] + chord[b])
        ma2, mb2 = (1.2 * chord[a]) ** 2, (1.2 * chord[b]) ** 2
        g = alpha * dd1[a] / ma2 + beta * dd0[b] / mb2
        acc1[a], acc0[b] = ma2 * g, mb2 * g
    segs = []
    for i in range(len(p) - 1):
        # Power-form coefficients c0..c5 of the quintic Hermite with these ends.
        p0, p1 = p[i, :2], p[i + 1, :2]
        v0, v1, a0, a1 = t0[i], t1[i], acc0[i], acc1[i]
        c = np.array([p0, v0, 0.5 * a0,
                      10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1,
                      15 * (p0 - p1) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1,
                      6 * (p1 - p0) - 3 * (v0 + v1) - 0.5 * a0 + 0.5 * a1])  # fmt: skip
        segs.append((c[:, 0], c[:, 1]))
    return segs


def _curvature(seg: tuple[np.ndarray, np.ndarray], u: np.ndarray) -> np.ndarray:
    cx, cy = (np.polynomial.Polynomial(c) for c in seg)
    dx, dy, ddx, ddy = cx.deriv()(u), cy.deriv()(u), cx.deriv(2)(u), cy.deriv(2)(u)
    return np.asarray((dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3)


def _curvature_rate(seg: tuple[np.ndarray, np.ndarray], u: float, h: float = 1e-6) -> float:
    # dk/ds = (dk/du) / |p'|, by a central difference inside [0, 1].
    u = min(max(u, h), 1 - h)
    cx, cy = (np.polynomial.Polynomial(c) for c in seg)
    speed = float(np.hypot(cx.deriv()(u), cy.deriv()(u)))
    dk = _curvature(seg, np.array(u + h)) - _curvature(seg, np.array(u - h))
    return float(dk) / (2 * h) / speed


@pytest.mark.parametrize("path", POSES, ids=list(POSES))
def test_continuous_curvature_joins_the_curvature_at_each_pose(path: str) -> None:
    wp = POSES[path]
    segs = _continuous_quintics(wp)
    steps = []
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        ka, kb = _curvature(a, np.array(1.0)), _curvature(b, np.array(0.0))
        assert abs(ka - kb) < 1e-12 * max(1.0, abs(ka)), (ka, kb)
        steps.append(float(ka))
    r = w.Robot(wheel_base=0.43, v_max=2.0, w_max=4.0, a_max=2.0, wheel_speed_max=2.0)
    kw: dict[str, Any] = dict(ts=0.01, v_max=1.5, a_max=1.0, centripetal_max=0.8, robot=r)
    smooth = w.Reference.from_waypoints(wp, continuous_curvature=True, **kw)
    wpilib = w.Reference.from_waypoints(wp, **kw)
    # The path is NumPy's: at each interior pose the reference's curvature w_r / v_r at the
    # nearest sample is the knot's, within what dk/ds moves it over the distance between them.
    kappa = smooth.w / np.where(smooth.v == 0, 1, smooth.v)
    for j, ((x, y, _), k) in enumerate(zip(wp[1:-1], steps, strict=True)):
        rate = max(abs(_curvature_rate(segs[j], 1.0)), abs(_curvature_rate(segs[j + 1], 0.0)))
        dist = np.hypot(smooth.x - x, smooth.y - y)
        i = int(np.argmin(dist))
        assert abs(kappa[i] - k) <= 1.5 * rate * dist[i] + 1e-9, (x, y, kappa[i], k, rate)
    # The wheels can follow it: the wheel-acceleration limit holds across the poses too, where
    # WPILib's pass needs more than the robot has.
    f_smooth, f_wpilib = smooth.feasibility(r), wpilib.feasibility(r)
    assert f_smooth.wheel_acceleration.ratio <= 1 + 1e-6, f_smooth
    assert max(_ratios(f_smooth).values()) <= 1 + WARN_TOLERANCE, f_smooth
    assert f_wpilib.wheel_acceleration.ratio > f_smooth.wheel_acceleration.ratio
    assert f_smooth.cause is None
    assert smooth.origin is not None and smooth.origin["continuous_curvature"] is True


def test_the_curvature_step_is_named_in_the_warning() -> None:
    r = w.Robot(wheel_base=0.43, v_max=2.0, w_max=4.0, a_max=2.0, wheel_speed_max=2.0)
    kw: dict[str, Any] = dict(ts=0.02, v_max=1.5, a_max=1.0, centripetal_max=0.8, robot=r)
    ref = w.Reference.from_waypoints(POSES["aisle"], **kw)
    f = ref.feasibility(r)
    assert f.exceeded == ["wheel_acceleration"] and f.wheel_acceleration.ratio > 4, f
    assert f.cause is not None and "waypoint 2 (6, 1.5)" in f.cause, f.cause
    with pytest.warns(w.FeasibilityWarning, match=r"waypoint 2 \(6, 1\.5\).*continuous_curvature"):
        w.simulate(ref, [[2, 0, 0], [0, 5, 5]], [0.0, 0.0, 0.0], robot=r)
    # Not named where the step is not the cause: a straight line through an interior pose,
    # profiled at 1 m/s^2 for wheels that take 0.5.
    line = w.Reference.from_waypoints([[0, 0, 0], [2, 0, 0], [4, 0, 0]], ts=0.02, v_max=1.5,
                                      a_max=1.0)  # fmt: skip
    f = line.feasibility(w.Robot(wheel_base=0.43, v_max=2.0, a_max=0.5))
    assert f.exceeded == ["wheel_acceleration"] and f.cause is None, f


def test_a_fast_robots_path_warns_on_a_turtlebot() -> None:
    fast = w.Robot(wheel_base=0.3, v_max=1.5, w_max=6.0, wheel_speed_max=1.5)
    ref = w.Reference.from_waypoints(S_POINTS, ts=0.033, v_max=1.5, a_max=1.0, robot=fast)
    assert ref.feasibility(fast).feasible or max(_ratios(ref.feasibility(fast)).values()) < 1.02
    f = ref.feasibility(BURGER)
    assert not f.feasible and {"speed", "wheel_speed"} <= set(f.exceeded), f
    assert f.speed.ratio > 4 and f.speed.limit == 0.22
    with pytest.warns(w.FeasibilityWarning, match=r"speed .*v_max=0\.22"):
        w.simulate(ref, [[2, 0, 0], [0, 5, 5]], [ref.x[0], ref.y[0], ref.theta[0]],
                   robot=BURGER)  # fmt: skip
    # The same path made for the TurtleBot fits it.
    slow = w.Reference.from_waypoints(S_POINTS, ts=0.033, v_max=1.5, a_max=1.0, robot=BURGER)
    assert max(_ratios(slow.feasibility(BURGER)).values()) <= 1.005


def test_feasibility_of_a_log_reference(tmp_path: Any) -> None:
    """A CSV log of a path reads back into a reference whose needs match the path's. The path
    stops at both ends, so the log carries its heading (without it, w_r = (x'y'' - y'x'')/v^2
    is ill-conditioned next to a stop)."""
    ref = w.Reference.from_waypoints(S_POINTS, ts=0.02, v_max=1.0, a_max=1.0, robot=BURGER)
    path = tmp_path / "log.csv"
    with open(path, "w") as f:
        f.write("t,x,y,theta\n")
        for t, x, y, th in zip(ref.t, ref.x, ref.y, ref.theta, strict=True):
            f.write(f"{t + 1.7e9},{x},{y},{th}\n")
    log = w.Reference.from_csv(path, theta="theta")
    mine, theirs = _ratios(ref.feasibility(BURGER)), _ratios(log.feasibility(BURGER))
    for k in ("speed", "turn_rate", "wheel_speed"):
        assert theirs[k] == pytest.approx(mine[k], abs=0.03), (k, mine, theirs)
    assert w.feasibility(log, None).feasible


def test_a_spline_that_cannot_be_sampled_names_the_pose_that_turns_it_back(capsys) -> None:
    """Both headings the direction of travel with reversed=True: the spline doubles back at
    each end and cannot be sampled. The error (not only a warning, which the command line would
    drop with the error) names the pose and the heading that follows the path."""
    with pytest.raises(w.InputError, match=r"cannot sample the spline.* Most likely here: "
                       r"waypoint 0's heading 0.0000 rad .*with reversed=True a heading is the "
                       r"robot's.*\(a heading of -3.1416 rad follows the path\)"):  # fmt: skip
        w.Reference.from_waypoints([[0, 0, 0], [2, 0, 0]], v_max=0.3, a_max=0.5, reversed=True)
    # An error of another cause keeps its own words.
    with pytest.raises(w.InputError) as info:
        w.Reference.from_waypoints([[0, 0, 0], [0, 0, 0]], v_max=0.3, a_max=0.5)
    assert "Most likely here" not in str(info.value)


def test_a_heading_that_turns_the_path_back_is_warned() -> None:
    """reversed=True with the headings of travel (a robot's headings are the other way): the
    spline loops at the last pose, and the warning says so and which heading follows the path;
    that heading gives a path whose headings and speeds agree with its positions."""
    bad = [[2.0, 0.0, 0.0], [0.5, 0.5, 0.3], [0.0, 1.5, 1.5708]]
    with pytest.warns(
        UserWarning,
        match=r"waypoint 2's heading 1.5708 rad \(driving backwards"
        r".* 153 degrees away .*loop.*\(a heading of -1.1071 rad follows",
    ) as rec:
        looped = w.Reference.from_waypoints(bad, v_max=0.2, a_max=0.3, reversed=True)
    assert len([r for r in rec if "turns back in a loop" in str(r.message)]) == 1
    good = [row[:2] + [h] for row, h in zip(bad, (0.0, 0.3, -1.1071), strict=True)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fine = w.Reference.from_waypoints(good, v_max=0.2, a_max=0.3, reversed=True)
        # Forward paths and points: nothing to say.
        w.Reference.from_waypoints([[0, 0, 0], [1.5, 0.8, 0.8], [2.5, 2.0, 1.57]], v_max=0.4,
                                   a_max=0.5)  # fmt: skip
        w.Reference.from_waypoints([[0, 0], [1, 1], [2, 0]], v_max=0.4, a_max=0.5)

    def drift(r: w.Reference) -> float:  # |d(x, y)/dt - v_r (cos, sin) theta_r|
        dx, dy = np.gradient(r.x, r.t), np.gradient(r.y, r.t)
        return float(np.hypot(dx - r.v * np.cos(r.theta), dy - r.v * np.sin(r.theta)).max())

    assert drift(looped) > 0.1 > 0.005 > drift(fine)
    # Forward with the first heading backwards: the other advice.
    with pytest.warns(UserWarning, match=r"waypoint 0's heading 3.1416 rad points 162 degrees"
                      r".*reversed=True"):  # fmt: skip
        w.Reference.from_waypoints([[0, 0, 3.14159], [1.5, 0.5, 0.6], [2, 1.5, 1.5708]],
                                   v_max=0.2, a_max=0.3)  # fmt: skip
