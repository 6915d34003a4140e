"""Bad input gets a ValueError or TypeError that names the argument (issue 2 part 4, issue 6).

Never a ``pyo3_runtime.PanicException`` (a BaseException), an OverflowError, a crash or a silent
NaN. The first half lists the bad inputs one by one; the second half fuzzes every public
constructor and ``simulate`` with hypothesis.

"Names the argument": the name is in the message, or in the note pyo3 attaches to an argument it
could not convert (``while processing 'ts'``), which Python prints with the traceback.
"""

from __future__ import annotations

import math
import os
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import wmr_fast as w

K = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
P = [1.1, 0.8, 0.0]
REF = w.Reference.figure_eight(duration=3.0)
NAN, INF = math.nan, math.inf

# Heavier fuzzing: WMR_FUZZ_EXAMPLES=5000 python -m pytest tests/test_bad_input.py
FUZZ = settings(
    max_examples=int(os.environ.get("WMR_FUZZ_EXAMPLES", "200")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    database=None,
)


def text_of(exc: BaseException) -> str:
    return " ".join([str(exc), *getattr(exc, "__notes__", [])])


def assert_rejects(f: Callable[[], Any], name: str, kind: type = Exception) -> None:
    """`f()` raises ValueError/TypeError (of type `kind`), and the message names `name`."""
    try:
        f()
    except (ValueError, TypeError) as exc:
        assert isinstance(exc, kind), f"{type(exc).__name__} is not a {kind.__name__}: {exc}"
        assert name in text_of(exc), f"message does not name {name!r}: {text_of(exc)!r}"
    except BaseException as exc:  # PanicException, OverflowError, ...
        pytest.fail(
            f"{type(exc).__module__}.{type(exc).__name__} instead of Value/TypeError: {exc}"
        )
    else:
        pytest.fail(f"no error for bad {name}")


def sim(**kw: Any) -> w.SimulationResult:
    args: dict[str, Any] = {"reference": REF, "gains": K, "initial_poses": P}
    args.update(kw)
    return w.simulate(args.pop("reference"), args.pop("gains"), args.pop("initial_poses"), **args)


# ---------------------------------------------------------------------------------------------
# One by one.

SIMULATE_CASES: list[tuple[str, dict[str, Any]]] = [
    # wrong shapes
    ("gains", {"gains": np.zeros(5)}),
    ("gains", {"gains": np.zeros((3, 2))}),
    ("gains", {"gains": np.zeros((4, 3, 2))}),
    ("gains", {"gains": np.zeros((2, 3, 1))}),
    ("gains", {"gains": np.zeros(())}),
    ("gains", {"gains": 2.0}),
    ("gains", {"gains": [[1, 2, 3], [4, 5]]}),  # ragged
    ("initial_poses", {"initial_poses": [0.0, 0.0]}),
    ("initial_poses", {"initial_poses": np.zeros((4, 4))}),
    ("initial_poses", {"initial_poses": np.zeros((4, 3, 1))}),
    ("initial_poses", {"initial_poses": 0.0}),
    ("gains", {"gains": np.zeros((3, 2, 3)), "initial_poses": np.zeros((4, 3))}),
    # empty batches
    ("gains", {"gains": np.zeros((0, 2, 3))}),
    ("initial_poses", {"initial_poses": np.zeros((0, 3))}),
    # NaN / inf
    ("gains", {"gains": [[NAN, 0, 0], [0, 5, 5]]}),
    ("gains", {"gains": [[INF, 0, 0], [0, 5, 5]]}),
    ("gains", {"gains": np.array([K, [[0, 0, 0], [0, -INF, 0]]])}),
    ("initial_poses", {"initial_poses": [NAN, 0.0, 0.0]}),
    ("initial_poses", {"initial_poses": [[0, 0, 0], [0, 0, INF]]}),
    # wrong types and dtypes
    ("gains", {"gains": None}),
    ("gains", {"gains": "2 0 0 0 5 5"}),
    ("gains", {"gains": np.array([["a", "b", "c"], ["d", "e", "f"]])}),
    ("gains", {"gains": np.array(K, dtype=object)}),
    ("gains", {"gains": np.ones((2, 3), dtype=bool)}),
    ("gains", {"gains": np.ones((2, 3), dtype=complex)}),
    ("gains", {"gains": [[object()] * 3] * 2}),
    ("initial_poses", {"initial_poses": None}),
    ("initial_poses", {"initial_poses": np.array([True, False, True])}),
    ("initial_poses", {"initial_poses": ["1", "2", "3"]}),
    ("initial_poses", {"initial_poses": {"x": 1}}),
    ("reference", {"reference": None}),
    ("reference", {"reference": "figure_eight"}),
    ("robot", {"robot": "small"}),
    ("robot", {"robot": {"v_max": 1.0}}),
    # laws
    ("law", {"law": "pid"}),
    ("law", {"law": "Linear"}),
    ("law", {"law": ""}),
    ("law", {"law": 3}),
    ("law", {"law": None}),
    # threads
    ("threads", {"threads": 0}),
    ("threads", {"threads": -1}),
    ("threads", {"threads": 1.5}),
    ("threads", {"threads": 2.0}),
    ("threads", {"threads": "2"}),
    ("threads", {"threads": True}),
    ("threads", {"threads": 10**30}),
    ("threads", {"threads": 10**6}),  # would start (and keep) a million OS threads
    # other options
    ("record", {"record": "yes"}),
    ("record", {"record": None}),
    ("seed", {"seed": -1}),
    ("seed", {"seed": 2**64}),
    ("seed", {"seed": 1.5}),
    ("seed", {"seed": None}),
    ("criteria", {"criteria": {"window": 1.0}}),
    ("noise", {"noise": 0.1}),
]


@pytest.mark.parametrize(
    ("name", "kw"), SIMULATE_CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(SIMULATE_CASES)]
)
def test_simulate_rejects(name: str, kw: dict[str, Any]) -> None:
    assert_rejects(lambda: sim(**kw), name)


