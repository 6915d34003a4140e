"""Robust tuning: deterministic for a seed, the objective's order, one Rust call per generation,
the same result on a Dask cluster, a table on the held-out scenarios, clear errors, the CLI."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wmr_fast as w
from wmr_fast import _core, cli
from wmr_fast.compare import Row
from wmr_fast.maps import GAIN_NAMES
from wmr_fast.tune import TAIL, ahead_caution, objective, tail_ise, tune

REF = w.Reference.figure_eight(duration=8.0)
ROBOT = w.Robot.small()
SPREAD = w.PlantSpread(delay_steps=(0, 1), wheel_base_scale=(0.95, 1.05))
SMALL: dict[str, Any] = dict(
    robot=ROBOT, plant_spread=SPREAD, samples=8, budget=40, validation_samples=12, progress=False
)


def small_tune(**kw: Any) -> w.TuneResult:
    return tune(REF, **{**SMALL, **kw})


@pytest.fixture(scope="module")
def result() -> w.TuneResult:
    return small_tune()


def assert_same_result(a: w.TuneResult, b: w.TuneResult) -> None:
    np.testing.assert_array_equal(a.gains, b.gains)
    assert a.history == b.history
    assert [r.as_dict() for r in a.table] == [r.as_dict() for r in b.table]
    assert a.objective == b.objective


def test_same_seed_same_gains_and_no_global_random_state(result: w.TuneResult) -> None:
    # cma by default seeds and draws from NumPy's global generator: tune must neither read it
    # (another global state, the same gains) nor move it.
    np.random.seed(12345)  # noqa: NPY002
    before = np.random.get_state()  # noqa: NPY002
    again = small_tune()
    after = np.random.get_state()  # noqa: NPY002
    assert_same_result(result, again)
    np.testing.assert_array_equal(before[1], after[1])
    assert before[2] == after[2]
    other = small_tune(seed=3)
    assert not np.array_equal(other.gains, result.gains)
    assert other.validation_seed == 4


def test_result_shape_and_history(result: w.TuneResult) -> None:
    assert result.gains.shape == (2, 3) and result.law == w.Law("linear")
    assert result.params == GAIN_NAMES
    assert result.evaluations <= 40 and result.evaluations == result.history[-1].evaluations
    best = [g.best_so_far for g in result.history]
    assert best == sorted(best, reverse=True)  # never worse
    assert best[-1] == result.objective
    first, second = (g.evaluations for g in result.history[:2])
    assert second - first == first - 1  # the start rides along in the first generation
    assert [r.name for r in result.table] == [
        "tuned",
        "map best cell",
        "book scheduled",
        "LTV defaults",
        "RAMSETE defaults",
        "LQR",
    ]
    assert result.table[0].gains == result.gains.tolist()
    assert result.timings["total_s"] >= result.timings["search_s"] > 0
    json.dumps(result.as_dict())


def test_objective_puts_convergence_first_then_tail_ise_then_effort() -> None:
    s = 20
    k = int(np.ceil(TAIL * s))
    conv = np.ones((4, s), bool)
    conv[0, 0] = False  # one unconverged, the best ISE ...
    ise = np.full((4, s), 0.1)
    ise[0] = 1e-6
    ise[1] = 1e3  # ... loses to all converged with a huge ISE
    ise[2, :k] = 0.2  # a worse tail than row 3
    sat = np.zeros((4, s))
    f = objective(conv, ise, sat)
    assert f[0] > f[1] > f[2] > f[3]
    assert 1 < f[0] < 2 and 0 < f[3] < 1
    # the tail is the mean of the worst 10 %
    np.testing.assert_allclose(tail_ise(ise[2:3]), [0.2])
    # the effort breaks a tie only with a weight, and never beats convergence
    sat[3] = 1.0
    assert objective(conv, ise, sat)[3] == f[3]
    g = objective(conv, ise, sat, effort_weight=1.0)
    assert g[3] > g[2] and g[0] > g[3]
    # a diverged scenario: its ISE is inf, the share is 1 (below the next count)
    ise[3, 0] = np.inf
    conv[3, 0] = False
    h = objective(conv, ise, np.zeros((4, s)))
    assert h[3] == 2.0 and h[0] < h[3]


def test_one_rust_call_per_generation(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    real = _core.simulate

    def counting(*args: Any, **kw: Any) -> Any:
        if kw.get("grid"):
            calls.append(args[1].shape[0])
        return real(*args, **kw)

    monkeypatch.setattr(_core, "simulate", counting)
    r = small_tune()
    assert len(calls) == len(r.history)
    assert sum(calls) == r.evaluations
    assert len(set(calls[1:])) == 1 and calls[0] == calls[1] + 1  # the start rides the first


def test_budget_caps_the_evaluations() -> None:
    r = small_tune(budget=1)
    assert r.evaluations == 1 and len(r.history) == 1
    np.testing.assert_array_equal(r.gains, r.start)
    r = small_tune(budget=25)
    assert r.evaluations <= 25


def test_a_reference_driven_in_reverse_is_tuned_with_k22_negative() -> None:
    # Its lateral loop needs k22 v_r > 0 (wmr_fast._signs): the map starts at k22 = -5, and the
    # log-space search keeps the sign it starts from.
    back = w.Reference.circle(direction=-1, duration=8.0)
    r = tune(back, **{**SMALL, "plant_spread": None})
    assert r.start[1, 1] == -5.0 and r.gains[1, 1] < 0
    assert r.table[0].converged_fraction == 1.0
    # A start of either sign is taken and keeps it; zero cannot be searched in log space. Here
    # the sign is the wrong one (a forward path), and the one-gain search runs to its bound.
    fwd = small_tune(params=["k22"], start=[[1.0, 0.0, 0.0], [0.0, -3.0, 4.0]])
    assert -3.0 < fwd.gains[1, 1] < 0
    with pytest.raises(ValueError, match=r"start: k22 must be nonzero .* got 0"):
        small_tune(params=["k22"], start=[[1.0, 0.0, 0.0], [0.0, 0.0, 4.0]])


def test_params_and_start_choose_what_moves() -> None:
    start = [[1.0, 0.0, 0.0], [0.0, 5.0, 4.0]]
    r = small_tune(params=["k23", "k11"], start=start)
    np.testing.assert_array_equal(r.start, start)
    moved = r.gains != np.asarray(start)
    assert not moved[0, 1:].any() and not moved[1, :2].any()
    assert r.params == ("k23", "k11")


def test_dask_local_cluster_gives_the_same_result(result: w.TuneResult) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        got = small_tune(executor=client)
        law = small_tune(executor=client, law=w.Law.ramsete(), budget=14)
    assert_same_result(result, got)
    assert_same_result(small_tune(law=w.Law.ramsete(), budget=14), law)
    assert law.law.name == "ramsete"


def test_table_rows_are_the_held_out_scenarios(result: w.TuneResult) -> None:
    poses = _core.initial_poses(REF, (0.2, 0.2, 0.5), result.validation_seed, 12)
    plant = w.Plant.from_table(SPREAD.draw(result.validation_seed, 12))
    for row in result.table[:2]:
        direct = w.simulate(REF, row.gains, poses, robot=ROBOT, plant=plant)
        np.testing.assert_array_equal(direct.ise, row.ise)
        assert row.converged_fraction == direct.converged.mean()
        assert row.ise_p95 == np.quantile(direct.ise, 0.95)
        assert row.ise_median == np.median(direct.ise)
    for row in result.table[2:]:  # the laws that set their own gains
        direct = w.simulate(REF, np.zeros((2, 3)), poses, robot=ROBOT, plant=plant, law=row.law)
        np.testing.assert_array_equal(direct.ise, row.ise)
    # not the training scenarios
    train = _core.initial_poses(REF, (0.2, 0.2, 0.5), 0, 12)
    assert not np.array_equal(train, poses)


def _row(name: str, converged: float, p95: float, saturated: float = 0.0) -> Row:
    return Row(name, w.Law("linear"), None, converged, 0.0, p95 / 2, p95, saturated, 0.0,
               np.zeros(1))  # fmt: skip


def test_a_row_ahead_of_the_tuned_gains_on_held_out_scenarios_is_named() -> None:
    tuned = _row("tuned", 1021 / 1024, 0.303)
    # Behind: fewer converged, or as many with a larger p95.
    assert ahead_caution([tuned, _row("a", 0.9, 0.1), _row("b", 1021 / 1024, 0.31)], 1024) is None
    # Ahead by convergence, though its ISE is larger: a trade, with the counts.
    text = ahead_caution([tuned, _row("a", 0.9, 0.1), _row("map best cell", 1022 / 1024, 0.342)],
                         1024)  # fmt: skip
    assert text is not None and "'map best cell' ranks ahead" in text
    assert "1022 against 1021 of 1024" in text and "trade" in text
    # Ahead by ISE alone: no trade; the best of several ahead is named.
    text = ahead_caution([tuned, _row("b", 1021 / 1024, 0.30), _row("c", 1021 / 1024, 0.2)], 1024)
    assert text is not None and "'c' ranks ahead" in text and "trade" not in text
    # The effort weight ranks as the map does: p95 + W * saturated.
    rows = [_row("tuned", 1.0, 0.30, 0.1), _row("d", 1.0, 0.32, 0.0)]
    assert ahead_caution(rows, 1024) is None and ahead_caution(rows, 1024, 1.0) is not None


def test_tuned_is_no_worse_than_its_start_on_training() -> None:
    r = small_tune(budget=60)
    job_start = objective_of(r.start, r)
    assert r.objective <= job_start
    assert objective_of(r.gains, r) == r.objective


def objective_of(gains: Any, r: w.TuneResult) -> float:
    poses = _core.initial_poses(REF, (0.2, 0.2, 0.5), r.seed, r.samples)
    plant = w.Plant.from_table(SPREAD.draw(r.seed, r.samples))
    out = w.simulate(REF, gains, poses, robot=ROBOT, plant=plant, seed=r.seed)
    return float(objective(out.converged[None], out.ise[None], out.saturated_fraction[None])[0])


@pytest.mark.parametrize(
    ("kw", "err", "match"),
    [
        (dict(params=["k11", "k32"]), ValueError, r"params: unknown gain 'k32' \(did you mean"),
        (dict(params=["k11", "k11"]), ValueError, "params: 'k11' given twice"),
        (dict(params=[]), ValueError, "params: give at least one"),
        (dict(params="k11"), TypeError, "params: expected a list"),
        (dict(params=[11]), TypeError, "params: a name must be a str"),
        (dict(budget=0), ValueError, r"budget: must be >= 1 evaluation, got 0"),
        (dict(budget=-5), ValueError, "budget"),
        (dict(budget=2.5), TypeError, "budget: expected an int"),
        (dict(budget=True), TypeError, "budget"),
        (dict(samples=0), ValueError, "samples"),
        (dict(validation_samples=0), ValueError, "validation_samples"),
        (dict(law="nonlinear"), ValueError, "law: the 'nonlinear' law is not tunable"),
        (dict(law=w.Law.ramsete(), params=["b", "zta"]), ValueError, r"\(did you mean zeta\?\)"),
        (dict(law=w.Law.ramsete(), params=["k11"]), ValueError, "not a gain the 'ramsete'"),
        (dict(law=w.Law.ltv(q=(0.1, 0.1, np.inf))), ValueError, "law: q3 = inf must be within"),
        (dict(law=w.Law.ramsete(), start=np.ones((2, 3))), ValueError, "start: only for"),
        (dict(law="pid"), ValueError, "law"),
        (dict(init_spread=(0.1, -1.0, 0.0)), ValueError, "init_spread"),
        (dict(init_spread=(0.1, 0.1)), ValueError, "init_spread"),
        (dict(start=np.zeros(6)), ValueError, r"start: expected shape \(2, 3\)"),
        (dict(start=[[1, 0, 0], [0, 0, 5]]), ValueError, "start: k22 must be nonzero"),
        (dict(start=[[1, 0, np.nan], [0, 5, 5]]), ValueError, "start: must be finite"),
        (dict(effort_weight=-1.0), ValueError, "effort_weight"),
        (dict(threads=0), ValueError, "threads"),
        (dict(seed=-1), ValueError, "seed"),
        (dict(executor=object()), TypeError, "executor"),
        (dict(plant=w.Plant(delay_steps=1), plant_spread=SPREAD), ValueError, "plant_spread"),
    ],
)
def test_bad_input_names_the_argument(kw: dict[str, Any], err: type, match: str) -> None:
    with pytest.raises(err, match=match):
        small_tune(**kw)


def test_bad_reference_is_refused() -> None:
    with pytest.raises(TypeError, match="reference"):
        tune("figure-eight", samples=2, budget=1)  # type: ignore[arg-type]


@settings(max_examples=int(os.environ.get("WMR_FUZZ_EXAMPLES", "60")), deadline=None)
@given(
    params=st.lists(st.text(min_size=0, max_size=5), min_size=1, max_size=3),
    budget=st.one_of(st.integers(max_value=0), st.floats(allow_nan=True), st.none()),
)
def test_fuzzed_bad_arguments_raise_before_any_work(params: list[str], budget: Any) -> None:
    # Bad params or budget: a ValueError or TypeError naming one of them, before the map runs
    # (a map of this reference would take far longer than hypothesis' patience).
    if all(p in GAIN_NAMES for p in params) and len(set(params)) == len(params) and budget is None:
        return
    long = w.Reference.figure_eight()
    with pytest.raises((ValueError, TypeError), match="params|budget"):
        tune(long, params=params, budget=budget, samples=10**6)


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "wmr_fast", "tune", *args], capture_output=True, text=True
    )


def test_cli_writes_tuned_json_and_png(tmp_path: Path) -> None:
    cfg = tmp_path / "tune.toml"
    cfg.write_text('params = ["k11", "k22", "k23"]\nbudget = 30\nsamples = 8\n')
    r = run_cli("--config", str(cfg), "--duration", "8", "--delay", "1",
                "--wheel-base-scale", "0.95:1.05", "--validation-samples", "12",
                "--out", str(tmp_path / "o"))  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "o" / "tuned.json").read_text())
    assert doc["law"]["name"] == "linear" and np.asarray(doc["gains"]).shape == (2, 3)
    assert doc["params"] == ["k11", "k22", "k23"] and doc["evaluations"] <= 30
    assert doc["robot"]["wheel_base"] == 0.16
    assert doc["plant"] == {
        "kind": "spread", "delay_steps": [1, 1], "wheel_base_scale": [0.95, 1.05],
        "wheel_scale": [1.0, 1.0],
    }  # fmt: skip
    assert [row["name"] for row in doc["table"]][:3] == ["tuned", "map best cell", "book scheduled"]
    assert doc["history"] and doc["seed"] == 0 and doc["validation_seed"] == 1
    assert (tmp_path / "o" / "tune.png").stat().st_size > 10_000
    assert "K = [[" in r.stdout and "held-out" in r.stdout


def test_the_picture_s_subtitle_gives_the_limits_and_the_speed_as_the_map_s_does(
    result: w.TuneResult,
) -> None:
    """tune.png's subtitle: the reference with its peak speed and every limit of the robot, the
    wheel speed's included, worded as the sweep map's subtitle words them."""
    from wmr_fast.plot import map_subtitle, tune_figure

    sub = cli.tune.subtitle(REF, ROBOT, None, SPREAD)
    speed = float(np.abs(REF.v).max())
    assert f"|v_r| ≤ {speed:.3g} m/s" in sub and f"{speed:.3g}" == "0.328"
    robot = "robot L 0.16 m, v_max 0.495 m/s, w_max 6.19 rad/s, a_max 1 m/s², wheel ≤ 0.495 m/s"
    assert robot in sub
    ds = w.run_sweep(REF, [1.0, 2.0], [1.0, 2.0], samples=2, robot=ROBOT)
    map_ref, map_robot = map_subtitle(ds.attrs).split("\n")[0].split(" · ")[:2]
    assert map_robot == robot
    assert map_ref.endswith(", |v_r| ≤ 0.328 m/s)")
    assert sub.startswith(map_ref + " · " + robot)
    assert "\nrobots drawn per scenario: delay 0–1 steps, wheel base ×0.95–1.05" in sub
    assert "robot without limits" in cli.tune.subtitle(REF, None, None, None)
    texts = [t.get_text() for t in tune_figure(result, subtitle=sub).texts]
    assert sub in texts
    # The scenarios, worded as the map words them: a noisy tune says its noise.
    noise = dataclasses.asdict(w.Noise(pose_std=(0.01, 0.01, 0.005), slip_std=0.02))
    scen = {"init_spread": [0.2, 0.2, 0.5], "noise": noise, "seed": 3}
    last = cli.tune.subtitle(REF, ROBOT, None, SPREAD, scen).split("\n")[-1]
    assert last == ("initial errors within ±0.2 m, ±0.2 m, ±0.5 rad, noise pose_std "
                    "0.01,0.01,0.005, slip_std 0.02, seed 3")  # fmt: skip
    noisy = w.run_sweep(REF, [1.0, 2.0], [1.0, 2.0], samples=2, robot=ROBOT, seed=3,
                        noise=w.Noise(pose_std=(0.01, 0.01, 0.005), slip_std=0.02))  # fmt: skip
    assert map_subtitle(noisy.attrs).split("\n")[-1] == "2 scenarios per cell, " + last


def test_cli_tunes_a_peer_law_s_constants(tmp_path: Path) -> None:
    r = run_cli("--law", "ramsete", "--params", "b", "--budget", "8", "--samples", "4",
                "--duration", "6", "--validation-samples", "4", "--out", str(tmp_path))  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "tuned.json").read_text())
    assert doc["law"]["name"] == "ramsete" and doc["law"]["zeta"] == 0.7
    assert doc["params"] == ["b"] and doc["table"][0]["gains"] is None
    assert f"law ramsete: b={doc['law']['b']:.6g}, zeta=0.7" in r.stdout


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--budget", "0"], "budget: must be >= 1"),
        (["--law", "ramsete", "--params", "b,zta"], "did you mean zeta"),
        (["--law", "ramsetee"], "did you mean ramsete"),
        (["--params", "k11,k33"], "did you mean"),
        (["--budjet", "5"], "did you mean --budget"),
        (["--start", "1,2,3"], "start: expected 6 numbers"),
        (["--law", "nonlinear"], "not tunable"),
        (["--samples", "0"], "samples"),
    ],
)
def test_cli_bad_input_one_line_exit_2(tmp_path: Path, args: list[str], match: str) -> None:
    r = run_cli(*args, "--out", str(tmp_path))
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and match in r.stderr, r.stderr


def test_cli_config_typo_did_you_mean(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("budjet = 5\n")
    r = run_cli("--config", str(cfg), "--out", str(tmp_path))
    assert r.returncode == 2 and "did you mean budget" in r.stderr, r.stderr


def test_warns_when_the_tuned_gains_do_not_bring_every_scenario_home() -> None:
    slow = w.Robot(0.16, v_max=0.05, w_max=1.0, a_max=1.0)
    with pytest.warns(w.FeasibilityWarning):
        r = small_tune(robot=slow, budget=10)
    assert r.table[0].converged_fraction == 0.0
    # The cause first: the problem's infeasibility, said once and not as the map's.
    assert r.warnings[0].startswith("the reference needs more than the robot has: speed")
    assert r.warnings[1].startswith("no held-out scenario converged")
    assert not any(t.startswith("the starting map: the reference needs") for t in r.warnings)
    assert any(t.startswith("the starting map: no scenario converged") for t in r.warnings)


def test_a_peer_law_s_constants_are_tuned_one_call_per_candidate(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[tuple[str, float, float]] = []
    real = _core.simulate

    def counting(*args: Any, **kw: Any) -> Any:
        if kw.get("grid"):
            calls.append((kw["law"], kw["b"], kw["zeta"]))
        return real(*args, **kw)

    monkeypatch.setattr(_core, "simulate", counting)
    r = small_tune(law=w.Law.ramsete(), budget=20)
    assert len(calls) == r.evaluations  # the constants are per call
    assert calls[0] == ("ramsete", 2.0, 0.7)  # the start: the law as given
    assert r.params == ("b", "zeta") and r.law.name == "ramsete"
    assert r.table[0].law == r.law and r.table[0].gains is None
    np.testing.assert_array_equal(r.gains, np.zeros((2, 3)))
    assert (r.law.b, r.law.zeta) in [(b, z) for _, b, z in calls]
    monkeypatch.undo()
    again = small_tune(law=w.Law.ramsete(), budget=20)
    assert again.law == r.law and again.history == r.history
    only = small_tune(law=w.Law.ltv(), params=["q2"], budget=12)
    assert only.law.q[0] == 0.0625 and only.law.q[2] == 2.0 and only.law.r == (1.0, 2.0)


def test_a_result_on_the_search_s_bounds_is_named() -> None:
    from wmr_fast.tune import LINEAR_BOUND, LOG_BOUNDS, _LawSpace, _Space

    law_space = _LawSpace(w.Law.ramsete(), ("b", "zeta"))
    assert law_space.at_bounds(w.Law.ramsete(b=3.0, zeta=0.999)) == ["zeta = 0.999"]
    assert law_space.at_bounds(w.Law.ramsete(b=3.0, zeta=0.5)) == []
    gain_space = _Space(GAIN_NAMES, np.array([[1.0, 0, 0], [0, 5, 5]]))
    found = np.array([LOG_BOUNDS[1], 0.0, -LINEAR_BOUND, 0.5, 5.0, 5.0])
    assert gain_space.at_bounds(found) == ["k11 = 1000", "k13 = -1000"]


TUNE_FLAGS = st.sampled_from(
    ["--params", "--budget", "--start", "--effort-weight", "--samples", "--seed", "--law",
     "--validation-samples", "--init-spread", "--delay", "--wheel-base-scale", "--budjet",
     "--reference", "--v-max", "-x"]
)  # fmt: skip
TUNE_VALUES = st.sampled_from(
    ["0", "-1", "2", "3", "nan", "inf", "1e400", "0.5", "k11", "k11,k32", "k23,k23", "b,zeta",
     "q1,r2", "zeta,g", "linear", "ramsete", "ltv", "lqr", "scheduled", "nonlinear", "pid",
     "1,0,0,0,5,5", "1,0,0,0,0,5", "1,2,3", "0:1", "1:0", "0.95:1.05", "circle", "a"]
)  # fmt: skip
# Mostly flag-value pairs (so that many runs start), sometimes a stray token.
TUNE_ARGS = st.lists(
    st.one_of(st.tuples(TUNE_FLAGS, TUNE_VALUES), st.tuples(TUNE_VALUES)), max_size=4
).map(lambda pairs: [t for pair in pairs for t in pair])


@settings(
    max_examples=int(os.environ.get("WMR_FUZZ_EXAMPLES", "30")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(argv=TUNE_ARGS)
def test_fuzz_tune_flags(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    # Kept small (the fuzzed flags come after and may override): exit 0, or 2 and one line.
    small = ["--samples", "2", "--duration", "0.5", "--budget", "5", "--validation-samples", "2",
             "--threads", "1", "--out", str(tmp_path / "o")]  # fmt: skip
    try:
        rc = cli.main(["tune", *small, *argv])
    except SystemExit as exc:  # --help exits through argparse
        rc = int(exc.code or 0)
    err = capsys.readouterr().err
    assert rc in (0, 2), (rc, err)
    if rc == 2:
        assert err.startswith("wmr-fast: error:") and err.count("\n") == 1, err


def test_an_interrupted_search_resumes_to_the_same_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Killed after some generations (the state saved after each one here), a rerun with the
    checkpoint goes on from the last saved generation, not from the start, and gives the
    uninterrupted run's result to the bit; other inputs in the same folder start afresh."""
    t = sys.modules["wmr_fast.tune"]  # the package's ``tune`` is the function
    kw = dict(budget=120, checkpoint=str(tmp_path / "ck"))
    clean = small_tune(budget=120)
    monkeypatch.setattr(t, "STATE_INTERVAL", 0.0)
    saves = []
    real_save = t._SearchState.save

    def save_then_die(self: Any, values: dict[str, Any], *, last: bool) -> None:
        real_save(self, values, last=last)
        saves.append(values["evals"])
        if len(saves) == 4:
            raise KeyboardInterrupt

    monkeypatch.setattr(t._SearchState, "save", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        small_tune(**kw)
    monkeypatch.setattr(t._SearchState, "save", real_save)
    assert (tmp_path / "ck" / "search.pkl").is_file() and list(
        (tmp_path / "ck" / "map").glob("tile-*")
    )
    calls = []
    real_run = t._Space.run

    def counted(self: Any, *a: Any, **k: Any) -> Any:
        calls.append(1)
        return real_run(self, *a, **k)

    monkeypatch.setattr(t._Space, "run", counted)
    resumed = small_tune(**kw)
    assert_same_result(resumed, clean)
    assert len(calls) == len(clean.history) - 4  # the four saved generations are not re-run
    # Done: a rerun only reads it back; no resume, another seed: the search runs again.
    calls.clear()
    assert_same_result(small_tune(**kw), clean)
    assert not calls
    assert_same_result(small_tune(**kw, resume=False), clean)
    assert len(calls) == len(clean.history)
    # Other inputs: refused with resume, as a sweep's checkpoint is; afresh without it. Only
    # the search's inputs changed (the budget): the map's tiles are kept, the search reruns.
    with pytest.raises(ValueError, match="holds a different sweep"):
        small_tune(**kw, seed=3)
    other = small_tune(**kw, seed=3, resume=False)
    assert_same_result(other, small_tune(budget=120, seed=3))
    calls.clear()
    assert_same_result(small_tune(**{**kw, "budget": 60}, seed=3), small_tune(budget=60, seed=3))
    assert len(calls) > 0


def test_a_damaged_search_state_is_not_trusted(tmp_path: Path) -> None:
    ck = tmp_path / "ck"
    clean = small_tune(budget=60, checkpoint=str(ck))
    (ck / "search.pkl").write_bytes(b"not a pickle")
    assert_same_result(small_tune(budget=60, checkpoint=str(ck)), clean)


def test_cli_tune_killed_then_resumed_gives_the_clean_run_s_gains(tmp_path: Path) -> None:
    import signal
    import time

    def args(out: str) -> list[str]:
        return ["--params", "k11,k22,k23", "--budget", "600", "--samples", "8", "--duration",
                "8", "--validation-samples", "12", "--out", str(tmp_path / out)]  # fmt: skip

    clean = run_cli(*args("clean"))
    assert clean.returncode == 0, clean.stderr
    want = json.loads((tmp_path / "clean" / "tuned.json").read_text())
    assert (tmp_path / "clean" / "checkpoint" / "search.pkl").is_file()
    p = subprocess.Popen([sys.executable, "-m", "wmr_fast", "tune", *args("killed")],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    state = tmp_path / "killed" / "checkpoint" / "search.pkl"
    deadline = time.time() + 120
    while time.time() < deadline and not state.is_file() and p.poll() is None:
        time.sleep(0.01)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    again = run_cli(*args("killed"), "--resume")
    assert again.returncode == 0, again.stderr
    got = json.loads((tmp_path / "killed" / "tuned.json").read_text())
    assert got["gains"] == want["gains"] and got["history"] == want["history"]
    assert got["table"] == want["table"]
