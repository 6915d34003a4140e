"""The sampled loop's linear verdict under actuation delay (SPEC §9.4): the state augmented with
the FIFO of the last ``d`` command deviations, against the analytic bounds of SPEC §9 and an
independent NumPy construction of the augmented steps."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wmr_fast as w
from wmr_fast.cli import main

# The e1 channel e_{k+1} = e_k - k11 Ts e_{k-d} is stable iff k11 Ts < 2 sin(pi / (2 (2d + 1))).
SPEC_BOUNDS = {0: 2.0, 1: 1.0, 2: (math.sqrt(5.0) - 1.0) / 2.0, 3: 0.445}


def exact_bound(d: int) -> float:
    return 2.0 * math.sin(math.pi / (2.0 * (2 * d + 1)))


def line_gains(x: float, ts: float) -> np.ndarray:
    # (e2, e3) is decoupled from e1 on a straight line and stable for these gains at any d <= 3.
    return np.array([[x / ts, 0.0, 0.0], [0.0, 1.0, 1.0]])


@pytest.mark.parametrize("d", [0, 1, 2, 3])
def test_crossing_on_a_line_is_the_analytic_bound(d: int) -> None:
    ref = w.Reference.line(ts=0.1, duration=20.0, heading=0.3, speed=0.4)
    exact = exact_bound(d)
    assert exact == pytest.approx(SPEC_BOUNDS[d], abs=1e-3)

    def rho(x: float) -> float:
        return w.sampled_spectral_radius(line_gains(x, ref.ts), ref, delay_steps=d)

    lo, hi = 0.5 * exact, 1.5 * exact
    assert rho(lo) < 1.0 < rho(hi)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(mid) < 1.0 else (lo, mid)
    assert lo == pytest.approx(exact, rel=1e-6), (d, lo, exact)


# --- an independent NumPy construction ---------------------------------------------------------


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def sinc(z: float) -> float:
    return 1.0 - z * z / 6.0 if abs(z) < 1e-4 else math.sin(z) / z


def next_error(ref: w.Reference, k: int, e: np.ndarray, u: np.ndarray) -> np.ndarray:
    """SPEC §7's step from error ``e`` at sample ``k`` under the input ``u = (v, w)``."""
    th = ref.theta[k] - e[2]
    c, s = math.cos(th), math.sin(th)
    x = ref.x[k] - (c * e[0] - s * e[1])
    y = ref.y[k] - (s * e[0] + c * e[1])
    v, om = u
    half = 0.5 * om * ref.ts
    arc = v * ref.ts * sinc(half)
    x, y, th = x + arc * math.cos(th + half), y + arc * math.sin(th + half), th + om * ref.ts
    dx, dy = ref.x[k + 1] - x, ref.y[k + 1] - y
    c, s = math.cos(th), math.sin(th)
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap(ref.theta[k + 1] - th)])


def augmented_step(ref: w.Reference, k: int, gain: np.ndarray, d: int, h: float = 1e-6):
    """``M_k`` by central differences: ``d e'/d e`` and ``d e'/d u`` at the feedforward, the
    linear law's ``G = K`` into the FIFO, the FIFO shifted."""
    u0 = np.array([ref.v[k], ref.w[k]])
    de = np.column_stack(
        [
            (next_error(ref, k, h * ei, u0) - next_error(ref, k, -h * ei, u0)) / (2 * h)
            for ei in np.eye(3)
        ]
    )
    zero = np.zeros(3)
    du = np.column_stack(
        [
            (next_error(ref, k, zero, u0 + h * ui) - next_error(ref, k, zero, u0 - h * ui))
            / (2 * h)
            for ui in np.eye(2)
        ]
    )
    if d == 0:
        return de + du @ gain
    n = 3 + 2 * d
    m = np.zeros((n, n))
    m[:3, :3] = de
    m[:3, n - 2 :] = du  # the oldest command, computed d steps ago
    m[3:5, :3] = gain
    for i in range(5, n):
        m[i, i - 2] = 1.0
    return m


