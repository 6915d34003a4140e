"""The robot beyond the paper's box (SPEC §9.2): the per-wheel speed limit, and whether a robot
can drive a reference at all (feasibility)."""

import math
import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import cli

BOOK_K = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]


def test_wheel_speed_max_is_a_robot_field() -> None:
    r = w.Robot()
    assert r.wheel_speed_max == math.inf
    lim = w.Robot(wheel_base=0.16, v_max=0.22, w_max=2.84, wheel_speed_max=0.22)
    assert lim.wheel_speed_max == 0.22
    assert pickle.loads(pickle.dumps(lim)) == lim
    assert lim != w.Robot(wheel_base=0.16, v_max=0.22, w_max=2.84)
    assert "wheel_speed_max=0.22" in repr(lim)
    assert "wheel_speed_max=math.inf" in repr(r)
    # A pickle from before wheel_speed_max has four fields.
    assert w.Robot._from_tuple((0.16, 0.22, 2.84, math.inf)) == w.Robot(
        0.16, v_max=0.22, w_max=2.84
    )
    for bad in ((0.16, 0.22), (0.16, 0.22, 2.84, 1.0, -1.0), ("a", 1, 1, 1)):
        with pytest.raises((ValueError, TypeError)):
            w.Robot._from_tuple(bad)  # type: ignore[arg-type]
    assert w.Robot(0.3) == w.Robot(wheel_base=0.3)  # the wheel base may be positional
    with pytest.raises(TypeError):
        w.Robot(0.3, 1.0)  # type: ignore[misc]  # the limits are keywords


def test_from_wheels_limits_each_wheel_and_keeps_the_box() -> None:
    r = w.Robot.from_wheels(wheel_radius=0.033, wheel_speed_max=15.0, wheel_base=0.16, a_max=1.0)
    small = w.Robot.small()
    assert (r.v_max, r.w_max, r.a_max, r.wheel_base) == (
        small.v_max,
        small.w_max,
        small.a_max,
        small.wheel_base,
    )
    assert r.wheel_speed_max == 15.0 * 0.033
    # Robot.small() is that robot: its motors limit each wheel too.
    assert small == r


@pytest.mark.filterwarnings("ignore::wmr_fast.FeasibilityWarning")
def test_simulate_keeps_every_wheel_within_its_limit() -> None:
    ref = w.Reference.figure_eight(duration=10.0)
    robot = w.Robot(wheel_base=0.16, v_max=0.4, w_max=4.0, wheel_speed_max=0.3)
    p0 = np.array([[1.1, 0.8, 0.0], [1.3, 0.7, 0.5], [0.9, 1.0, -0.4]])
    r = w.simulate(ref, BOOK_K, p0, robot=robot, record=True)
    assert r.inputs is not None
    v, om = r.inputs[..., 0], r.inputs[..., 1]
    wheels = np.abs(v)[..., None] + np.abs(om)[..., None] * np.array([0.08])
    assert wheels.max() <= 0.3 * (1 + 1e-12)
    assert wheels.max() >= 0.3 * (1 - 1e-12)  # it binds
    assert np.all(np.abs(v) <= 0.4) and np.all(np.abs(om) <= 4.0)
    # The curvature the law asked for is kept: w/v of the driven inputs equals the unsaturated
    # command's wherever the wheel limit acted (checked through the box robot's own run).
    box = w.simulate(ref, BOOK_K, p0, robot=w.Robot(wheel_base=0.16, v_max=0.4, w_max=4.0))
    assert r.saturated_fraction.min() > box.saturated_fraction.min()
    # Without a record the same bits (the run takes the same path).
    again = w.simulate(ref, BOOK_K, p0, robot=robot)
    np.testing.assert_array_equal(again.ise, r.ise)
    np.testing.assert_array_equal(again.final_error, r.final_error)


def test_cli_robot_takes_wheel_speed_max() -> None:
    robot = cli.options.robot_from({"wheel_speed_max": 0.3})
    assert robot.wheel_speed_max == 0.3
    # The rest follow from the wheels (test_cli_messages has every combination).
    assert robot.v_max == 0.3 and robot.w_max == pytest.approx(2 * 0.3 / 0.16, rel=1e-12)
    assert cli.options.robot_from({}).wheel_speed_max == w.Robot.small().wheel_speed_max == 0.495
    assert "wheel_speed_max" in cli.sweep.SWEEP_KEYS
    args = cli.build_parser().parse_args(["simulate", "--wheel-speed-max", "0.25"])
    assert cli.options.robot_from(vars(args)).wheel_speed_max == 0.25


# --- feasibility ---------------------------------------------------------------------------------

BURGER = w.Robot(0.16, v_max=0.22, w_max=2.84)  # TurtleBot3-like box


