"""Your gains beside the peers (``wmr_fast.compare.against_peers``, ``wmr-fast compare``): the
same rows as tune's held-out table, each row its law's rollouts, and the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wmr_fast as w
from wmr_fast import _core, cli
from wmr_fast.compare import PEERS, against_peers
from wmr_fast.margins import margins_lines

REF = w.Reference.figure_eight(duration=8.0)
ROBOT = w.Robot.small()
SPREAD = w.PlantSpread(delay_steps=(0, 1), wheel_base_scale=(0.95, 1.05))


def test_the_rows_are_tune_s_held_out_table() -> None:
    r = w.tune(REF, robot=ROBOT, plant_spread=SPREAD, samples=8, budget=20,
               validation_samples=24, progress=False)  # fmt: skip
    rows = against_peers(REF, r.gains, name="tuned", robot=ROBOT, plant_spread=SPREAD,
                         samples=r.validation_samples, seed=r.validation_seed)  # fmt: skip
    mine = [r.table[0], *r.table[2:]]  # tune's table has the map's best cell second
    assert [x.name for x in rows] == [x.name for x in mine] == ["tuned"] + [p.name for p in PEERS]
    for a, b in zip(rows, mine, strict=True):
        assert a.as_dict() == b.as_dict()
        assert np.array_equal(a.ise, b.ise)


def test_your_row_is_simulate_on_the_scenarios() -> None:
    k = [[1.5, 0.0, 0.0], [0.0, 6.0, 8.0]]
    rows = against_peers(REF, k, robot=ROBOT, samples=32, seed=5)
    poses = _core.initial_poses(REF, (0.2, 0.2, 0.5), 5, 32)
    r = w.simulate(REF, k, poses, robot=ROBOT, seed=5)
    assert np.array_equal(rows[0].ise, r.ise)
    assert rows[0].converged_fraction == np.mean(r.converged)
    assert rows[0].ise_p95 == np.quantile(r.ise, 0.95)
    # A peer law as yours: its constants, no gains.
    rows = against_peers(REF, law=w.Law.ramsete(b=9.0, zeta=0.9), robot=ROBOT, samples=8)
    assert rows[0].law.b == 9.0 and rows[0].gains is None


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"gains": [1.0, 2.0]}, r"gains: the linear law needs \(2, 3\) gains, got shape \(2,\)"),
        ({"gains": "K"}, "gains: expected an array of real numbers"),
        ({"gains": None}, "gains: the linear law needs"),
        ({"gains": [[1, 0, 0], [0, 5, 5]], "law": "ramsete"}, "sets its own gains; give none"),
        ({"gains": [[1, 0, 0], [0, 5, 5]], "samples": 0}, "samples"),
        ({"gains": [[1, 0, 0], [0, 5, 5]], "threads": 0}, "threads"),
        ({"gains": [[1, 0, 0], [0, 5, math.nan]]}, "gains"),
    ],
)
def test_bad_input_names_the_argument(kw: dict, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        against_peers(REF, **kw)


def test_the_cli_prints_the_table_a_caution_and_the_margins(tmp_path: Path, capsys) -> None:
    # A weak k23: the peers bring more scenarios home, and the caution says which ranks first.
    argv = ["compare", "--duration", "8", "--samples", "16", "--k11", "2", "--k23", "0.3",
            "--out", str(tmp_path)]  # fmt: skip
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "yours: K = [[2, 0, 0], [0, 5, 0.3]], law linear" in out
    for name in ("yours", *(p.name for p in PEERS)):
        assert f"\n{name} " in out
    doc = json.loads((tmp_path / "compare.json").read_text())
    rows = against_peers(REF, [[2, 0, 0], [0, 5, 0.3]], robot=ROBOT, samples=16)
    assert [r["ise_p95"] for r in doc["table"]] == [r.ise_p95 for r in rows]
    assert "ranks ahead of yours" in out
    m = w.margins(REF, [[2, 0, 0], [0, 5, 0.3]], robot=ROBOT, samples=16, seed=0)
    assert doc["margins"]["every_scenario_converges"] == margins_lines(m)
    assert (tmp_path / "margins.png").stat().st_size > 10_000
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    assert cli.main(["compare", "--duration", "8", "--samples", "4", "--no-margins"]) == 0
    assert "margins" not in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--law", "ramsete", "--k11", "3"], "sets its own gains"),
        (["--gains", "1,2,3"], "gains"),
        (["--samples", "0"], "samples"),
        (["--delay", "0.04"], "a time?"),
        (["--samlpes", "4"], "did you mean --samples"),
    ],
)
def test_the_cli_s_bad_input_is_one_line(args: list[str], match: str, capsys) -> None:
    assert cli.main(["compare", "--duration", "4", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err, err


COMPARE_TOKENS = st.one_of(
    st.sampled_from(
        ["--gains", "--k11", "--k23", "--law", "--law-param", "--samples", "--seed", "--delay",
         "--wheel-base-scale", "--wheel-scale", "--pose-noise", "--slip", "--init-spread",
         "--margins", "--no-margins", "--v-max", "--reference", "--bogus"]
    ),
    st.sampled_from(["0", "-1", "nan", "inf", "1e400", "1,2,3,4,5,6", "[[1,0,0],[0,5,5]]",
                     "ramsete", "ltv", "lqr", "nonlinear", "scheduled", "b=3", "zeta=2", "q1=0",
                     "0:2", "40ms", "1.05:0.95", "circle", "x", "0.1,0.1,0.1", "2"]),
    st.text(max_size=6),
)  # fmt: skip


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(st.lists(COMPARE_TOKENS, max_size=6))
def test_fuzz_compare_flags(capsys: pytest.CaptureFixture[str], tokens: list[str]) -> None:
    """Any flags end in exit 0, or exit 2 with one line on stderr: never a traceback."""
    small = ["compare", "--samples", "2", "--duration", "0.5", "--threads", "1"]
    rc = cli.main([*small, *tokens, "--samples", "2"])
    err = capsys.readouterr().err
    assert rc in (0, 2), (rc, err)
    if rc == 2:
        assert err.startswith("wmr-fast: error:") and err.count("\n") == 1, err


def test_the_inputs_are_checked_as_a_sweep_checks_them() -> None:
    backward = w.Reference.from_waypoints([[0, 0, math.pi], [2, 0, math.pi]], v_max=0.3,
                                          a_max=0.5, reversed=True)  # fmt: skip
    with pytest.warns(w.GainSignWarning):
        against_peers(backward, [[1, 0, 0], [0, 5, 5]], samples=2)
    with pytest.warns(w.FeasibilityWarning):
        against_peers(REF, [[1, 0, 0], [0, 5, 5]], robot=w.Robot(0.16, v_max=0.1), samples=2)
    with pytest.warns(w.UnitWarning, match="degrees"):
        against_peers(REF, [[1, 0, 0], [0, 5, 5]], init_spread=(0.2, 0.2, 30.0), samples=2)