GAINS6 = np.array([[2.0, 0.0, 0.0, 0.0, 5.0, 5.0], [1.0, 0.0, 0.0, 0.0, 5.0, 2.0]])
POSES3 = np.array([[1.1, 0.8, 0.0], [1.0, 0.9, 0.2], [1.2, 0.7, -0.3]])
GRID_CASES: list[tuple[str, dict[str, Any]]] = [
    ("gains", {"gains": np.zeros((2, 5))}),
    ("gains", {"gains": np.zeros((0, 6))}),
    ("gains", {"gains": np.asfortranarray(np.tile(GAINS6, (3, 1))[:, :6])}),
    ("gains", {"gains": np.where(GAINS6 == 5.0, NAN, GAINS6)}),
    ("initial_poses", {"initial_poses": np.zeros((3, 2))}),
    ("initial_poses", {"initial_poses": np.zeros((0, 3))}),
    ("initial_poses", {"initial_poses": np.full((3, 3), INF)}),
    ("law", {"law": "pid"}),
    ("threads", {"threads": 0}),
    ("threads", {"threads": 10**6}),
    ("position_tol", {"position_tol": 0.0}),
    ("window", {"window": NAN}),
    ("divergence_bound", {"divergence_bound": -1.0}),
    ("lag_tau", {"lag_tau": -1.0}),
]


@pytest.mark.parametrize(
    ("name", "kw"), GRID_CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(GRID_CASES)]
)
def test_grid_stats_rejects(name: str, kw: dict[str, Any]) -> None:
    args: dict[str, Any] = {"gains": GAINS6, "initial_poses": POSES3, **kw}
    gains, poses = args.pop("gains"), args.pop("initial_poses")
    assert_rejects(lambda: w._core.grid_stats(REF, gains, poses, **args), name)


def test_record_too_large_is_refused_up_front() -> None:
    ref = w.Reference.figure_eight(ts=0.001, duration=1000.0)  # 1e6 steps
    big = np.broadcast_to(np.zeros(3), (10**6, 3))
    assert_rejects(lambda: w.simulate(ref, K, big, record=True), "record", w.TooLargeError)


