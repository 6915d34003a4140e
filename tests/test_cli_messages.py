"""The command line a user can act on: no abbreviations, "did you mean", grid spacing said and
consistent, simulate's config and noise flags, rollout.csv's columns, summary.json's full K and
its warnings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from wmr_fast import cli

SMALL = ["--samples", "4", "--duration", "2", "--threads", "1"]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line_error(rc: int, err: str) -> str:
    assert rc == 2, err
    assert err.startswith("wmr-fast: error:") and err.count("\n") == 1, err
    return err


def test_flags_are_never_abbreviated(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    err = _one_line_error(*_run(capsys, "sweep", "--sample", "8", "--out", str(tmp_path))[::2])
    assert "--sample" in err and "did you mean --samples?" in err
    err = _one_line_error(*_run(capsys, "simulate", "--po", "1,1,0")[::2])
    assert "--po" in err


def test_a_misspelt_or_missing_reference_file_is_named(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    (tmp_path / "tb3.toml").write_text("[reference]\nwaypoints = [[0, 0], [1, 1]]\n")
    (tmp_path / "log.csv").write_text("t,x,y\n0,0,0\n")
    for given, near in (("tb3.tom", "tb3.toml"), ("log.cvs", "log.csv"), ("tb.toml", "tb3.toml"),
                        ("lg.csv", "log.csv")):  # fmt: skip
        err = _one_line_error(*_run(capsys, "simulate", "--reference", str(tmp_path / given))[::2])
        assert err.startswith("wmr-fast: error: reference: ") and given in err, err
        assert f"(did you mean {tmp_path / near}?)" in err, err
    err = _one_line_error(*_run(capsys, "simulate", "--reference", str(tmp_path / "x.csv"))[::2])
    assert "reference: cannot read" in err and "No such file" in err and "mean" not in err
    err = _one_line_error(*_run(capsys, "simulate", "--reference", "line", "--speed=-0.2")[::2])
    assert "got -0.2; --direction -1 drives in reverse" in err
    import wmr_fast as w

    with pytest.raises(ValueError, match=r"got -0.2; direction = -1 drives in reverse"):
        w.Reference.line(speed=-0.2)


def test_did_you_mean_for_flags_commands_and_toml_keys(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    err = _one_line_error(*_run(capsys, "sweep", "--smaples", "8")[::2])
    assert "did you mean --samples?" in err
    err = _one_line_error(*_run(capsys, "simulate", "--wheel-bsae=0.2")[::2])
    assert "did you mean --wheel-base?" in err
    err = _one_line_error(*_run(capsys, "swep")[::2])
    assert "did you mean sweep?" in err
    err = _one_line_error(*_run(capsys, "analyze", "--reference", "figure8")[::2])
    assert "got 'figure8' (did you mean figure-eight?)" in err
    err = _one_line_error(*_run(capsys, "sweep", "--scheduler", "notanaddress")[::2])
    assert err.startswith("wmr-fast: error: scheduler: ") and "tcp://HOST:PORT" in err
    # A negative value read as a flag: say how to give it.
    err = _one_line_error(*_run(capsys, "sweep", "--k11", "-5:5:11:lin")[::2])
    assert "--k11: expected one argument" in err and "must follow '=': --k11=-" in err
    cfg = tmp_path / "c.toml"
    cfg.write_text("smaples = 3\nk-11 = '1:2:2'\n")
    err = _one_line_error(*_run(capsys, "sweep", "--config", str(cfg))[::2])
    assert "smaples (did you mean samples?)" in err
    cfg.write_text("pose_nosie = '0.1,0.1,0.1'\n")
    err = _one_line_error(*_run(capsys, "simulate", "--config", str(cfg))[::2])
    assert "did you mean pose_noise?" in err


def test_ranges_are_log_spaced_like_the_default_grid_unless_lin() -> None:
    np.testing.assert_allclose(cli.options.grid("1:100:3", True, "k11"), [1, 10, 100])
    np.testing.assert_allclose(cli.options.grid("1:100:3:log", False, "k11"), [1, 10, 100])
    np.testing.assert_allclose(cli.options.grid("0:100:3:lin", True, "k11"), [0, 50, 100])
    np.testing.assert_array_equal(
        cli.options.grid(cli.sweep.DEFAULT_RANGE, True, "k11"), np.geomspace(0.5, 80, 48)
    )
    with pytest.raises(cli.UsageError, match=":lin"):
        cli.options.grid("0:10:3", True, "k11")
    with pytest.raises(cli.UsageError, match=r"START:STOP:COUNT\[:lin\|:log\]"):
        cli.options.grid("1:10:3:cubic", True, "k11")


def test_help_says_how_ranges_are_spaced(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "START:STOP:COUNT, log-spaced like the default grid" in text
    assert ":lin for linear spacing" in text


def test_summary_has_the_full_k_the_law_and_warnings(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # 2 s of the figure-eight: no scenario can converge (1 s window, large initial errors).
    out = tmp_path / "o"
    rc, text, err = _run(
        capsys, "sweep", "--out", str(out), "--k11", "1:2:2", "--k23", "1:2:2",
        "--base-gains", "0,0.5,0,0.25,5,0", *SMALL,
    )  # fmt: skip
    assert rc == 0, err
    s = json.loads((out / "summary.json").read_text())
    b = s["best"]
    assert b["gains"] == [[b["k11"], 0.5, 0.0], [0.25, 5.0, b["k23"]]]
    assert b["law"]["name"] == "linear"
    assert b["converged_fraction"] == 0.0
    assert any("no scenario converged in any cell" in w for w in s["warnings"])
    assert any("grid's edge" in w and "--k11" in w for w in s["warnings"])
    assert "best gains:" not in text and "least bad gains (none converged)" in text
    for w in s["warnings"]:
        assert f"warning: {w}\n" in text  # each one printed on one line


def test_summary_warns_when_no_cell_converges_everywhere(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "o"
    rc, text, err = _run(
        capsys, "sweep", "--out", str(out), "--k11", "0.5:8:3", "--k23", "0.5:40:3",
        "--samples", "16", "--duration", "8", "--threads", "1", "--init-spread", "1.5,1.5,3",
    )  # fmt: skip
    assert rc == 0, err
    s = json.loads((out / "summary.json").read_text())
    conv = s["best"]["converged_fraction"]
    assert 0 < conv < 1, conv
    assert any("no cell converged in every scenario" in w for w in s["warnings"])
    assert "best gains:" in text


def test_no_warning_for_an_interior_best_cell_that_always_converges(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "o"
    rc, text, err = _run(
        capsys, "sweep", "--out", str(out), "--k11", "0.2:30:5", "--k23", "2:200:5",
        "--samples", "8", "--duration", "12", "--threads", "1", "--init-spread", "0.05,0.05,0.1",
    )  # fmt: skip
    assert rc == 0, err
    s = json.loads((out / "summary.json").read_text())
    b, grid = s["best"], s["grid"]
    assert b["converged_fraction"] == 1.0
    assert grid["k11"][0] < b["k11"] < grid["k11"][-1]
    assert grid["k23"][0] < b["k23"] < grid["k23"][-1]
    assert s["warnings"] == []
    assert "warning:" not in text and "best gains:" in text


def test_simulate_config_noise_flags_and_csv_columns(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    cfg = tmp_path / "sim.toml"
    cfg.write_text(
        'k11 = 3.0\nwheel_base = 0.2\npose = ["1.0,0.8,0", [1.2, 0.9, 0.1]]\n'
        'pose_noise = "0.01,0.01,0.02"\nslip = 0.05\nseed = 3\n'
    )
    out = tmp_path / "run"
    rc, text, err = _run(capsys, "simulate", "--config", str(cfg), "--k22", "4", "--out", str(out))
    assert rc == 0, err
    assert text.count("rollout ") == 2
    data = np.genfromtxt(out / "rollout.csv", delimiter=",", names=True)
    for col in ("x_r", "y_r", "theta_r", "v_r", "w_r", "v", "w", "v_R", "v_L"):
        assert col in data.dtype.names, col
    first = data[data["rollout"] == 0]
    np.testing.assert_allclose(first["v_R"] - first["v_L"], 0.2 * first["w"], atol=1e-9)
    np.testing.assert_allclose((first["v_R"] + first["v_L"]) / 2, first["v"], atol=1e-9)
    import wmr_fast as w

    ref = w.Reference.figure_eight()
    np.testing.assert_allclose(first["v_r"], ref.v, atol=1e-9)
    np.testing.assert_allclose(first["w_r"], ref.w, atol=1e-9)
    # The flags and the config reach simulate: noise on, the gains of both.
    r = w.simulate(
        ref, [[3.0, 0, 0], [0, 4.0, 5.0]], [[1.0, 0.8, 0.0], [1.2, 0.9, 0.1]],
        robot=w.Robot(wheel_base=0.2, v_max=0.495, w_max=6.1875, a_max=1.0, wheel_speed_max=0.495),
        noise=w.Noise(pose_std=(0.01, 0.01, 0.02), slip_std=0.05), seed=3,
    )  # fmt: skip
    assert f"ise={r.ise[0]:.6g} " in text
    assert f"ise={r.ise[1]:.6g} " in text
    # A flag wins over the config.
    rc, text2, err = _run(capsys, "simulate", "--config", str(cfg), "--slip", "0")
    assert rc == 0, err
    assert text2 != text


def test_simulate_config_takes_one_pose_as_a_list_of_numbers(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    cfg = tmp_path / "one.toml"
    cfg.write_text("pose = [1.0, 0.8, 0.0]\nduration = 2.0\n")
    rc, text, err = _run(capsys, "simulate", "--config", str(cfg))
    assert rc == 0, err
    assert text.count("rollout ") == 1
    cfg.write_text("pose = [1.0, 0.8]\n")
    _one_line_error(*_run(capsys, "simulate", "--config", str(cfg))[::2])


def test_simulate_takes_the_k_a_sweep_prints(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """``--gains`` as sweep and tune print K, as six numbers, or from the config; not beside
    ``--k11`` and the rest, and six numbers exactly."""
    base = ["simulate", "--duration", "3", "--pose", "1.0,0.85,0.1"]
    rc, want, err = _run(capsys, *base, "--k11", "1.8", "--k22", "4", "--k23", "7.4")
    assert rc == 0, err
    for gains in ("[[1.8, 0, 0], [0, 4, 7.4]]", "1.8,0,0,0,4,7.4"):
        rc, text, err = _run(capsys, *base, "--gains", gains)
        assert rc == 0 and text == want, (gains, err)
    cfg = tmp_path / "g.toml"
    cfg.write_text("gains = [[1.8, 0, 0], [0, 4, 7.4]]\n")
    rc, text, err = _run(capsys, *base, "--config", str(cfg))
    assert rc == 0 and text == want, err
    err = _one_line_error(*_run(capsys, *base, "--gains", "1.8,0,0,0,4,7.4", "--k23", "2")[::2])
    assert "--gains or --k23" in err
    err = _one_line_error(*_run(capsys, *base, "--gains", "[[1.8, 0, 0]]")[::2])
    assert "gains: expected 6 numbers" in err


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({}, (0.16, 0.495, 2 * 0.495 / 0.16, 1.0, 0.495)),
        # A TurtleBot3 by its top speed alone: its turns and each wheel follow from it.
        ({"v_max": 0.22}, (0.16, 0.22, 2.75, 1.0, 0.22)),
        ({"v_max": 0.22, "w_max": 2.84}, (0.16, 0.22, 2.84, 1.0, 0.22)),
        ({"wheel_speed_max": 0.3, "wheel_base": 0.3}, (0.3, 0.3, 2.0, 1.0, 0.3)),
        ({"wheel_base": 0.32}, (0.32, 0.495, 2 * 0.495 / 0.32, 1.0, 0.495)),
        ({"v_max": 0.2, "wheel_speed_max": 0.25, "a_max": 2}, (0.16, 0.2, 3.125, 2.0, 0.25)),
    ],
)
def test_limits_not_given_follow_from_those_given(
    given: dict[str, float], expected: tuple[float, ...]
) -> None:
    r = cli.options.robot_from(given)
    got = (r.wheel_base, r.v_max, r.w_max, r.a_max, r.wheel_speed_max)
    assert got == pytest.approx(expected, rel=1e-12)


def test_a_bad_wheel_base_is_named_not_divided_by(capsys: pytest.CaptureFixture[str]) -> None:
    for bad in ("0", "-0.16", "nan"):
        rc, _, err = _run(capsys, "sweep", "--wheel-base", bad, "--k11", "1:2:2", "--k23", "1:2:2")
        assert "wheel_base" in _one_line_error(rc, err).replace("-", "_"), err


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_ctrl_c_says_where_the_finished_work_is(
    command: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import sys

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    module = sys.modules[f"wmr_fast.{command}"]  # the package's names are the functions
    monkeypatch.setattr(module, "run_sweep", interrupted)
    rc, _, err = _run(capsys, command, *SMALL, "--out", str(tmp_path / "o"))
    assert rc == 130
    assert err == (
        f"wmr-fast: interrupted; what it finished is in {tmp_path / 'o' / 'checkpoint'}; the "
        "same command with --resume goes on\n"
    )