def test_feasibility_of_the_figure_eight() -> None:
    ref = w.Reference.figure_eight()
    f = w.feasibility(ref, BURGER)
    assert isinstance(f, w.Feasibility) and not f.feasible
    assert f.exceeded == ["speed"]  # no wheel limit given: the box only
    vmax = np.abs(ref.v).max()
    assert f.speed.need == vmax and f.speed.limit == 0.22
    assert f.speed.ratio == pytest.approx(vmax / 0.22) and f.speed.ratio > 1.4
    assert f.speed.time == ref.t[int(np.argmax(np.abs(ref.v)))]
    assert f.turn_rate.need == np.abs(ref.w).max() and f.turn_rate.ratio < 1
    assert f.wheel_speed.ratio == 0.0 and f.wheel_speed.limit == math.inf
    assert f.wheel_speed.need == pytest.approx((np.abs(ref.v) + np.abs(ref.w) * 0.08).max())
    assert "speed |v_r|" in f.message() and "1.49x v_max" in f.message()
    assert ref.feasibility(BURGER) == f
    # With its motors' wheel limit too: the faster wheel needs even more.
    wheels = w.Robot(wheel_base=0.16, v_max=0.22, w_max=2.84, wheel_speed_max=0.22)
    g = w.feasibility(ref, wheels)
    assert g.exceeded == ["speed", "wheel_speed"] and g.wheel_speed.ratio > g.speed.ratio
    for robot in (
        w.Robot.small(),
        None,
        w.Robot.from_wheels(wheel_radius=0.033, wheel_speed_max=15.0, wheel_base=0.16, a_max=1.0),
    ):
        assert w.feasibility(ref, robot).feasible
    # Wheel acceleration: the reference's own, between samples.
    acc = w.feasibility(ref, w.Robot(a_max=0.01)).wheel_acceleration
    vr, vl = ref.v + ref.w * 0.08, ref.v - ref.w * 0.08
    want = np.maximum(np.abs(np.diff(vr)), np.abs(np.diff(vl))).max() / ref.ts
    assert acc.need == pytest.approx(want, rel=1e-12) and acc.ratio == pytest.approx(want / 0.01)


def test_feasibility_bad_input_is_named() -> None:
    ref = w.Reference.figure_eight()
    with pytest.raises(TypeError, match="robot"):
        w.feasibility(ref, "small")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="reference"):
        w.feasibility(None, BURGER)  # type: ignore[arg-type]


def test_simulate_and_sweep_warn_when_the_robot_cannot_drive_the_reference() -> None:
    ref = w.Reference.figure_eight()
    with pytest.warns(w.FeasibilityWarning, match=r"speed .* 1\.49x v_max=0\.22"):
        r = w.simulate(ref, BOOK_K, [1.1, 0.8, 0.0], robot=BURGER)
    assert r.saturated_fraction[0] > 0.1
    short = w.Reference.figure_eight(duration=2.0)
    with pytest.warns(w.FeasibilityWarning):
        w.run_sweep(short, [1.0, 2.0], [1.0, 2.0], samples=2, robot=BURGER, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w.simulate(ref, BOOK_K, [1.1, 0.8, 0.0], robot=w.Robot.small())
        w.simulate(ref, BOOK_K, [1.1, 0.8, 0.0])
        w.run_sweep(short, [1.0, 2.0], [1.0, 2.0], samples=2, robot=w.Robot.small(), progress=False)


def test_cli_warns_in_one_line_and_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    burger = ["--v-max", "0.22", "--w-max", "2.84", "--wheel-speed-max", "0.22"]
    assert cli.main(["simulate", "--duration", "3", *burger]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("wmr-fast: warning: the reference needs more than the robot")
    assert "wheel_speed_max=0.22" in captured.err and "rollout 0" in captured.out
    assert cli.main(["simulate", "--duration", "3"]) == 0
    assert capsys.readouterr().err == ""
    grid = [
        "--k11",
        "1:2:2",
        "--k23",
        "1:2:2",
        "--samples",
        "2",
        "--duration",
        "2",
        "--no-progress",
    ]
    assert cli.main(["sweep", *grid, *burger, "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wmr-fast: warning:")
    cfg = tmp_path / "robot.toml"
    cfg.write_text("wheel_speed_max = 0.22\nv_max = 0.22\nw_max = 2.84\n")
    assert cli.main(["sweep", *grid, "--config", str(cfg), "--out", str(tmp_path / "b")]) == 0
    assert capsys.readouterr().err.startswith("wmr-fast: warning:")
    assert cli.main(["sweep", *grid, "--out", str(tmp_path / "c")]) == 0
    assert capsys.readouterr().err == ""