CTOR_CASES: list[tuple[str, Callable[[], Any]]] = [
    ("ts", lambda: w.Reference.figure_eight(ts=0.0)),
    ("ts", lambda: w.Reference.figure_eight(ts=-0.033)),
    ("ts", lambda: w.Reference.figure_eight(ts=NAN)),
    ("ts", lambda: w.Reference.figure_eight(ts=INF)),
    ("ts", lambda: w.Reference.circle(ts=0.0)),
    ("ts", lambda: w.Reference.line(ts=-1.0)),
    ("ts", lambda: w.Reference.line(ts="0.1")),
    ("ts", lambda: w.Reference.line(ts=None)),
    ("ts", lambda: w.Reference.line(ts=10**400)),
    ("ts", lambda: w.Reference.line(ts=np.array([0.1, 0.2]))),
    ("duration", lambda: w.Reference.figure_eight(duration=0.0)),
    ("duration", lambda: w.Reference.figure_eight(duration=-3.0)),
    ("duration", lambda: w.Reference.figure_eight(duration=NAN)),
    ("duration", lambda: w.Reference.figure_eight(ts=0.1, duration=0.04)),  # N = 0: too short
    ("duration", lambda: w.Reference.figure_eight(ts=1e-9, duration=1e3)),  # 1e12 steps
    ("direction", lambda: w.Reference.figure_eight(direction=0)),
    ("direction", lambda: w.Reference.circle(direction=2)),
    ("direction", lambda: w.Reference.line(direction=-2)),
    ("direction", lambda: w.Reference.line(direction=1.0)),
    ("direction", lambda: w.Reference.line(direction="1")),
    ("direction", lambda: w.Reference.line(direction=2**70)),
    ("direction", lambda: w.Reference.from_samples([0, 1, 2], [0, 1, 2], [0, 0, 0], direction=0)),
    ("center", lambda: w.Reference.figure_eight(center=(NAN, 0.0))),
    ("center", lambda: w.Reference.figure_eight(center=(1.0, 2.0, 3.0))),
    ("center", lambda: w.Reference.figure_eight(center=None)),
    ("center", lambda: w.Reference.circle(center=(10**400, 0.0))),
    ("amplitude", lambda: w.Reference.figure_eight(amplitude=(0.0, 0.7))),
    ("amplitude", lambda: w.Reference.figure_eight(amplitude=(INF, 0.7))),
    ("amplitude", lambda: w.Reference.figure_eight(amplitude=(1e308, 1e308))),  # v_r overflows
    ("period", lambda: w.Reference.figure_eight(period=0.0)),
    ("period", lambda: w.Reference.figure_eight(period=1e-300)),  # w_r overflows
    ("period", lambda: w.Reference.circle(period=-1.0)),
    ("radius", lambda: w.Reference.circle(radius=0.0)),
    ("radius", lambda: w.Reference.circle(radius=-1.0)),
    ("radius", lambda: w.Reference.circle(radius=NAN)),
    ("speed", lambda: w.Reference.line(speed=-0.1)),
    ("speed", lambda: w.Reference.line(speed=INF)),
    ("speed", lambda: w.Reference.line(speed=1e308)),  # the positions overflow
    ("heading", lambda: w.Reference.line(heading=NAN)),
    ("start", lambda: w.Reference.line(start=(0.0, INF))),
    # from_samples
    ("t", lambda: w.Reference.from_samples([0, 1], [0, 1], [0, 0])),  # too short
    ("t", lambda: w.Reference.from_samples([], [], [])),
    ("t", lambda: w.Reference.from_samples([0, 1, 3], [0, 1, 2], [0, 0, 0])),  # not uniform
    ("t", lambda: w.Reference.from_samples([2, 1, 0], [0, 1, 2], [0, 0, 0])),  # decreasing
    ("t", lambda: w.Reference.from_samples([0, 0, 0], [0, 1, 2], [0, 0, 0])),  # ts = 0
    ("t", lambda: w.Reference.from_samples([0, NAN, 2], [0, 1, 2], [0, 0, 0])),
    ("t", lambda: w.Reference.from_samples(None, [0, 1, 2], [0, 0, 0])),
    ("t", lambda: w.Reference.from_samples(np.zeros((3, 2)), [0, 1, 2], [0, 0, 0])),
    ("t", lambda: w.Reference.from_samples(["0", "1", "2"], [0, 1, 2], [0, 0, 0])),
    ("t", lambda: w.Reference.from_samples(["a", "b", "c"], [0, 1, 2], [0, 0, 0])),
    ("t", lambda: w.Reference.from_samples(1.0, [0, 1, 2], [0, 0, 0])),
    ("x", lambda: w.Reference.from_samples([0, 1, 2], [0, 1], [0, 0, 0])),
    ("x", lambda: w.Reference.from_samples([0, 1, 2], [0, INF, 2], [0, 0, 0])),
    ("x", lambda: w.Reference.from_samples([0, 1, 2], np.array([object()] * 3), [0, 0, 0])),
    ("x", lambda: w.Reference.from_samples([0, 1, 2], np.array([True, False, True]), [0, 0, 0])),
    ("x", lambda: w.Reference.from_samples([0, 1, 2], [0, 1e308, -1e308], [0, 0, 0])),  # overflow
    ("y", lambda: w.Reference.from_samples([0, 1, 2], [0, 1, 2], [0, NAN, 0])),
    ("y", lambda: w.Reference.from_samples([0, 1, 2], [0, 1, 2], [0, 0, 0, 0])),
    ("theta", lambda: w.Reference.from_samples([0, 1, 2], [0, 1, 2], [0, 0, 0], theta=[0, 0])),
    ("theta", lambda: w.Reference.from_samples([0, 1, 2], [0, 1, 2], [0, 0, 0], [0, NAN, 0])),
    ("theta", lambda: w.Reference.from_samples([0, 1, 2], [0, 1, 2], [0, 0, 0], theta="abc")),
    # Robot
    ("wheel_base", lambda: w.Robot(wheel_base=0.0)),
    ("wheel_base", lambda: w.Robot(wheel_base=-0.16)),
    ("wheel_base", lambda: w.Robot(wheel_base=NAN)),
    ("wheel_base", lambda: w.Robot(wheel_base=INF)),
    ("wheel_base", lambda: w.Robot(wheel_base=None)),
    ("v_max", lambda: w.Robot(v_max=-1.0)),
    ("v_max", lambda: w.Robot(v_max=0.0)),
    ("v_max", lambda: w.Robot(v_max=NAN)),
    ("v_max", lambda: w.Robot(v_max="1")),
    ("v_max", lambda: w.Robot(v_max=10**400)),
    ("w_max", lambda: w.Robot(w_max=-INF)),
    ("w_max", lambda: w.Robot(w_max=NAN)),
    ("a_max", lambda: w.Robot(a_max=-1.0)),
    ("a_max", lambda: w.Robot(a_max=NAN)),
    ("wheel_speed_max", lambda: w.Robot(wheel_speed_max=0.0)),
    ("wheel_speed_max", lambda: w.Robot(wheel_speed_max=-0.22)),
    ("wheel_speed_max", lambda: w.Robot(wheel_speed_max=NAN)),
    ("wheel_radius", lambda: w.Robot.from_wheels(wheel_radius=0, wheel_speed_max=1, wheel_base=1)),
    (
        "wheel_speed_max",
        lambda: w.Robot.from_wheels(wheel_radius=1, wheel_speed_max=NAN, wheel_base=1),
    ),
    # Options
    ("zeta", lambda: w.Law("scheduled", zeta=NAN)),
    ("g", lambda: w.Law("nonlinear", g=-1.0)),
    ("g", lambda: w.Law("nonlinear", g=10**400)),
    ("position_tol", lambda: w.Criteria(position_tol=0.0)),
    ("heading_tol", lambda: w.Criteria(heading_tol=NAN)),
    ("window", lambda: w.Criteria(window=-1.0)),
    ("window", lambda: w.Criteria(window=10**400)),
    ("divergence_bound", lambda: w.Criteria(divergence_bound=INF)),
    ("pose_std", lambda: w.Noise(pose_std=(0.1, 0.1))),
    ("pose_std", lambda: w.Noise(pose_std=None)),
    ("pose_std", lambda: w.Noise(pose_std=(0.1, -0.1, 0.0))),
    ("slip_std", lambda: w.Noise(slip_std=NAN)),
    ("lag_tau", lambda: w.Noise(lag_tau=-0.1)),
]


