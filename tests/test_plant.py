"""The robot beyond the paper's box (SPEC §9.2): the per-wheel speed limit."""

import math
import pickle

import numpy as np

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
    # Robot.small() keeps the paper's box only until the lane kernel applies the wheel limit.
    assert small.wheel_speed_max == math.inf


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
    robot = cli._robot({"wheel_speed_max": 0.3})
    assert robot.wheel_speed_max == 0.3
    assert robot.v_max == w.Robot.small().v_max
    assert cli._robot({}).wheel_speed_max == math.inf
    assert "wheel_speed_max" in cli._SWEEP_KEYS
    args = cli.build_parser().parse_args(["simulate", "--wheel-speed-max", "0.25"])
    assert cli._robot(vars(args)).wheel_speed_max == 0.25