@pytest.mark.parametrize("d", [0, 1, 2, 3])
def test_augmented_steps_and_radius_match_an_independent_numpy_construction(d: int) -> None:
    ref = w.Reference.figure_eight(duration=3.0)
    k = np.array([[4.0, 0.4, -0.3], [0.2, 5.0, 3.0]])
    jac = w.step_jacobians(k, ref, delay_steps=d)
    n = 3 + 2 * d
    assert jac.shape == (ref.steps, n, n)
    p = np.eye(n)
    for i in range(ref.steps):
        m = augmented_step(ref, i, k, d)
        np.testing.assert_allclose(jac[i], m, rtol=0, atol=1e-8)
        p = m @ p
    want = np.abs(np.linalg.eigvals(p)).max()
    got = w.sampled_spectral_radius(k, ref, delay_steps=d)
    assert got == pytest.approx(want, rel=1e-6)
    # Exactly the radius of the core's own augmented steps.
    q = np.eye(n)
    for m in jac:
        q = m @ q
    assert got == pytest.approx(np.abs(np.linalg.eigvals(q)).max(), rel=1e-10)


def test_delay_zero_is_the_plain_loop_to_the_bit() -> None:
    ref = w.Reference.figure_eight()
    k = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
    np.testing.assert_array_equal(w.step_jacobians(k, ref, delay_steps=0), w.step_jacobians(k, ref))
    assert w.sampled_spectral_radius(k, ref, delay_steps=0) == w.sampled_spectral_radius(k, ref)


def test_linear_map_takes_the_delay_and_moves_the_sampled_boundary() -> None:
    ref = w.Reference.figure_eight()
    k11 = np.array([0.5, 1.3, 1.8]) / ref.ts  # k11 Ts
    rows = np.zeros((3, 6))
    rows[:, 0], rows[:, 4], rows[:, 5] = k11, 5.0, 5.0
    plain = w.linear_map(ref, rows)
    one = w.linear_map(ref, rows, delay_steps=1)
    for i, row in enumerate(rows):
        assert one["sampled_spectral_radius"][i] == w.sampled_spectral_radius(
            row.reshape(2, 3), ref, delay_steps=1
        )
    for key in ("frozen_max_real", "paper_ok", "floquet_radius"):
        np.testing.assert_array_equal(one[key], plain[key])
    assert list(plain["sampled_spectral_radius"] < 1) == [True, True, True]
    assert list(one["sampled_spectral_radius"] < 1) == [True, False, False]


BAD_DELAYS = [-1, 1.5, 2.0, "1", True, None, 10**30]


@pytest.mark.parametrize("delay", BAD_DELAYS + ["steps"])
def test_bad_delay_is_a_value_error_naming_it(delay: object) -> None:
    ref = w.Reference.line(duration=2.0)
    if delay == "steps":
        delay = ref.steps
    k = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]
    calls = [
        lambda: w.sampled_spectral_radius(k, ref, delay_steps=delay),
        lambda: w.step_jacobians(k, ref, delay_steps=delay),
        lambda: w.linear_map(ref, np.ravel(k)[None, :], delay_steps=delay),
    ]
    for call in calls:
        with pytest.raises(ValueError, match="delay_steps") as exc:
            call()
        assert repr(delay) in str(exc.value) or str(delay) in str(exc.value)
    assert w.sampled_spectral_radius(k, ref, delay_steps=ref.steps - 1) > 0
    assert w.sampled_spectral_radius(k, ref, delay_steps=np.int64(2)) > 0