@pytest.mark.parametrize(
    ("name", "f"), CTOR_CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(CTOR_CASES)]
)
def test_constructors_reject(name: str, f: Callable[[], Any]) -> None:
    assert_rejects(f, name)


def test_a_stop_without_heading_is_a_reference_stop_error() -> None:
    # A stop between moving samples (one at the start or the end holds its heading).
    assert_rejects(
        lambda: w.Reference.from_samples(range(7), [0, 1, 2, 2, 2, 3, 4], [0] * 7),
        "theta",
        w.ReferenceStopError,
    )


def test_unpickling_a_corrupt_reference_is_an_error() -> None:
    """A pickle from a colleague goes through Reference._from_state: bad state must not panic."""
    good = w.Reference.from_samples([0, 0.1, 0.2, 0.3], [0, 1, 2, 3.5], [0, 0, 0.1, 0.2])
    ctor, (kind, params, ts, direction, arrays, *_origin) = good.__reduce__()
    z = np.zeros(0)
    bad_states = [
        (kind, params, ts, direction, (z,) * 6),  # no samples
        (kind, params, ts, direction, (np.zeros(1),) * 6),  # no step
        (kind, params, ts, direction, (*arrays[:5], arrays[5][:2])),  # ragged
        (kind, params, 0.0, direction, arrays),
        (kind, params, NAN, direction, arrays),
        (kind, params, ts, 0.5, arrays),
        (kind, params, ts, direction, (*arrays[:4], np.full(4, NAN), arrays[5])),
        ("circle", [0.0], ts, direction, arrays),
        (kind, params, ts, direction, arrays, "{not json"),  # a corrupt origin
    ]
    for state in bad_states:
        try:
            ref = ctor(*state)
        except (ValueError, TypeError):
            continue
        except BaseException as exc:
            pytest.fail(f"{type(exc).__name__}: {exc}")
        # Accepted: then it must simulate without panicking or NaN metrics.
        check_simulation(lambda ref=ref: w.simulate(ref, K, [0.0, 0.0, 0.0]))
    assert pickle.loads(pickle.dumps(good)) == good


# ---------------------------------------------------------------------------------------------
# Array-likes that are fine.


