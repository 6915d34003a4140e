"""Bad plants get a ValueError or TypeError naming the argument and the value (issue 11): one by
one, then fuzzed with hypothesis as tests/test_bad_input.py fuzzes the rest."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import wmr_fast as w

K = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
P = [1.1, 0.8, 0.0]
REF = w.Reference.figure_eight(duration=2.0)  # 61 steps
NAN, INF = math.nan, math.inf

FUZZ = settings(
    max_examples=int(os.environ.get("WMR_FUZZ_EXAMPLES", "200")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    database=None,
)


def assert_rejects(f: Callable[[], Any], name: str, value: str | None = None) -> None:
    try:
        f()
    except (ValueError, TypeError) as exc:
        text = " ".join([str(exc), *getattr(exc, "__notes__", [])])
        assert name in text, f"message does not name {name!r}: {text!r}"
        if value is not None:
            assert value in text, f"message does not give the value {value!r}: {text!r}"
    except BaseException as exc:  # PanicException, OverflowError, ...
        pytest.fail(
            f"{type(exc).__module__}.{type(exc).__name__} instead of Value/TypeError: {exc}"
        )
    else:
        pytest.fail(f"no error for bad {name}")


PLANT_CASES: list[tuple[str, str | None, dict[str, Any]]] = [
    ("delay_steps", "-1", {"delay_steps": -1}),
    ("delay_steps", "1.5", {"delay_steps": 1.5}),
    ("delay_steps", "2.0", {"delay_steps": 2.0}),
    ("delay_steps", "True", {"delay_steps": True}),
    ("delay_steps", "'1'", {"delay_steps": "1"}),
    ("delay_steps", None, {"delay_steps": None}),
    ("delay_steps", "nan", {"delay_steps": NAN}),
    ("delay_steps", str(2**70), {"delay_steps": 2**70}),
    ("delay_steps", "-2", {"delay_steps": [0, 1, -2]}),
    ("delay_steps", "1.5", {"delay_steps": np.array([0.0, 1.5])}),
    ("delay_steps", "float64", {"delay_steps": np.array([0.0, 1.0])}),
    ("delay_steps", "bool", {"delay_steps": np.array([True, False])}),
    ("delay_steps", "(2, 2)", {"delay_steps": np.zeros((2, 2), dtype=int)}),
    ("delay_steps", "empty", {"delay_steps": np.zeros(0, dtype=int)}),
    ("delay_steps", None, {"delay_steps": [[0, 1], [2]]}),  # ragged
    ("wheel_base_scale", "0.0", {"wheel_base_scale": 0.0}),
    ("wheel_base_scale", "-1.0", {"wheel_base_scale": -1.0}),
    ("wheel_base_scale", "nan", {"wheel_base_scale": NAN}),
    ("wheel_base_scale", "inf", {"wheel_base_scale": INF}),
    ("wheel_base_scale", "True", {"wheel_base_scale": True}),
    ("wheel_base_scale", "'1'", {"wheel_base_scale": "1"}),
    ("wheel_base_scale", "complex", {"wheel_base_scale": 1 + 1j}),
    ("wheel_base_scale", "401 digits", {"wheel_base_scale": 10**400}),
    ("wheel_base_scale", "(2, 2)", {"wheel_base_scale": np.ones((2, 2))}),
    ("wheel_base_scale", "0.0", {"wheel_base_scale": [1.0, 0.0]}),
    ("wheel_scale", "(3,)", {"wheel_scale": (1.0, 1.0, 1.0)}),
    ("wheel_scale", "(2, 3)", {"wheel_scale": np.ones((2, 3))}),
    ("wheel_scale", "nan", {"wheel_scale": (1.0, NAN)}),
    ("wheel_scale", "0.0", {"wheel_scale": 0.0}),
    ("wheel_scale", "-0.5", {"wheel_scale": np.array([[1.0, 1.0], [1.0, -0.5]])}),
    ("wheel_scale", "'a'", {"wheel_scale": "a"}),
    # Per-rollout batches that differ.
    ("wheel_scale", "delay_steps 3", {"delay_steps": [0, 1, 2], "wheel_scale": np.ones((2, 2))}),
]


@pytest.mark.parametrize(
    ("name", "value", "kw"), PLANT_CASES, ids=[f"{c[0]}-{c[1]}" for c in PLANT_CASES]
)
def test_plant_rejects(name: str, value: str | None, kw: dict[str, Any]) -> None:
    assert_rejects(lambda: w.Plant(**kw), name, value)


SPREAD_CASES: list[tuple[str, dict[str, Any]]] = [
    ("delay_steps", {"delay_steps": (3, 1)}),
    ("delay_steps", {"delay_steps": (-1, 1)}),
    ("delay_steps", {"delay_steps": (0.5, 1)}),
    ("delay_steps", {"delay_steps": 1}),
    ("delay_steps", {"delay_steps": (1, 2, 3)}),
    ("delay_steps", {"delay_steps": "0:3"}),
    ("wheel_base_scale", {"wheel_base_scale": (1.05, 0.95)}),
    ("wheel_base_scale", {"wheel_base_scale": (0.0, 1.0)}),
    ("wheel_base_scale", {"wheel_base_scale": (1.0, INF)}),
    ("wheel_scale", {"wheel_scale": (1.1, 0.9)}),
    ("wheel_scale", {"wheel_scale": (NAN, 1.0)}),
    ("wheel_scale", {"wheel_scale": None}),
]


@pytest.mark.parametrize(("name", "kw"), SPREAD_CASES, ids=[str(c[1]) for c in SPREAD_CASES])
def test_plant_spread_rejects(name: str, kw: dict[str, Any]) -> None:
    assert_rejects(lambda: w.PlantSpread(**kw), name)


def test_reversed_spread_says_reversed() -> None:
    with pytest.raises(ValueError, match=r"wheel_base_scale: the spread is reversed \(lo 1.05"):
        w.PlantSpread(wheel_base_scale=(1.05, 0.95))


def test_simulate_rejects_plants_that_do_not_fit() -> None:
    assert_rejects(
        lambda: w.simulate(REF, K, P, plant=w.Plant(delay_steps=REF.steps)), "delay_steps", "got 61"
    )
    assert w.simulate(REF, K, P, plant=w.Plant(delay_steps=REF.steps - 1)).ise.shape == (1,)
    assert_rejects(lambda: w.simulate(REF, K, P, plant=w.Plant(delay_steps=[0, 1])), "plant")
    assert_rejects(lambda: w.simulate(REF, K, P, plant=w.PlantSpread()), "plant")
    assert_rejects(lambda: w.simulate(REF, K, P, plant=(1, 1.0, (1.0, 1.0))), "plant")  # type: ignore[arg-type]
    # One per rollout of a batch of 3 (broadcast from poses) is fine.
    r = w.simulate(REF, K, [P, P, P], plant=w.Plant(delay_steps=[0, 1, 2]))
    assert r.ise[0] != r.ise[2]


def test_plant_values_are_kept_read_only_and_compare_by_value() -> None:
    d = np.array([0, 1, 2])
    p = w.Plant(delay_steps=d, wheel_scale=1.01)
    d[0] = 5  # the caller's array is not the plant's
    assert p.table[0, 0] == 0 and p.wheel_scale == (1.01, 1.01)
    assert not p.table.flags.writeable
    with pytest.raises(ValueError):
        p.table[0, 0] = 1.0
    assert p == w.Plant(delay_steps=[0, 1, 2], wheel_scale=(1.01, 1.01))
    assert hash(p) == hash(w.Plant(delay_steps=[0, 1, 2], wheel_scale=(1.01, 1.01)))
    assert w.Plant() != w.Plant(delay_steps=1) and w.Plant().is_ideal
    assert w.Plant.from_table(p.table) == p and p.max_delay == 2 and len(p) == 3
    np.testing.assert_array_equal(
        w.Plant(np.int8(2), np.float32(1.5), [1, 2]).table, [[2.0, 1.5, 1.0, 2.0]]
    )


# --- hypothesis ----------------------------------------------------------------------------------

HOSTILE = st.one_of(
    st.sampled_from([0, -1, 1, 3, 59, 60, 2**63, True, 0.0, -0.0, 1.5, NAN, INF, -INF, 1e-300,
                     1e300, None, "1", b"x", (), [1.0], object(), complex(1, 1)]),
    st.integers(-(2**80), 2**80),
    st.floats(allow_nan=True, allow_infinity=True),
    hnp.arrays(
        st.sampled_from([np.float64, np.int64, np.int8, np.bool_, np.float32]),
        hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4),
    ),
)  # fmt: skip
VALID_DELAY = st.one_of(
    st.integers(0, 5), hnp.arrays(np.int64, st.just((3,)), elements=st.integers(0, 5))
)
VALID_BASE = st.one_of(
    st.floats(0.5, 2.0), hnp.arrays(np.float64, st.just((3,)), elements=st.floats(0.5, 2.0))
)
VALID_WHEELS = st.one_of(
    st.floats(0.5, 2.0),
    st.tuples(st.floats(0.5, 2.0), st.floats(0.5, 2.0)),
    hnp.arrays(np.float64, st.just((3, 2)), elements=st.floats(0.5, 2.0)),
)


def mostly(valid: st.SearchStrategy[Any], hostile: st.SearchStrategy[Any]) -> Any:
    return st.integers(0, 3).flatmap(lambda i: hostile if i == 3 else valid)


@FUZZ
@given(
    d=mostly(VALID_DELAY, HOSTILE),
    b=mostly(VALID_BASE, HOSTILE),
    s=mostly(VALID_WHEELS, HOSTILE),
    batch=st.sampled_from([1, 3]),
    robot=st.sampled_from([None, w.Robot.small()]),
)
def test_fuzz_plant_and_simulate(d: Any, b: Any, s: Any, batch: int, robot: Any) -> None:
    try:
        plant = w.Plant(delay_steps=d, wheel_base_scale=b, wheel_scale=s)
    except (ValueError, TypeError) as exc:
        assert str(exc)
        return
    except BaseException as exc:
        pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    t = plant.table
    assert t.dtype == np.float64 and t.ndim == 2 and t.shape[1] == 4 and t.flags.c_contiguous
    assert np.all(t[:, 0] >= 0) and np.all(t[:, 0] == np.round(t[:, 0]))
    assert np.all(np.isfinite(t[:, 1:])) and np.all(t[:, 1:] > 0)
    try:
        r = w.simulate(REF, K, [P] * batch, robot=robot, plant=plant)
    except (ValueError, TypeError) as exc:
        assert "plant" in str(exc) or "delay_steps" in str(exc), exc
        return
    except BaseException as exc:
        pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    assert not np.isnan(r.ise).any() and np.isfinite(r.final_error).all()
    assert np.all(r.diverged | np.isfinite(r.ise))


@FUZZ
@given(
    d=mostly(st.tuples(st.integers(0, 3), st.integers(3, 6)), HOSTILE),
    b=mostly(st.tuples(st.floats(0.5, 1.0), st.floats(1.0, 2.0)), HOSTILE),
    s=mostly(st.tuples(st.floats(0.5, 1.0), st.floats(1.0, 2.0)), HOSTILE),
    seed=st.integers(0, 2**64 - 1),
)
def test_fuzz_plant_spread(d: Any, b: Any, s: Any, seed: int) -> None:
    try:
        spread = w.PlantSpread(delay_steps=d, wheel_base_scale=b, wheel_scale=s)
    except (ValueError, TypeError) as exc:
        assert str(exc)
        return
    except BaseException as exc:
        pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    t = spread.draw(seed, 5)
    assert t.shape == (5, 4)
    lo, hi = spread.delay_steps
    assert np.all((t[:, 0] >= lo) & (t[:, 0] <= hi))
    ranges = (spread.wheel_base_scale, spread.wheel_scale, spread.wheel_scale)
    for col, (a, c) in enumerate(ranges, start=1):
        assert np.all((t[:, col] >= a) & (t[:, col] <= c))