def test_cli_analyze_takes_the_delay(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", "--k11", "40", "--delay", "1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    ref = w.Reference.figure_eight()
    k = [[40.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
    assert r["delay_steps"] == 1
    assert r["sampled_spectral_radius"] == w.sampled_spectral_radius(k, ref, delay_steps=1) > 1
    assert main(["analyze", "--k11", "40", "--delay", "1"]) == 0
    out = capsys.readouterr().out
    assert "with 1 step of delay" in out and "UNSTABLE" in out
    assert main(["analyze", "--k11", "40"]) == 0
    assert "delay" not in capsys.readouterr().out
    # A latency with its unit: round(latency / Ts) steps, as the plant options take it.
    assert main(["analyze", "--k11", "40", "--delay", "33ms", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["delay_steps"] == 1
    for bad in (["--delay", "-1"], ["--delay", "909"], ["--delay", "x"], ["--delay", "0:2"],
                ["--delay", "30s"]):  # fmt: skip
        assert main(["analyze", *bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("wmr-fast: error:")
        assert "delay" in err


# --- the verdict against the delayed plant itself ----------------------------------------------


def delayed_plant(ref: w.Reference, gains: np.ndarray, e0: np.ndarray, d: int) -> np.ndarray:
    """SPEC §9 with limits off and no mismatch, in plain Python: the linear law, wheel commands
    into a FIFO, the robot driving the ones computed ``d`` steps earlier (rest before), the exact
    arc. Returns ``|e_k|`` per sample."""
    k = np.asarray(gains, dtype=float).reshape(2, 3)
    half_l = 0.08
    th = ref.theta[0] - e0[2]
    c, s = math.cos(th), math.sin(th)
    q = [ref.x[0] - (c * e0[0] - s * e0[1]), ref.y[0] - (s * e0[0] + c * e0[1]), th]
    fifo: list[tuple[float, float]] = []
    norms = []
    for i in range(ref.steps + 1):
        dx, dy = ref.x[i] - q[0], ref.y[i] - q[1]
        c, s = math.cos(q[2]), math.sin(q[2])
        e = np.array([c * dx + s * dy, -s * dx + c * dy, wrap(ref.theta[i] - q[2])])
        norms.append(float(np.linalg.norm(e)))
        if i == ref.steps or norms[-1] > 10.0:
            break
        v = ref.v[i] * math.cos(e[2]) + k[0] @ e
        om = ref.w[i] + k[1] @ e
        fifo.append((v + om * half_l, v - om * half_l))
        vr, vl = fifo[i - d] if i >= d else (0.0, 0.0)
        v, om = 0.5 * (vr + vl), (vr - vl) / (2 * half_l)
        half = 0.5 * om * ref.ts
        arc = v * ref.ts * sinc(half)
        q = [
            q[0] + arc * math.cos(q[2] + half),
            q[1] + arc * math.sin(q[2] + half),
            q[2] + om * ref.ts,
        ]
    return np.array(norms)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_the_delayed_plant_converges_inside_the_bound_and_grows_beyond(d: int) -> None:
    ref = w.Reference.line(ts=0.1, duration=60.0, heading=0.3, speed=0.4)
    e0 = np.array([0.02, 0.01, 0.01])
    for factor, stable in ((0.9, True), (1.1, False)):
        gains = line_gains(factor * exact_bound(d), ref.ts)
        rho = w.sampled_spectral_radius(gains, ref, delay_steps=d)
        assert (rho < 1.0) == stable
        e = delayed_plant(ref, gains, e0, d)
        if stable:
            assert e[-1] < 1e-3 * e.max(), (d, factor, e[-1], e.max())
        else:
            assert e[-1] > 10 * e[: 5 * (d + 1)].max(), (d, factor, e[-1])


def test_on_the_figure_eight_one_step_of_delay_breaks_what_the_radius_says() -> None:
    ref = w.Reference.figure_eight()
    e0 = np.array([0.02, 0.02, 0.02])
    cases = [(1.3, 0, True), (1.3, 1, False), (0.5, 1, True), (0.5, 2, True), (0.5, 3, False)]
    for x, d, stable in cases:
        gains = np.array([[x / ref.ts, 0.0, 0.0], [0.0, 5.0, 5.0]])
        rho = w.sampled_spectral_radius(gains, ref, delay_steps=d)
        assert (rho < 1.0) == stable, (x, d, rho)
        e = delayed_plant(ref, gains, e0, d)
        # The delayed feedforward leaves a small forced error; an unstable loop leaves the bound.
        if stable:
            assert len(e) == ref.steps + 1 and e[-100:].max() < 0.05, (x, d, e[-100:].max())
        else:
            assert e[-1] > 1.0, (x, d, e[-1])


@settings(max_examples=150, deadline=None, database=None)
@given(
    delay=st.one_of(
        st.integers(-5, 40),
        st.integers(-(2**80), 2**80),
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from(
            [None, "1", True, False, b"x", (), [1], object(), np.int8(3), np.uint64(7)]
        ),
    ),
    k11=st.floats(-1e3, 1e3),
    law=st.sampled_from(["linear", "scheduled", "nonlinear"]),
)
def test_fuzz_delay_steps(delay: object, k11: float, law: str) -> None:
    ref = w.Reference.line(duration=1.0)  # 30 steps
    k = [[k11, 0.0, 0.0], [0.0, 5.0, 5.0]]
    try:
        rho = w.sampled_spectral_radius(k, ref, law=law, delay_steps=delay)  # type: ignore[arg-type]
    except ValueError as exc:
        assert str(exc).startswith("delay_steps:"), exc
        return
    assert isinstance(delay, (int, np.integer)) and not isinstance(delay, bool)
    assert 0 <= int(delay) < ref.steps
    assert rho >= 0.0 or math.isnan(rho)
    jac = w.step_jacobians(k, ref, law=law, delay_steps=delay)  # type: ignore[arg-type]
    assert jac.shape == (ref.steps, 3 + 2 * int(delay), 3 + 2 * int(delay))