def test_float32_views_and_lists_are_accepted_and_equal() -> None:
    rng = np.random.default_rng(3)
    # Values exact in float32, so the float64 reference run sees the very same numbers.
    gains64 = np.round(rng.uniform(0, 8, (6, 2, 3)) * 64) / 64
    poses64 = np.round((np.array(P) + rng.uniform(-0.2, 0.2, (6, 3))) * 1024) / 1024
    bigger_g = np.zeros((6, 2, 3, 2))
    bigger_g[..., 0] = gains64
    bigger_p = np.zeros((12, 3))
    bigger_p[::2] = poses64
    variants = [
        (gains64.astype(np.float32), poses64.astype(np.float32)),
        (gains64.tolist(), poses64.tolist()),
        (bigger_g[..., 0], bigger_p[::2]),  # non-contiguous views
        (np.asfortranarray(gains64), np.asfortranarray(poses64)),
        (gains64[::-1].copy()[::-1], poses64[::-1].copy()[::-1]),  # negative strides
    ]
    for g, p in variants[2:]:
        assert not g.flags.c_contiguous and not p.flags.c_contiguous
    want = w.simulate(REF, gains64, poses64, robot=w.Robot.small(), record=True)
    for g, p in variants:
        got = w.simulate(REF, g, p, robot=w.Robot.small(), record=True)
        for name in ("ise", "final_error", "settling_time", "saturated_fraction", "poses"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
    # Integer arrays are real numbers too.
    got = w.simulate(REF, np.array(K, dtype=np.int32), np.array([1, 1, 0], dtype=np.int16))
    np.testing.assert_array_equal(got.ise, w.simulate(REF, K, [1.0, 1.0, 0.0]).ise)


def test_reference_samples_accept_array_likes() -> None:
    t = np.linspace(0, 2, 21)
    x, y = np.cos(t), np.sin(2 * t)
    want = w.Reference.from_samples(t, x, y)
    for args in (
        (t.tolist(), x.tolist(), y.tolist()),
        (np.repeat(t, 2)[::2], np.repeat(x, 2)[::2], np.repeat(y, 2)[::2]),
    ):
        got = w.Reference.from_samples(*args)
        assert got == want
    f32 = w.Reference.from_samples(t.astype(np.float32), x.astype(np.float32), y.astype(np.float32))
    same = w.Reference.from_samples(
        t.astype(np.float32).astype(float),
        x.astype(np.float32).astype(float),
        y.astype(np.float32).astype(float),
    )
    assert f32 == same


# ---------------------------------------------------------------------------------------------
# Hypothesis: hostile values everywhere.


def check_simulation(f: Callable[[], w.SimulationResult]) -> None:
    """`f()` succeeds with no NaN metric (diverged or finite) or raises Value/TypeError."""
    try:
        r = f()
    except (ValueError, TypeError) as exc:
        assert str(exc), "an error must say what was wrong"
        _event(f"simulate: {type(exc).__name__}")
        return
    except BaseException as exc:  # PanicException is a BaseException
        pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    assert_sane(r)
    _event("simulate: ran, diverged" if r.diverged.any() else "simulate: ran")


def _event(label: str) -> None:
    # Only meaningful inside a hypothesis test (see --hypothesis-show-statistics).
    try:
        event(label)
    except Exception:
        pass


def assert_sane(r: w.SimulationResult) -> None:
    b = len(r)
    assert r.ise.shape == (b,) and r.final_error.shape == (b, 3)
    assert not np.isnan(r.ise).any(), "NaN ise"
    assert np.isfinite(r.final_error).all(), "non-finite final error"
    assert not np.isnan(r.settling_time).any(), "NaN settling time"
    assert np.all((r.saturated_fraction >= 0) & (r.saturated_fraction <= 1)), "bad fraction"
    assert np.all(r.diverged | np.isfinite(r.ise)), "infinite ise without a divergence flag"
    assert np.all(~(r.diverged & r.converged)), "diverged and converged"
    assert np.all(r.converged <= np.isfinite(r.settling_time))
    assert r.diverged.dtype == bool and r.converged.dtype == bool


def check_call(f: Callable[[], Any]) -> Any:
    """`f()` either returns or raises Value/TypeError; never anything else."""
    try:
        out = f()
    except (ValueError, TypeError) as exc:
        assert str(exc)
        _event(f"call: {type(exc).__name__}")
        return None
    except BaseException as exc:
        pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    _event("call: ok")
    return out


HOSTILE_FLOATS = st.one_of(
    st.sampled_from([0.0, -0.0, -1.0, NAN, INF, -INF, 1e308, -1e308, 5e-324, 1e-300, 1e300]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-10, 10),
)
HOSTILE_SCALARS = st.one_of(
    HOSTILE_FLOATS,
    st.integers(-(2**80), 2**80),
    st.sampled_from([None, "1", True, False, b"x", (), [1.0], object(), complex(1, 1)]),
    st.builds(np.float32, st.floats(-1e3, 1e3, width=32)),
)


def mostly(valid: st.SearchStrategy[Any], hostile: st.SearchStrategy[Any]) -> Any:
    """`valid` five times in six, else `hostile`: most calls then break one argument or two."""
    # (0, the simplest draw and the one hypothesis favours, is the valid side.)
    return st.integers(0, 5).flatmap(lambda i: hostile if i == 5 else valid)


DTYPES = st.sampled_from(
    [np.float64, np.float32, np.float16, np.int64, np.int8, np.uint8, np.bool_, np.complex128]
)


@st.composite
def hostile_arrays(draw: st.DrawFn, shapes: st.SearchStrategy[tuple[int, ...]]) -> Any:
    kind = draw(st.integers(0, 9))
    if kind == 0:
        return draw(HOSTILE_SCALARS)
    if kind == 1:
        return draw(st.sampled_from([np.array(["a", "b"]), np.array([object()]), "abc", None]))
    shape = draw(shapes)
    dtype = draw(DTYPES) if kind == 2 else np.float64
    elements = (
        HOSTILE_FLOATS if kind in (3, 4) else st.floats(-3, 3) if dtype == np.float64 else None
    )
    arr = draw(hnp.arrays(dtype, shape, elements=elements))
    if kind == 5:
        arr = arr.tolist()
    elif kind == 6 and np.ndim(arr) >= 1:
        arr = np.repeat(arr, 2, axis=0)[::2]  # a non-contiguous view
    elif kind == 7 and np.ndim(arr) >= 1 and np.size(arr) > 0:
        arr = arr.tolist()
        arr[0] = draw(HOSTILE_SCALARS)  # ragged or mistyped list
    return arr


GAIN_SHAPES = st.one_of(
    st.sampled_from([(2, 3), (1, 2, 3), (4, 2, 3), (0, 2, 3), (3, 2), (6,), (2, 3, 1), ()]),
    hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4),
)
POSE_SHAPES = st.one_of(
    st.sampled_from([(3,), (1, 3), (4, 3), (0, 3), (3, 1), (2,), (4, 3, 1), ()]),
    hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5),
)

