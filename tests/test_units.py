"""Unit sanity warnings: degrees, millimetres, rpm and milliseconds run, with a UnitWarning."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import cli

REF = w.Reference.figure_eight(duration=2.0)
K = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]


def test_the_defaults_draw_no_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w.simulate(REF, K, [1.1, 0.8, 0.0], robot=w.Robot.small())
        # Driven in reverse (headings past pi, no unit warning), with the k22 < 0 it needs.
        back = [[2.0, 0.0, 0.0], [0.0, -5.0, 5.0]]
        w.simulate(w.Reference.circle(direction=-1, duration=2.0), back, [1.0, 0.0, 1.5])
        w.run_sweep(REF, [1.0], [2.0], samples=2, robot=w.Robot.small())


def test_degrees_in_initial_poses() -> None:
    with pytest.warns(w.UnitWarning, match=r"heading 90 rad is beyond 2 pi.*degrees"):
        r = w.simulate(REF, K, [[1.1, 0.8, 0.0], [1.1, 0.8, 90.0]])
    assert len(r) == 2  # a warning, not an error


def test_degrees_in_a_reference_heading_and_the_spread() -> None:
    with pytest.warns(w.UnitWarning, match=r"heading = 45 rad is beyond 2 pi"):
        w.simulate(w.Reference.line(heading=45.0, duration=1.0), K, [0.0, 0.0, 0.0])
    with pytest.warns(w.UnitWarning, match="init_spread: heading half-width 30 rad"):
        w.run_sweep(REF, [1.0], [2.0], samples=2, init_spread=(0.1, 0.1, 30.0))


def test_degrees_in_a_waypoint_heading() -> None:
    # 90 rad is 2.04 rad modulo 2 pi: a path that turns by 117 degrees, not 90, without a word.
    ref = w.Reference.from_waypoints([[0, 0, 0], [4, 0, 0], [6, 1.5, 90]], v_max=1.5, a_max=1.0)
    with pytest.warns(w.UnitWarning, match=r"waypoint 2's heading 90 rad is beyond 2 pi.*degrees"):
        w.simulate(ref, K, [0.0, 0.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ok = w.Reference.from_waypoints([[0, 0, 0], [4, 0, 0], [6, 1.5, 1.57]], v_max=1.5,
                                        a_max=1.0)  # fmt: skip
        w.simulate(ok, K, [0.0, 0.0, 0.0])


def test_millimetre_waypoints_are_refused_with_their_length() -> None:
    # 1.7 km in one segment is beyond WPILib's sampling too (5000 pieces of 5 in): say why.
    with pytest.raises(ValueError, match=r"waypoints 0 and 1: it is 1703 m long.*(millimetres?)"):
        w.Reference.from_waypoints([[0, 0], [1500, 800], [2500, 2000]], v_max=0.2, a_max=0.3)
    # A fold, not a length: the other reason.
    with pytest.raises(ValueError, match=r"tangent vanishes.*opposing headings"):
        w.Reference.from_waypoints([[0, 0, 0], [0.01, 0, 3.14159]], v_max=0.2, a_max=0.3)


def test_millimetres_for_the_wheel_base() -> None:
    with pytest.warns(w.UnitWarning, match=r"wheel_base = 160 m is over 5 m.*millimetres"):
        w.simulate(REF, K, [1.1, 0.8, 0.0], robot=w.Robot(wheel_base=160.0))


def test_a_ground_speed_given_to_from_wheels_as_rad_per_s() -> None:
    # A TurtleBot3's 0.22 m/s passed as the wheels' angular speed: v_max = 0.22 * 0.033 m/s.
    slow = w.Robot.from_wheels(wheel_radius=0.033, wheel_speed_max=0.22, wheel_base=0.16)
    with pytest.warns(w.UnitWarning, match=r"v_max = 0.00726 m/s is under 1 cm/s.*rad/s"):
        w.simulate(REF, K, [1.1, 0.8, 0.0], robot=slow)
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.UnitWarning)
        ok = w.Robot.from_wheels(wheel_radius=0.033, wheel_speed_max=6.67, wheel_base=0.16)
        w.simulate(REF, K, [1.1, 0.8, 0.0], robot=ok)


def test_a_step_over_a_second() -> None:
    with pytest.warns(w.UnitWarning, match=r"Ts = 33 s is over 1 s"):
        w.simulate(w.Reference.circle(ts=33.0, duration=660.0, period=660.0), K, [1, 0, 1.5])


def test_rpm_for_speeds() -> None:
    rpm = w.Robot(v_max=150.0, w_max=6.0)
    with pytest.warns(w.UnitWarning, match=r"v_max = 150 m/s is over 20 m/s.*rpm"):
        w.simulate(REF, K, [1.1, 0.8, 0.0], robot=rpm)
    with pytest.warns(w.UnitWarning, match=r"w_max = 900 rad/s"):
        w.simulate(REF, K, [1.1, 0.8, 0.0], robot=w.Robot(w_max=900.0))
    with pytest.warns(w.UnitWarning, match=r"speed v_r reaches 300 m/s"):
        w.simulate(w.Reference.line(speed=300.0, duration=1.0), K, [0.0, 0.0, 0.0])


def test_noise_in_the_wrong_unit() -> None:
    cases = [
        (w.Noise(pose_std=(10.0, 0.0, 0.0)), r"pose_std position 10 m is over 1 m.*millimetres"),
        (w.Noise(pose_std=(0.0, 0.0, 2.0)), r"pose_std heading 2 rad is over 1 rad.*degrees"),
        (w.Noise(slip_std=5.0), r"slip_std = 5 is over 1.*percentage"),
        (w.Noise(lag_tau=50.0), r"lag_tau = 50 s is over 1 s.*milliseconds"),
    ]
    for noise, message in cases:
        with pytest.warns(w.UnitWarning, match=message):
            w.simulate(REF, K, [1.1, 0.8, 0.0], noise=noise)
        with pytest.warns(w.UnitWarning, match=message):
            w.run_sweep(REF, [1.0], [2.0], samples=2, noise=noise)
    # Plausible noise stays quiet.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w.simulate(REF, K, [1.1, 0.8, 0.0], noise=w.Noise((0.01, 0.01, 0.02), 0.05, 0.05))


def test_a_latency_in_milliseconds_given_as_steps(capsys: pytest.CaptureFixture[str]) -> None:
    # 40 "steps" meant as 40 ms: 1.32 s at Ts = 0.033 s. A real 2-step delay draws nothing.
    with pytest.warns(w.UnitWarning, match=r"delay_steps = 40 is 1.32 s at Ts = 0.033 s"):
        w.simulate(REF, K, [1.1, 0.8, 0.0], plant=w.Plant(delay_steps=40))
    with pytest.warns(w.UnitWarning, match=r"delay_steps = 30 is 0.99 s"):
        w.run_sweep(REF, [1.0], [2.0], samples=2, plant_spread=w.PlantSpread(delay_steps=(0, 30)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.UnitWarning)
        w.simulate(REF, K, [1.1, 0.8, 0.0], plant=w.Plant(delay_steps=2))
    # A delay given as a bare time on the command line: told that it counts steps, or that a
    # time takes its unit.
    assert cli.main(["simulate", "--delay", "0.04"]) == 2
    err = capsys.readouterr().err
    assert "got '0.04' (a time? a bare number counts control steps" in err, err
    assert "--delay 40ms" in err


@pytest.mark.parametrize(
    ("text", "steps", "rounded"),
    [("33ms", 1, False), ("0.066s", 2, False), ("66000us", 2, False), ("40ms", 1, True),
     ("5 ms", 0, True), ("100ms", 3, True), ("0ms", 0, False)],
)  # fmt: skip
def test_a_delay_given_as_a_time_is_rounded_to_steps(
    text: str, steps: int, rounded: bool, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """At the default Ts = 0.033 s: round(latency / Ts) steps, and a warning with the exact
    number of steps where that is not whole. The same rollout as --delay STEPS, to the bit."""
    argv = ["simulate", "--pose", "1.1,0.8,0", "--out", str(tmp_path / "t")]
    assert cli.main([*argv, "--delay", text]) == 0
    got = capsys.readouterr()
    assert f"delay {steps} step" in got.out
    exact = (
        float(text.removesuffix("ms").removesuffix("us").removesuffix("s"))
        * (1e-3 if text.endswith("ms") else 1e-6 if text.endswith("us") else 1.0)
        / 0.033
    )
    assert (f"is {exact:.3g} steps of Ts = 0.033 s; rounded to {steps}" in got.err) == rounded
    assert cli.main([*argv[:3], "--delay", str(steps), "--out", str(tmp_path / "s")]) == 0
    capsys.readouterr()
    assert (tmp_path / "t" / "rollout.csv").read_bytes() == (
        tmp_path / "s" / "rollout.csv"
    ).read_bytes()


def test_unit_warning_is_a_user_warning_and_can_be_silenced() -> None:
    assert issubclass(w.UnitWarning, UserWarning)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", category=w.UnitWarning)
        w.simulate(REF, K, [1.1, 0.8, 90.0])


def test_the_cli_prints_each_warning_on_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    # mm/s for m/s with the turn rate given: two warnings (v_max alone would give a third, for
    # the w_max that follows from it).
    argv = ["simulate", "--duration", "1", "--pose", "1.1,0.8,90", "--v-max", "150", "--w-max", "2"]
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    assert rc == 0
    lines = err.strip().splitlines()
    assert len(lines) == 2, err
    assert all(line.startswith("wmr-fast: warning: ") for line in lines)
    assert any("degrees" in line for line in lines) and any("rpm" in line for line in lines)
    # An error stays the one line on stderr, warnings or not.
    rc = cli.main(["simulate", "--duration", "1", "--pose", "1.1,0.8,90", "--k11", "x"])
    assert rc == 2 and capsys.readouterr().err.count("\n") == 1
    np.testing.assert_equal(rc, 2)


def test_warnings_point_at_the_caller() -> None:
    for call in (
        lambda: w.simulate(REF, K, [1.1, 0.8, 0.0], robot=w.Robot(wheel_base=160.0)),
        lambda: w.simulate(REF, K, [1.1, 0.8, 90.0]),
        lambda: w.simulate(w.Reference.line(heading=45.0, duration=1.0), K, [0.0, 0.0, 0.0]),
        # Through the sweep's two wrappers, and the other kinds of warning.
        lambda: w.sweep(REF, [1.0], [1.0], samples=2, plant=w.Plant(delay_steps=40)),
        lambda: w.run_sweep(REF, [1.0], [1.0], samples=2, robot=w.Robot(0.16, v_max=0.01)),
        lambda: w.simulate(REF, [[2.0, 0, 0], [0, -5.0, 5.0]], [1.1, 0.8, 0.0]),
    ):
        with pytest.warns(Warning) as rec:
            call()
        assert rec[0].filename == __file__, (rec[0].filename, rec[0].message)


def test_a_calibration_scale_given_as_a_percentage_or_an_error() -> None:
    p = [1.1, 0.8, 0.0]
    with pytest.warns(w.UnitWarning, match=r"wheel_scale = 97 is over 2;.*a percentage\?"):
        w.simulate(REF, K, p, plant=w.Plant(wheel_scale=97.0))
    with pytest.warns(w.UnitWarning, match=r"wheel_scale = 0.03 is under 1/2;.*an error\?"):
        w.simulate(REF, K, p, plant=w.Plant(wheel_scale=(1.0, 0.03)))
    spread = w.PlantSpread(wheel_base_scale=(95.0, 105.0))
    with pytest.warns(w.UnitWarning, match=r"wheel_base_scale = 105 is over 2"):
        w.run_sweep(REF, [1.0], [2.0], samples=2, plant_spread=spread)
    with warnings.catch_warnings():
        warnings.simplefilter("error", w.UnitWarning)
        w.simulate(REF, K, p, plant=w.Plant(wheel_base_scale=1.05, wheel_scale=(0.97, 1.03)))
        spread = w.PlantSpread(wheel_base_scale=(0.9, 1.1), wheel_scale=(0.95, 1.05))
        w.run_sweep(REF, [1.0], [2.0], samples=2, plant_spread=spread)


@pytest.mark.parametrize(
    ("criteria", "message"),
    [
        (w.Criteria(heading_tol=5.0), r"heading_tol = 5 rad is over pi, so every heading passes"),
        (w.Criteria(position_tol=20.0), r"position_tol = 20 m is over 1 m.*millimetres"),
        (w.Criteria(window=1000.0), r"window = 1000 s is not shorter than the run \(2.01 s\)"),
    ],
)
def test_criteria_in_the_wrong_unit(criteria: w.Criteria, message: str) -> None:
    with pytest.warns(w.UnitWarning, match=message):
        w.simulate(REF, K, [1.1, 0.8, 0.0], criteria=criteria)
    with pytest.warns(w.UnitWarning, match=message):
        w.run_sweep(REF, [1.0], [2.0], samples=2, criteria=criteria)


def test_a_window_over_the_whole_run_is_named_where_nothing_converges() -> None:
    # The runs end within the tolerances, yet none converges: the caution says why.
    ref = w.Reference.figure_eight(duration=10.0)
    with pytest.warns(w.UnitWarning, match="window = 1000 s"):
        ds = w.sweep(ref, [2.0, 4.0], [4.0, 8.0], samples=4, criteria=w.Criteria(window=1000.0))
    text = " ".join(w.maps.best_cell_warnings(ds, w.maps.best_cell(ds)))
    assert "they end within both but leave them during the last window = 1000 s" in text, text
    assert "covers the whole 10 s run, its start included" in text, text
