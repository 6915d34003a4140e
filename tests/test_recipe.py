"""The report's recipes: Python lines and ``wmr-fast`` flags that rebuild a map's reference,
robot and law to the bit, or None where none can (then the report says so)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast.cli import build_parser
from wmr_fast.cli.options import reference_from, robot_from
from wmr_fast.recipe import law_flags, law_python, reference_cli, reference_python, robot_flags

FIG = w.Reference.figure_eight(ts=0.02)


def _cases(tmp: Path) -> dict[str, w.Reference]:
    log = tmp / "log.csv"
    np.savetxt(log, np.column_stack([FIG.t, FIG.x, FIG.y]), delimiter=",", header="t,x,y",
               comments="", fmt="%.17g")  # fmt: skip
    # The same log in ms, mm and degrees, with its heading as a quaternion too.
    other = tmp / "other.csv"
    yaw = np.unwrap(FIG.theta)
    np.savetxt(other, np.column_stack([FIG.t * 1000, FIG.x * 1000, FIG.y * 1000, np.degrees(yaw),
               np.sin(yaw / 2), np.cos(yaw / 2)]), delimiter=",", header="t,x,y,deg,qz,qw",
               comments="", fmt="%.17g")  # fmt: skip
    units = {"time_unit": "ms", "length_unit": "mm"}
    return {
        "csv_in_units": w.Reference.from_csv(other, theta="deg", angle_unit="deg", **units),
        "csv_quaternion": w.Reference.from_csv(other, quaternion=("qz", "qw"), **units),
        "figure_eight": w.Reference.figure_eight(),
        "reversed_at_another_ts": w.Reference.figure_eight(ts=0.02, direction=-1),
        "circle_by_speed": reference_from({"reference": "circle", "radius": 0.5, "speed": 0.3}),
        "circle_by_period": w.Reference.circle(radius=0.7, period=17.0),
        "line": w.Reference.line(speed=0.3, duration=5.0),
        "csv": w.Reference.from_csv(log),
        "points": w.Reference.from_waypoints([[0, 0], [1, 1], [2, 0]], v_max=0.4, a_max=0.5),
        "poses_for_a_robot": w.Reference.from_waypoints(
            [[0, 0, 0], [1, 1, 1], [2, 1, -0.5]], v_max=0.4, a_max=0.5, robot=w.Robot.small(),
            continuous_curvature=True, reversed=True),
    }  # fmt: skip


def test_every_recipe_rebuilds_its_reference(tmp_path: Path) -> None:
    robot = w.Robot.small()
    for name, ref in _cases(tmp_path).items():
        py = reference_python(ref)
        assert py is not None, name
        assert eval(py, {"w": w}) == ref, name  # noqa: S307
        cli = reference_cli(ref, robot)
        assert cli is not None, name
        flags, toml = cli
        if toml is not None:
            (tmp_path / "reference.toml").write_text(toml)
            flags = [f"--reference={tmp_path / 'reference.toml'}"]
        # Through the command line's own parser, as a user's paste would go.
        robot_parts = [p for f in robot_flags(robot) or [] for p in f.split(" ", 1)]
        argv = ["simulate", *(p for f in flags for p in f.split(" ", 1)), *robot_parts]
        opts = vars(build_parser().parse_args(argv))
        assert reference_from(opts) == ref, (name, flags)


def test_what_no_flags_express_has_no_recipe() -> None:
    heading = w.Reference.line(heading=0.5, duration=2.0)
    assert reference_python(heading) is not None
    assert reference_cli(heading, None) is None  # the CLI has no --heading
    arrays = w.Reference.from_arrays(FIG.t, FIG.x, FIG.y, FIG.theta, FIG.v, FIG.w)
    assert reference_python(arrays) is None and reference_cli(arrays, None) is None
    # A waypoint path timed for another robot than the map's.
    timed = w.Reference.from_waypoints([[0, 0, 0], [1, 1, 1]], v_max=0.4, a_max=0.5,
                                       robot=w.Robot.small())  # fmt: skip
    assert reference_cli(timed, w.Robot(0.3, v_max=1.0)) is None


@pytest.mark.parametrize(
    "robot", [w.Robot.small(), w.Robot(0.3, v_max=1.0), w.Robot(0.43, v_max=2.0, w_max=4.0,
              a_max=2.0, wheel_speed_max=2.0), None], ids=["small", "infinite", "jackal", "none"]
)  # fmt: skip
def test_robot_flags_make_the_robot(robot: w.Robot | None) -> None:
    flags = robot_flags(robot)
    assert flags is not None
    if robot is None:
        assert flags == ["--no-limits"]
        return
    opts = {f.split()[0][2:].replace("-", "_"): float(f.split()[1]) for f in flags}
    assert robot_from(opts) == robot
    assert any(math.isinf(v) for v in opts.values()) == (robot.w_max == math.inf)


def test_law_recipes() -> None:
    assert law_python(w.Law()) == "'linear'" and law_flags(w.Law()) == []
    for law in (w.Law.ramsete(b=2.5, zeta=0.6), w.Law("scheduled", zeta=0.8, g=60.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert eval(law_python(law), {"w": w}) == law  # noqa: S307
        assert f"--law {law.name}" in law_flags(law)