SMALL_REFS = [
    w.Reference.figure_eight(duration=2.0),
    w.Reference.circle(duration=1.0, direction=-1),
    w.Reference.line(duration=1.0, speed=0.0),
    w.Reference.from_samples([0, 0.1, 0.2, 0.3], [0, 0.1, 0.2, 0.3], [0, 0, 0, 0]),
]


@st.composite
def robots(draw: st.DrawFn) -> Any:
    kind = draw(st.integers(0, 4))
    if kind == 0:
        return None
    if kind == 1:
        return w.Robot.small()
    if kind == 2:
        return draw(st.sampled_from(["small", 1.0, object()]))
    kw = {
        k: draw(mostly(st.one_of(st.floats(1e-3, 1e3), st.just(INF)), HOSTILE_SCALARS))
        for k in draw(
            st.sets(st.sampled_from(["wheel_base", "v_max", "w_max", "a_max", "wheel_speed_max"]))
        )
    }
    return check_call(lambda: w.Robot(**kw))


VALID_GAINS = hnp.arrays(
    np.float64, st.sampled_from([(2, 3), (1, 2, 3), (3, 2, 3)]), elements=st.floats(-20, 20)
)
VALID_POSES = hnp.arrays(
    np.float64, st.sampled_from([(3,), (1, 3), (3, 3)]), elements=st.floats(-3, 3)
)


@FUZZ
@given(
    ref=mostly(st.sampled_from(SMALL_REFS), st.sampled_from([None, "ref", 1.0, object()])),
    gains=mostly(VALID_GAINS, hostile_arrays(GAIN_SHAPES)),
    poses=mostly(VALID_POSES, hostile_arrays(POSE_SHAPES)),
    robot=mostly(st.sampled_from([None, w.Robot.small()]), robots()),
    law=mostly(
        st.builds(
            w.Law,
            st.sampled_from(["linear", "scheduled", "nonlinear"]),
            st.floats(0, 1e3),
            st.floats(0, 1e4),
        ),
        st.sampled_from(["pid", "", None, 3, b"linear", "LINEAR"]),
    ),
    record=mostly(st.booleans(), st.sampled_from([np.bool_(True), 1, "yes", None])),
    # Not every integer: each thread count the core accepts starts a pool it keeps.
    threads=mostly(
        st.sampled_from([None, 1, 2]),
        st.sampled_from([3, 0, -1, 1025, 10**6, 2**70, -(2**70), 1.0, "2", True]),
    ),
    seed=mostly(
        st.integers(0, 2**64 - 1), st.one_of(st.integers(-(2**70), 2**70), HOSTILE_SCALARS)
    ),
    noise=mostly(
        st.sampled_from([None, w.Noise(pose_std=(0.01, 0.01, 0.01), slip_std=0.1, lag_tau=0.05)]),
        st.sampled_from([0.1, "noise", (0.1, 0.1, 0.1)]),
    ),
)
def test_fuzz_simulate(ref, gains, poses, robot, law, record, threads, seed, noise) -> None:
    check_simulation(
        lambda: w.simulate(
            ref,
            gains,
            poses,
            robot=robot,
            law=law,
            record=record,
            threads=threads,
            seed=seed,
            noise=noise,
        )
    )


@FUZZ
@given(
    gains=hnp.arrays(
        np.float64,
        st.sampled_from([(2, 3), (3, 2, 3)]),
        elements=st.floats(-1e6, 1e6) | st.sampled_from([0.0, 1e12, -1e12, 1e300]),
    ),
    poses=hnp.arrays(np.float64, (3, 3), elements=st.floats(-1e3, 1e3) | st.just(1e300)),
    robot=robots(),
    law=st.sampled_from(["linear", "scheduled", "nonlinear"]),
    criteria=st.builds(
        w.Criteria,
        st.floats(1e-6, 1e3),
        st.floats(1e-6, 10.0),
        st.floats(0.0, 1e3),
        st.floats(1e-6, 1e300),
    ),
    noise=st.builds(
        w.Noise, st.tuples(*[st.floats(0, 1e3)] * 3), st.floats(0, 10.0), st.floats(0, 1e6)
    ),
    ref=st.sampled_from(SMALL_REFS),
)
def test_fuzz_simulate_valid_but_extreme(gains, poses, robot, law, criteria, noise, ref) -> None:
    """Valid arguments, extreme values: the metrics are never NaN, divergence is flagged."""
    if robot is None or isinstance(robot, w.Robot):
        check_simulation(
            lambda: w.simulate(
                ref, gains, poses, robot=robot, law=law, criteria=criteria, noise=noise, threads=1
            )
        )


