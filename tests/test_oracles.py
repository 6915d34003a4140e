"""The engine's numbers against oracles written here, from SPEC.md alone.

* scipy's ``solve_ivp`` (DOP853, tight tolerances) integrates the unicycle under each step's held
  input, replaying the ``inputs`` that ``simulate(record=True)`` reports: the recorded poses must be
  the exact arcs of those inputs (SPEC §1, §7).
* ``spec_loop`` is a plain NumPy transcription of SPEC §7 (error, ISE, law, §6 saturation and
  acceleration limit, exact arc, wrap) with the metrics as ``wmr_fast.Criteria`` documents them.
* ``numpy.gradient`` gives the derivative rule of ``Reference.from_samples`` (SPEC §2).

No expected number is hard-coded except analytic facts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from spec import BOOK_K, REVERSE_K, sinc, wrap

import wmr_fast as w


@dataclass
class Metrics:
    ise: np.ndarray
    final_error: np.ndarray
    diverged: np.ndarray
    converged: np.ndarray
    settling_time: np.ndarray
    saturated_fraction: np.ndarray
    poses: np.ndarray
    inputs: np.ndarray


def spec_loop(
    ref: w.Reference,
    gains: np.ndarray,
    poses: np.ndarray,
    robot: w.Robot | None = None,
    law: w.Law | None = None,
    criteria: w.Criteria | None = None,
) -> Metrics:
    """SPEC §7, vectorised over the batch: gains (B, 2, 3), poses (B, 3)."""
    law = law or w.Law()
    crit = criteria or w.Criteria()
    if robot is None:  # robot=None means no limits
        wheel_base, v_max, w_max, a_max, wheel_max = 0.16, math.inf, math.inf, math.inf, math.inf
    else:
        wheel_base, v_max, w_max, a_max = robot.wheel_base, robot.v_max, robot.w_max, robot.a_max
        wheel_max = robot.wheel_speed_max
    ts, n = ref.ts, ref.steps
    xr, yr, thr, vr_, wr_ = ref.x, ref.y, ref.theta, ref.v, ref.w
    k = np.asarray(gains, dtype=np.float64).reshape(-1, 6)
    q = np.array(poses, dtype=np.float64).reshape(-1, 3)
    b = q.shape[0]
    prev = np.zeros((b, 2))  # wheel commands start at rest (SPEC §6.3)
    ise = np.zeros(b)
    saturated = np.zeros(b, dtype=np.int64)
    last_violation = np.full(b, -1)
    diverged = np.zeros(b, dtype=bool)
    final = np.zeros((b, 3))
    rec_poses = np.full((b, n + 1, 3), np.nan)
    rec_inputs = np.full((b, n, 2), np.nan)
    rec_poses[:, 0] = q
    dv_max = a_max * ts
    for j in range(n + 1):
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        dx, dy = xr[j] - q[:, 0], yr[j] - q[:, 1]
        e1 = c * dx + s * dy
        e2 = -s * dx + c * dy
        e3 = wrap(thr[j] - q[:, 2])
        # Criteria: diverged once the position error passes the bound or is not finite.
        assert np.all(np.hypot(e1, e2) <= crit.divergence_bound), "oracle case diverged"
        final = np.stack([e1, e2, e3], axis=1)
        bad = (np.hypot(e1, e2) > crit.position_tol) | (np.abs(e3) > crit.heading_tol)
        last_violation[bad] = j
        if j == n:
            break
        ise += ts * (e1 * e1 + e2 * e2 + e3 * e3)
        vr, wr = vr_[j], wr_[j]
        if law.name == "linear":
            v = vr * np.cos(e3) + k[:, 0] * e1 + k[:, 1] * e2 + k[:, 2] * e3
            om = wr + k[:, 3] * e1 + k[:, 4] * e2 + k[:, 5] * e3
        elif law.name == "scheduled":
            k1 = 2.0 * law.zeta * np.sqrt(wr * wr + law.g * vr * vr)
            v = vr * np.cos(e3) + k1 * e1
            om = wr + law.g * vr * e2 + k1 * e3
        else:
            v = vr * np.cos(e3) + k[:, 0] * e1
            om = wr + law.g * vr * sinc(e3) * e2 + k[:, 5] * e3
        # §6.1, §9.2: one curvature-preserving saturation for every speed limit.
        sigma = np.maximum(1.0, np.maximum(np.abs(v) / v_max, np.abs(om) / w_max))
        sigma = np.maximum(sigma, (np.abs(v) + np.abs(om) * wheel_base / 2.0) / wheel_max)
        limited = sigma > 1.0
        v, om = v / sigma, om / sigma
        # §6.2: wheel speeds, then the acceleration limit per wheel against its last command.
        wheels = np.stack([v + om * wheel_base / 2.0, v - om * wheel_base / 2.0], axis=1)
        dv = wheels - prev
        over = np.abs(dv) > dv_max
        with np.errstate(invalid="ignore"):
            wheels = np.where(over, prev + np.sign(dv) * dv_max, wheels)
        limited |= over.any(axis=1)
        prev = wheels
        # §6.3: the body speeds the robot moves with.
        v = (wheels[:, 0] + wheels[:, 1]) / 2.0
        om = (wheels[:, 0] - wheels[:, 1]) / wheel_base
        saturated += limited
        rec_inputs[:, j] = np.stack([v, om], axis=1)
        # Exact arc of the zero-order hold.
        half = om * ts / 2.0
        arc = v * ts * sinc(half)
        phi = q[:, 2] + half
        q = np.stack(
            [q[:, 0] + arc * np.cos(phi), q[:, 1] + arc * np.sin(phi), wrap(q[:, 2] + om * ts)],
            axis=1,
        )
        rec_poses[:, j + 1] = q
    # Settling: the time after which every sample stays within tolerance.
    settling = np.where(
        last_violation < 0, 0.0, np.where(last_violation == n, np.inf, (last_violation + 1) * ts)
    )
    # Converged: every sample of the last `window` seconds (t_N - t_k <= window) within tolerance.
    window_samples = min(n, math.floor(crit.window / ts + 1e-9))
    converged = ~diverged & (last_violation < n - window_samples)
    return Metrics(
        ise=ise,
        final_error=final,
        diverged=diverged,
        converged=converged,
        settling_time=settling,
        saturated_fraction=saturated / n,
        poses=rec_poses,
        inputs=rec_inputs,
    )


def assert_metrics_agree(r: w.SimulationResult, o: Metrics, rtol: float = 1e-9) -> None:
    pose_scale = max(1.0, float(np.nanmax(np.abs(o.poses[..., :2]))))
    np.testing.assert_array_equal(r.diverged, o.diverged)
    np.testing.assert_allclose(r.ise, o.ise, rtol=rtol, atol=0)
    # final_error = R(q_r - q): a difference of O(1) poses, so 'relative' is to the larger of the
    # error and the poses it is the difference of (a converged error is ~1e-11 of pure rounding).
    scale = np.maximum(np.abs(o.final_error).max(axis=1, keepdims=True), pose_scale)
    assert np.all(np.abs(r.final_error - o.final_error) <= rtol * scale), (
        r.final_error,
        o.final_error,
    )
    np.testing.assert_allclose(r.saturated_fraction, o.saturated_fraction, rtol=rtol, atol=0)
    np.testing.assert_allclose(r.settling_time, o.settling_time, rtol=rtol, atol=0)
    np.testing.assert_array_equal(r.converged, o.converged)


def start_poses(ref: w.Reference, errors: np.ndarray) -> np.ndarray:
    """Poses whose tracking error against sample 0 is `errors` (B, 3) (the inverse of SPEC §3)."""
    x0, y0, th0 = ref.x[0], ref.y[0], ref.theta[0]
    th = th0 - errors[:, 2]
    c, s = np.cos(th), np.sin(th)
    return np.stack(
        [
            x0 - (c * errors[:, 0] - s * errors[:, 1]),
            y0 - (s * errors[:, 0] + c * errors[:, 1]),
            th,
        ],
        axis=1,
    )


ERRORS = np.array(
    [[0.1, -0.1, 0.0], [0.0, 0.2, 0.3], [-0.15, 0.05, -0.4], [0.05, 0.0, 0.1]], dtype=np.float64
)

TIGHT = w.Robot(wheel_base=0.2, v_max=0.25, w_max=1.5, a_max=0.4)
# The small robot with its motors' wheel-speed limit too (SPEC §9.2).
WHEELS = w.Robot.from_wheels(wheel_radius=0.033, wheel_speed_max=15.0, wheel_base=0.16, a_max=1.0)
TIGHT_WHEELS = w.Robot(wheel_base=0.2, v_max=0.25, w_max=1.5, a_max=0.4, wheel_speed_max=0.22)

CASES = {
    "figure_eight": (w.Reference.figure_eight(), BOOK_K),
    "circle": (w.Reference.circle(duration=10.0), BOOK_K),
    "line": (w.Reference.line(duration=15.0, heading=0.7), BOOK_K),
    "figure_eight_reverse": (w.Reference.figure_eight(direction=-1), REVERSE_K),
    "circle_reverse": (w.Reference.circle(duration=10.0, direction=-1), REVERSE_K),
}


# ---------------------------------------------------------------------------------------------
# solve_ivp replays the recorded inputs: the recorded poses are the unicycle's exact motion.


def unicycle(_t: float, y: np.ndarray, v: np.ndarray, om: np.ndarray) -> np.ndarray:
    th = y[2::3]
    out = np.empty_like(y)
    out[0::3] = v * np.cos(th)
    out[1::3] = v * np.sin(th)
    out[2::3] = om
    return out


def replay(poses0: np.ndarray, inputs: np.ndarray, ts: float) -> np.ndarray:
    """Integrates the whole batch, one zero-order-hold interval at a time, from the start poses."""
    b, n, _ = inputs.shape
    out = np.empty((b, n + 1, 3))
    out[:, 0] = poses0
    y = poses0.reshape(-1).copy()
    for j in range(n):
        sol = solve_ivp(
            unicycle,
            (0.0, ts),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
            args=(inputs[:, j, 0], inputs[:, j, 1]),
        )
        assert sol.success
        y = sol.y[:, -1]
        out[:, j + 1] = y.reshape(b, 3)
    return out


@pytest.mark.parametrize(
    ("ref", "robot", "errors"),
    [
        (w.Reference.figure_eight(), w.Robot.small(), ERRORS),
        (w.Reference.figure_eight(duration=12.0), TIGHT, 4.0 * ERRORS),
        (w.Reference.circle(duration=8.0, direction=-1), TIGHT, 4.0 * ERRORS),
        (w.Reference.figure_eight(duration=12.0), TIGHT_WHEELS, 4.0 * ERRORS),
    ],
    ids=["figure_eight-small", "figure_eight-tight", "circle_reverse-tight", "fig8-wheels"],
)
def test_recorded_poses_are_the_exact_motion_under_the_held_inputs(ref, robot, errors) -> None:
    gains = REVERSE_K if ref.direction < 0 else BOOK_K
    p0 = start_poses(ref, errors)
    r = w.simulate(ref, gains, p0, robot=robot, record=True)
    assert r.poses is not None and r.inputs is not None
    assert not r.diverged.any()
    # The limits must actually act for this to test them.
    assert r.saturated_fraction.max() > (0.2 if robot in (TIGHT, TIGHT_WHEELS) else 0.0)
    # The driven inputs respect the limits (SPEC §6): |v| <= v_max, |w| <= w_max, wheel steps.
    v, om = r.inputs[..., 0], r.inputs[..., 1]
    assert np.all(np.abs(v) <= robot.v_max * (1 + 1e-12))
    assert np.all(np.abs(om) <= robot.w_max * (1 + 1e-12))
    wheels = np.stack([v + om * robot.wheel_base / 2, v - om * robot.wheel_base / 2], axis=-1)
    assert np.all(np.abs(wheels) <= robot.wheel_speed_max * (1 + 1e-12))
    if robot is TIGHT_WHEELS:  # the wheel limit binds where the box alone would not
        assert np.abs(wheels).max() >= robot.wheel_speed_max * (1 - 1e-12)
    steps = np.diff(wheels, axis=1, prepend=0.0)
    assert np.all(np.abs(steps) <= robot.a_max * ref.ts * (1 + 1e-9) + 1e-15)
    if robot is TIGHT:  # the acceleration limit itself binds, not only the saturation
        at_limit = np.abs(steps).max(axis=-1) >= robot.a_max * ref.ts * (1 - 1e-9)
        assert at_limit.mean() > 0.05
    exact = replay(p0, r.inputs, ref.ts)
    np.testing.assert_allclose(r.poses[..., :2], exact[..., :2], rtol=0, atol=1e-9)
    assert np.all(np.abs(wrap(r.poses[..., 2] - exact[..., 2])) <= 1e-9)


# ---------------------------------------------------------------------------------------------
# A NumPy loop of SPEC §7 gives the same metrics.


@pytest.mark.parametrize("law", ["linear", "scheduled", "nonlinear"])
@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("limits", ["unlimited", "small", "wheels"])
def test_metrics_match_the_numpy_spec_loop(case: str, law: str, limits: str) -> None:
    ref, gains = CASES[case]
    robot = {"unlimited": None, "small": w.Robot.small(), "wheels": WHEELS}[limits]
    p0 = start_poses(ref, ERRORS)
    lw = w.Law(law)
    r = w.simulate(ref, gains, p0, robot=robot, law=lw, record=True)
    o = spec_loop(ref, np.broadcast_to(np.asarray(gains, float), (len(p0), 2, 3)), p0, robot, lw)
    assert_metrics_agree(r, o)
    assert r.poses is not None and r.inputs is not None
    np.testing.assert_allclose(r.inputs, o.inputs, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.poses[..., :2], o.poses[..., :2], rtol=0, atol=1e-9)
    # Every one of these smooth cases converges: the comparison covers settling and convergence.
    assert r.converged.all(), (case, law, r.final_error)


def test_laws_read_only_their_gains() -> None:
    """Law docs: "scheduled" ignores the given gains, "nonlinear" reads only k11 and k23."""
    ref = w.Reference.figure_eight(duration=10.0)
    p0 = start_poses(ref, ERRORS)
    rng = np.random.default_rng(5)
    other = rng.uniform(-3, 3, (len(p0), 2, 3))
    base = np.broadcast_to(np.asarray(BOOK_K), other.shape).copy()
    sched = [w.simulate(ref, g, p0, law="scheduled", record=True) for g in (base, other)]
    assert _bits(sched[0]) == _bits(sched[1])
    mixed = other.copy()
    mixed[:, 0, 0], mixed[:, 1, 2] = base[:, 0, 0], base[:, 1, 2]
    nonlin = [w.simulate(ref, g, p0, law="nonlinear", record=True) for g in (base, mixed)]
    assert _bits(nonlin[0]) == _bits(nonlin[1])
    # ...and the linear law does read them all.
    assert not np.array_equal(w.simulate(ref, base, p0).ise, w.simulate(ref, mixed, p0).ise)


def test_metrics_match_under_binding_limits_and_other_criteria() -> None:
    ref = w.Reference.figure_eight(duration=20.0)
    p0 = start_poses(ref, 3.0 * ERRORS)
    gains = np.array([BOOK_K, [[1.0, 0.0, 0.0], [0.0, 8.0, 3.0]], [[3.0, 0.2, 0], [0, 4.0, 6.0]]])
    gains = np.repeat(gains, 2, axis=0)[: len(p0)]
    crit = w.Criteria(position_tol=0.05, heading_tol=0.1, window=2.5, divergence_bound=5.0)
    for law in ("linear", "nonlinear"):
        r = w.simulate(ref, gains, p0, robot=TIGHT, law=law, criteria=crit)
        o = spec_loop(ref, gains, p0, TIGHT, w.Law(law), crit)
        assert o.saturated_fraction.min() > 0.1
        assert_metrics_agree(r, o)


def test_convergence_window_is_the_last_window_seconds() -> None:
    """Criteria: converged when every sample of the last `window` seconds is within tolerance.

    A window that ends just short of the first settled sample must still count the rollout as
    converged: samples older than `window` seconds before t_N are not in the window.
    """
    ref = w.Reference.figure_eight()
    p0 = start_poses(ref, ERRORS[:1])
    r = w.simulate(ref, BOOK_K, p0)
    assert r.converged[0] and 0 < r.settling_time[0] < ref.t[-1]
    settled = round(r.settling_time[0] / ref.ts)  # first index of the for-good band
    n = ref.steps
    for extra in (0.3, 0.6):  # window/ts = (n - settled) + extra: 'round' and 'floor' differ at .6
        window = (n - settled + extra) * ref.ts
        crit = w.Criteria(window=window)
        r2 = w.simulate(ref, BOOK_K, p0, criteria=crit)
        o = spec_loop(ref, np.array([BOOK_K]), p0, None, None, crit)
        assert o.converged[0]
        assert r2.converged[0], f"window={window}: the samples inside it are all in tolerance"
    # One more sample and the last violation is inside the window.
    crit = w.Criteria(window=(n - settled + 1.2) * ref.ts)
    assert not w.simulate(ref, BOOK_K, p0, criteria=crit).converged[0]


# ---------------------------------------------------------------------------------------------
# The book case.


@pytest.mark.parametrize("robot", [None, w.Robot.small()], ids=["unlimited", "small"])
def test_book_case_converges(robot) -> None:
    ref = w.Reference.figure_eight()
    r = w.simulate(ref, BOOK_K, [1.1, 0.8, 0.0], robot=robot)
    assert r.converged[0] and not r.diverged[0]
    crit = w.Criteria()
    assert np.hypot(*r.final_error[0, :2]) <= crit.position_tol
    assert abs(r.final_error[0, 2]) <= crit.heading_tol
    assert 0.0 < r.settling_time[0] <= ref.t[-1] - crit.window
    assert np.isfinite(r.ise[0]) and r.ise[0] > 0
    o = spec_loop(ref, np.array([BOOK_K]), np.array([[1.1, 0.8, 0.0]]), robot)
    assert_metrics_agree(r, o)


def test_zero_error_start_stays_on_the_reference() -> None:
    """Analytic fact: starting on the reference with no limits, u = u_F and e stays ~0."""
    for ref in (w.Reference.circle(), w.Reference.line(), w.Reference.circle(direction=-1)):
        p0 = [ref.x[0], ref.y[0], ref.theta[0]]
        r = w.simulate(ref, BOOK_K, p0, record=True)
        assert r.ise[0] < 1e-20 and r.settling_time[0] == 0.0 and r.converged[0]
        assert r.saturated_fraction[0] == 0.0
        assert r.inputs is not None
        np.testing.assert_allclose(r.inputs[0, :, 0], ref.v[:-1], rtol=0, atol=1e-9)
        np.testing.assert_allclose(r.inputs[0, :, 1], ref.w[:-1], rtol=0, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# Determinism: thread counts and splits give the same bits.


def _random_batch(b: int, seed: int) -> tuple[w.Reference, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    ref = w.Reference.figure_eight(duration=10.0)
    gains = np.zeros((b, 2, 3))
    gains[:, 0, 0] = rng.uniform(0.2, 6.0, b)
    gains[:, 1, 1] = rng.uniform(0.5, 20.0, b)
    gains[:, 1, 2] = rng.uniform(0.2, 8.0, b)
    gains[:, 0, 1:] = rng.normal(0, 0.3, (b, 2))
    gains[::7] *= 1e4  # some diverge
    err = rng.uniform(-1, 1, (b, 3)) * [0.3, 0.3, 1.0]
    return ref, gains, start_poses(ref, err)


def _bits(r: w.SimulationResult) -> dict[str, bytes]:
    return {
        name: np.ascontiguousarray(getattr(r, name)).tobytes()
        for name in (
            "ise",
            "final_error",
            "diverged",
            "converged",
            "settling_time",
            "saturated_fraction",
            "poses",
            "inputs",
        )
        if getattr(r, name) is not None
    }


@pytest.mark.parametrize("record", [False, True])
def test_thread_counts_give_identical_bits(record: bool) -> None:
    ref, gains, p0 = _random_batch(97, 1)
    noise = w.Noise(pose_std=(0.002, 0.002, 0.01), slip_std=0.02, lag_tau=0.05)
    for robot, nz in ((None, None), (w.Robot.small(), noise)):
        base = _bits(w.simulate(ref, gains, p0, robot=robot, noise=nz, record=record, threads=1))
        for threads in (2, 3, None):
            got = w.simulate(ref, gains, p0, robot=robot, noise=nz, record=record, threads=threads)
            assert _bits(got) == base, threads
        if robot is None:  # without limits the huge gains do blow up
            assert base["diverged"] != bytes(len(p0))
            assert np.frombuffer(base["diverged"], dtype=bool).sum() < len(p0)


def test_splitting_the_batch_gives_the_same_per_rollout_results() -> None:
    ref, gains, p0 = _random_batch(50, 2)
    whole = w.simulate(ref, gains, p0, robot=w.Robot.small(), threads=2)
    for cuts in ([0, 1, 50], [0, 17, 18, 40, 50]):
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            part = w.simulate(ref, gains[a:b], p0[a:b], robot=w.Robot.small(), threads=1)
            for name, bits in _bits(part).items():
                full = np.ascontiguousarray(getattr(whole, name)[a:b]).tobytes()
                assert bits == full, (name, a, b)


# ---------------------------------------------------------------------------------------------
# Reference.from_samples follows numpy.gradient and SPEC §2.


def _spec_feedforward(t, x, y, direction, theta=None):
    ts = (t[-1] - t[0]) / (len(t) - 1)
    dx = np.gradient(x, ts, edge_order=2)
    dy = np.gradient(y, ts, edge_order=2)
    ddx = np.gradient(dx, ts, edge_order=2)
    ddy = np.gradient(dy, ts, edge_order=2)
    v = direction * np.hypot(dx, dy)
    if theta is None:
        th = np.arctan2(dy, dx) + (np.pi if direction < 0 else 0.0)
        om = (dx * ddy - dy * ddx) / (dx * dx + dy * dy)
    else:
        th = np.asarray(theta, dtype=float)
        om = np.gradient(np.unwrap(th), ts, edge_order=2)
    return ts, v, wrap(th), om


@pytest.mark.parametrize("direction", [1, -1])
def test_from_samples_follows_numpy_gradient(direction: int) -> None:
    t = np.linspace(0.0, 12.0, 241)
    x = 0.5 * np.sin(0.4 * t) + 0.1 * t
    y = 0.3 * np.cos(0.7 * t) - 0.02 * t * t + 0.05 * t**3 / 10
    ref = w.Reference.from_samples(t, x, y, direction=direction)
    ts, v, th, om = _spec_feedforward(t, x, y, direction)
    assert ref.ts == pytest.approx(ts, rel=1e-15) and ref.direction == direction
    np.testing.assert_array_equal(ref.t, t)
    np.testing.assert_array_equal(ref.x, x)
    np.testing.assert_array_equal(ref.y, y)
    np.testing.assert_allclose(ref.v, v, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ref.w, om, rtol=1e-10, atol=1e-12)
    assert np.all(np.abs(wrap(ref.theta - th)) <= 1e-12)
    assert np.all((ref.theta > -np.pi) & (ref.theta <= np.pi))


def test_from_samples_of_a_circle_approach_the_analytic_one() -> None:
    """Analytic fact: a circle of radius r, period P has v = 2 pi r / P, w = 2 pi / P."""
    c = w.Reference.circle(ts=0.01, duration=6.0, radius=1.5, period=6.0)
    s = w.Reference.from_samples(c.t, c.x, c.y)
    assert np.all(np.abs(s.v - 2 * np.pi * 1.5 / 6.0) < 1e-3)
    assert np.all(np.abs(s.w - 2 * np.pi / 6.0) < 1e-3)
    assert np.all(np.abs(wrap(s.theta - c.theta)) < 1e-3)


def test_reverse_driving_flips_heading_and_speed() -> None:
    for ctor in (w.Reference.figure_eight, w.Reference.circle, w.Reference.line):
        f, r = ctor(direction=1), ctor(direction=-1)
        assert r.direction == -1
        np.testing.assert_array_equal(r.v, -f.v)
        np.testing.assert_allclose(r.w, f.w, rtol=0, atol=1e-15)
        assert np.all(np.abs(wrap(r.theta - f.theta - np.pi)) < 1e-12)
        np.testing.assert_array_equal(r.x, f.x)
    # A reverse reference is tracked backwards: the robot's driven v is negative.
    ref = w.Reference.figure_eight(direction=-1)
    res = w.simulate(ref, REVERSE_K, [ref.x[0], ref.y[0] - 0.1, ref.theta[0]], record=True)
    assert res.converged[0] and res.inputs is not None and np.all(res.inputs[0, :, 0] < 0)


def test_a_stop_needs_a_heading() -> None:
    t = np.arange(8) * 0.1
    x = np.array([0.0, 0.1, 0.2, 0.3, 0.3, 0.3, 0.4, 0.5])
    y = np.zeros(8)
    with pytest.raises(w.ReferenceStopError, match="theta"):
        w.Reference.from_samples(t, x, y)
    assert issubclass(w.ReferenceStopError, ValueError)
    theta = np.zeros(8)
    ref = w.Reference.from_samples(t, x, y, theta=theta)
    ts, v, th, om = _spec_feedforward(t, x, y, 1, theta)
    np.testing.assert_allclose(ref.v, v, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(ref.w, om)
    assert np.min(np.abs(ref.v)) < 1e-12  # it does stop
    r = w.simulate(ref, BOOK_K, [0.0, 0.0, 0.0], robot=w.Robot.small())
    assert np.isfinite(r.ise).all() and not r.diverged.any()


def test_from_samples_with_a_turning_heading_unwraps() -> None:
    t = np.linspace(0, 4, 81)
    theta = wrap(2.0 * t)  # spins in place through +-pi several times
    ref = w.Reference.from_samples(t, np.zeros_like(t), np.zeros_like(t), theta=theta)
    np.testing.assert_allclose(ref.w, 2.0, rtol=1e-9)  # analytic: d(2t)/dt
    np.testing.assert_allclose(ref.v, 0.0, atol=0)


# ---------------------------------------------------------------------------------------------
# Numerical faults: a diverging rollout is flagged and frozen without touching its neighbours.


@pytest.mark.parametrize("huge", [1e4, 1e300], ids=["bound", "overflow"])
def test_a_diverging_rollout_does_not_touch_its_neighbours(huge: float) -> None:
    ref = w.Reference.figure_eight(duration=10.0)
    p0 = start_poses(ref, np.array([[0.1, -0.1, 0.2]] * 5) * np.arange(1, 6)[:, None] / 3)
    gains = np.array([BOOK_K] * 5)
    gains[2] *= huge
    for robot in (None, w.Robot.small()):
        r = w.simulate(ref, gains, p0, robot=robot, record=True, threads=2)
        if robot is not None:
            # Saturation keeps the motion finite; the huge gain still must not produce NaN metrics.
            assert np.isfinite(r.ise[2]) or r.diverged[2]
            assert not np.isnan(r.ise[2]) and np.isfinite(r.final_error[2]).all()
        else:
            assert r.diverged[2] and not r.converged[2]
            assert r.ise[2] == np.inf and r.settling_time[2] == np.inf
            assert np.isfinite(r.final_error[2]).all()
            assert 0.0 <= r.saturated_fraction[2] <= 1.0
            assert r.poses is not None and np.isnan(r.poses[2, -1]).all()
        for i in (0, 1, 3, 4):
            alone = w.simulate(ref, gains[i], p0[i], robot=robot, record=True, threads=1)
            got = {k: v[i : i + 1] for k, v in vars(r).items() if v is not None}
            for name, bits in _bits(alone).items():
                assert bits == np.ascontiguousarray(got[name]).tobytes(), (name, i)
            assert not r.diverged[i]


def test_diverged_flag_matches_the_bound() -> None:
    """Criteria: diverged once the position error exceeds divergence_bound."""
    ref = w.Reference.line(duration=5.0, speed=0.3)
    # No feedback and a start 1 m off: the error stays 1 m (analytic), so the bound decides.
    k0 = np.zeros((2, 3))
    p0 = [0.0, 1.0, 0.0]
    assert not w.simulate(ref, k0, p0, criteria=w.Criteria(divergence_bound=1.5)).diverged[0]
    r = w.simulate(ref, k0, p0, criteria=w.Criteria(divergence_bound=0.5))
    assert r.diverged[0] and r.ise[0] == np.inf
    np.testing.assert_array_equal(r.final_error[0], [0.0, 0.0, 0.0])  # frozen before any sample


# ---------------------------------------------------------------------------------------------
# Noise is a function of (seed, sample) alone.


def _noisy(noise, seed, b=6, threads=None):
    ref = w.Reference.figure_eight(duration=8.0)
    p0 = start_poses(ref, np.tile([[0.1, 0.05, 0.2]], (b, 1)))  # same start for every rollout
    return w.simulate(
        ref, BOOK_K, p0, robot=w.Robot.small(), noise=noise, seed=seed, threads=threads, record=True
    )


@pytest.mark.parametrize(
    "noise",
    [
        w.Noise(pose_std=(0.01, 0.01, 0.02)),
        w.Noise(slip_std=0.05),
        w.Noise(slip_std=0.05, lag_tau=0.1),
    ],
    ids=["pose", "slip", "slip+lag"],
)
def test_noise_is_deterministic_per_seed_and_sample(noise) -> None:
    a, b = _noisy(noise, 7), _noisy(noise, 7, threads=1)
    assert _bits(a) == _bits(b)
    c = _noisy(noise, 8)
    assert not np.array_equal(a.ise, c.ise)
    # Every rollout starts alike, so only the per-sample streams make them differ...
    assert len(np.unique(a.ise)) == len(a.ise)
    # ...and a rollout's noise depends on its index, not on the batch it runs in.
    small = _noisy(noise, 7, b=3)
    for name, bits in _bits(small).items():
        assert bits == np.ascontiguousarray(getattr(a, name)[:3]).tobytes(), name
    # Noise changes the result; no noise is the deterministic loop.
    clean = _noisy(None, 7)
    assert not np.array_equal(a.ise, clean.ise)
    assert np.all(clean.ise == clean.ise[0])


def test_lag_alone_draws_nothing_and_streams_are_separate() -> None:
    lag = w.Noise(lag_tau=0.1)
    base = _noisy(lag, 1)
    assert _bits(_noisy(lag, 12345)) == _bits(base)  # the lag is not random: the seed is unused
    assert np.all(base.ise == base.ise[0])
    assert not np.array_equal(base.ise, _noisy(None, 1).ise)  # but it does act
    # Pose noise far below one ulp of the pose switches its stream on without moving the pose:
    # the lag-only and slip results must stay bit for bit (each purpose has its own stream).
    tiny = (1e-300, 1e-300, 1e-300)
    assert _bits(_noisy(w.Noise(pose_std=tiny, lag_tau=0.1), 1)) == _bits(base)
    slip = w.Noise(slip_std=0.05)
    assert _bits(_noisy(w.Noise(pose_std=tiny, slip_std=0.05), 3)) == _bits(_noisy(slip, 3))


def test_lag_matches_a_first_order_wheel_in_the_spec_loop() -> None:
    """Noise docs: each step a wheel moves 1 - exp(-Ts/tau) of the way to its command."""
    ref = w.Reference.circle(duration=5.0)
    p0 = start_poses(ref, ERRORS)
    tau = 0.08
    r = w.simulate(ref, BOOK_K, p0, noise=w.Noise(lag_tau=tau), record=True)
    assert r.inputs is not None
    # Rebuild the wheel commands from the driven speeds: actual_k = actual_{k-1} + a (cmd - actual).
    a = 1.0 - math.exp(-ref.ts / tau)
    L = 0.16
    drv = np.stack(
        [r.inputs[..., 0] + r.inputs[..., 1] * L / 2, r.inputs[..., 0] - r.inputs[..., 1] * L / 2],
        axis=-1,
    )
    prev = np.concatenate([np.zeros_like(drv[:, :1]), drv[:, :-1]], axis=1)
    cmd = prev + (drv - prev) / a
    # The command is the linear law on the error at each sample (no limits): recompute it.
    assert r.poses is not None
    q = r.poses[:, :-1]
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    dx, dy = ref.x[:-1] - q[..., 0], ref.y[:-1] - q[..., 1]
    e1, e2, e3 = c * dx + s * dy, -s * dx + c * dy, wrap(ref.theta[:-1] - q[..., 2])
    v = ref.v[:-1] * np.cos(e3) + 2.0 * e1
    om = ref.w[:-1] + 5.0 * e2 + 5.0 * e3
    want = np.stack([v + om * L / 2, v - om * L / 2], axis=-1)
    np.testing.assert_allclose(cmd, want, rtol=0, atol=1e-9)