def check_reference(f: Callable[[], w.Reference]) -> None:
    ref = check_call(f)
    if ref is None:
        return
    assert isinstance(ref, w.Reference)
    n = ref.steps
    assert n >= 1 and ref.ts > 0 and math.isfinite(ref.ts) and ref.direction in (1, -1)
    for name in ("t", "x", "y", "theta", "v", "w"):
        a = getattr(ref, name)
        assert a.shape == (n + 1,) and a.dtype == np.float64, name
        assert np.isfinite(a).all(), f"silent non-finite {name} in a reference"
    assert np.all((ref.theta > -np.pi - 1e-12) & (ref.theta <= np.pi + 1e-12))
    if n <= 2000:
        check_simulation(lambda: w.simulate(ref, K, [ref.x[0], ref.y[0], ref.theta[0]]))


STEP_SAFE = mostly(st.floats(1e-3, 10.0), HOSTILE_SCALARS)
PAIRS = st.one_of(
    st.tuples(HOSTILE_FLOATS, HOSTILE_FLOATS),
    HOSTILE_SCALARS,
    st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
)
DIRECTIONS = mostly(st.sampled_from([1, -1]), HOSTILE_SCALARS)


def _bounded(ts: Any, duration: Any) -> bool:
    """Keeps the fuzz fast: no more than 1e5 steps when both are valid numbers."""
    try:
        return not (float(ts) > 0 and float(duration) / float(ts) > 1e5)
    except (TypeError, ValueError, OverflowError, ZeroDivisionError):
        return True


@FUZZ
@given(
    ctor=st.sampled_from(["figure_eight", "circle", "line"]),
    ts=STEP_SAFE,
    duration=STEP_SAFE,
    a=mostly(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), PAIRS),
    b=mostly(st.tuples(st.floats(0.1, 5), st.floats(-5, 5)), st.one_of(PAIRS, HOSTILE_SCALARS)),
    c=mostly(st.floats(0.1, 100), HOSTILE_SCALARS),
    direction=DIRECTIONS,
    data=st.data(),
)
def test_fuzz_analytic_references(ctor, ts, duration, a, b, c, direction, data) -> None:
    if not _bounded(ts, duration):
        return
    kw = {"ts": ts, "duration": duration, "direction": direction}
    if ctor == "figure_eight":
        kw.update(center=a, amplitude=b, period=c)
    elif ctor == "circle":
        kw.update(
            center=a, radius=c, period=data.draw(mostly(st.floats(0.1, 100), HOSTILE_SCALARS))
        )
    else:
        kw.update(start=a, heading=c, speed=data.draw(mostly(st.floats(0, 3), HOSTILE_SCALARS)))
    drop = data.draw(st.sets(st.sampled_from(sorted(kw))))
    kw = {k: v for k, v in kw.items() if k not in drop}
    check_reference(lambda: getattr(w.Reference, ctor)(**kw))


SAMPLE_SHAPES = st.one_of(
    hnp.array_shapes(min_dims=1, max_dims=1, min_side=0, max_side=12),
    hnp.array_shapes(min_dims=0, max_dims=2, min_side=0, max_side=4),
)


@st.composite
def sample_sets(draw: st.DrawFn) -> tuple[Any, Any, Any, Any]:
    if draw(st.integers(0, 3)) < 3:
        n = draw(mostly(st.integers(3, 12), st.integers(0, 2)))
        ts = draw(mostly(st.floats(1e-3, 10.0), HOSTILE_FLOATS))
        with np.errstate(all="ignore"):
            t = np.arange(n) * ts + draw(st.floats(-100, 100))
        el = st.floats(-10, 10)
        x = draw(hnp.arrays(np.float64, n, elements=el))
        y = draw(hnp.arrays(np.float64, n, elements=el))
        theta = draw(st.one_of(st.none(), hnp.arrays(np.float64, n, elements=el)))
        for arr in (x, y, theta):
            if arr is not None and n and draw(st.integers(0, 5)) == 5:  # poison one sample
                arr[draw(st.integers(0, n - 1))] = draw(HOSTILE_FLOATS)
        return t, x, y, theta
    return tuple(draw(hostile_arrays(SAMPLE_SHAPES)) for _ in range(4))  # type: ignore[return-value]


@FUZZ
@given(
    samples=sample_sets(),
    direction=DIRECTIONS,
    with_arrays=st.booleans(),
    v=hostile_arrays(SAMPLE_SHAPES),
)
# Found by this fuzz in CI, 2026-12-21 (a Rust panic then): a log at rest whose derivatives
# overflow.
@example(
    samples=(np.arange(4.0), np.zeros(4), np.array([0.0, 0.0, 0.0, 1e308]), None),
    direction=1,
    with_arrays=False,
    v=np.array(["a", "b"]),
)
def test_fuzz_sampled_references(samples, direction, with_arrays, v) -> None:
    t, x, y, theta = samples
    check_reference(lambda: w.Reference.from_samples(t, x, y, theta=theta, direction=direction))
    if with_arrays:
        check_reference(lambda: w.Reference.from_arrays(t, x, y, theta, v, v))


@FUZZ
@given(
    kw=st.dictionaries(
        mostly(
            st.sampled_from(["wheel_base", "v_max", "w_max", "a_max", "wheel_speed_max"]),
            st.just("bogus"),
        ),
        mostly(st.one_of(st.floats(1e-3, 1e3), st.just(INF)), HOSTILE_SCALARS),
    )
)
def test_fuzz_robot(kw) -> None:
    robot = check_call(lambda: w.Robot(**kw))
    if robot is None:
        return
    assert robot.wheel_base > 0 and math.isfinite(robot.wheel_base)
    for lim in (robot.v_max, robot.w_max, robot.a_max, robot.wheel_speed_max):
        assert lim > 0  # NaN fails this too
    assert pickle.loads(pickle.dumps(robot)) == robot
    check_simulation(lambda: w.simulate(SMALL_REFS[0], K, P, robot=robot))


@FUZZ
@given(r=HOSTILE_SCALARS, s=HOSTILE_SCALARS, b=HOSTILE_SCALARS, a=HOSTILE_SCALARS)
def test_fuzz_robot_from_wheels(r, s, b, a) -> None:
    robot = check_call(
        lambda: w.Robot.from_wheels(wheel_radius=r, wheel_speed_max=s, wheel_base=b, a_max=a)
    )
    if robot is not None:
        check_simulation(lambda: w.simulate(SMALL_REFS[0], K, P, robot=robot))


@FUZZ
@given(
    name=HOSTILE_SCALARS | st.text(max_size=10),
    x=HOSTILE_SCALARS,
    y=HOSTILE_SCALARS,
    z=HOSTILE_SCALARS | st.tuples(HOSTILE_SCALARS, HOSTILE_SCALARS, HOSTILE_SCALARS),
)
def test_fuzz_options(name, x, y, z) -> None:
    check_call(lambda: w.Law(name, zeta=x, g=y))
    check_call(lambda: w.Criteria(position_tol=x, heading_tol=y, window=x, divergence_bound=y))
    check_call(lambda: w.Noise(pose_std=z, slip_std=x, lag_tau=y))


@pytest.mark.parametrize(
    ("call", "shown", "bad", "meant"),
    [
        (lambda: w.simulate(REF, K, P, robo=None), "simulate", "robo", "robot"),
        (lambda: w.sweep(REF, [1.0], [1.0], sample=8), "sweep", "sample", "samples"),
        (lambda: w.run_sweep(REF, [1.0], [1.0], sample=8), "run_sweep", "sample", "samples"),
        (lambda: w.tune(REF, budjet=10), "tune", "budjet", "budget"),
        (lambda: w.Plant(delay=1), "Plant", "delay", "delay_steps"),
        (lambda: w.PlantSpread(delay=(0, 1)), "PlantSpread", "delay", "delay_steps"),
        (lambda: w.Noise(pose=0.01), "Noise", "pose", "pose_std"),
        (lambda: w.Criteria(pos_tol=0.1), "Criteria", "pos_tol", "position_tol"),
        (lambda: w.Law("ramsete", zet=0.5), "Law", "zet", "zeta"),
        (lambda: w.Law.ramsete(B=2), "Law.ramsete", "B", "b"),
        (lambda: w.sampled_spectral_radius(REF, K, delay=1), "sampled_spectral_radius", "delay",
         "delay_steps"),
        (lambda: w.feasibility(REF, robt=None), "feasibility", "robt", "robot"),
    ],
)  # fmt: skip
def test_a_misspelt_keyword_names_the_one_meant(
    call: Callable[[], Any], shown: str, bad: str, meant: str
) -> None:
    with pytest.raises(TypeError) as info:
        call()
    want = f"{shown}() got an unexpected keyword argument {bad!r} (did you mean {meant}?)"
    assert str(info.value) == want


def test_keywords_that_are_right_or_far_off_keep_python_s_own_error() -> None:
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'qqq'$"):
        w.simulate(REF, K, P, qqq=1)
    with pytest.raises(TypeError, match="positional"):
        w.Plant(1, 2, 3, 4)  # type: ignore[call-arg]
    # A TypeError from the body (not the call's binding) is left as it is.
    with pytest.raises(TypeError, match="robot: expected a wmr_fast.Robot"):
        w.simulate(REF, K, P, robot="small")  # type: ignore[arg-type]
    plant = w.Plant(delay_steps=1)
    assert pickle.loads(pickle.dumps(plant)).delay_steps == 1
