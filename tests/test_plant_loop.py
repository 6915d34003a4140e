"""The plant of SPEC §9 (actuation delay, wheel-base and wheel-radius mismatch) against a plain
NumPy loop written here from SPEC §9 alone, and the moved stability boundary in a map.

``plant_loop`` is SPEC §7 with §9's order: the law on the error; one curvature-preserving σ
over every speed limit; wheel commands with the controller's wheel base ``L``; a FIFO of ``d``
steps (rest ``(0, 0)`` the first ``d`` steps); the acceleration limit against the previous
received command; the first-order lag; each wheel's ground speed times ``(s_R, s_L)``;
``v = (v_R' + v_L')/2``, ``w = (v_R' - v_L')/(s_B L)``; the exact arc. No noise (slip is random).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from spec import BOOK_K, REVERSE_K, sinc, wrap

import wmr_fast as w


def start_poses(ref: w.Reference, errors: np.ndarray) -> np.ndarray:
    """Poses whose tracking error against sample 0 is ``errors`` (B, 3)."""
    th = ref.theta[0] - errors[:, 2]
    c, s = np.cos(th), np.sin(th)
    x = ref.x[0] - (c * errors[:, 0] - s * errors[:, 1])
    y = ref.y[0] - (s * errors[:, 0] + c * errors[:, 1])
    return np.stack([x, y, th], axis=1)


def plant_loop(
    ref: w.Reference,
    gains: np.ndarray,
    poses: np.ndarray,
    robot: w.Robot | None,
    delay: np.ndarray,
    base_scale: np.ndarray,
    wheel_scale: np.ndarray,
    lag_tau: float = 0.0,
) -> dict[str, np.ndarray]:
    """SPEC §7 + §9 for B rollouts: gains (B, 6), poses (B, 3), delay (B,) ints, base_scale
    (B,), wheel_scale (B, 2). Returns ise, final_error, inputs (the body's (v, w)), poses."""
    if robot is None:
        L, v_max, w_max, a_max, wheel_max = 0.16, math.inf, math.inf, math.inf, math.inf
    else:
        L, v_max, w_max = robot.wheel_base, robot.v_max, robot.w_max
        a_max, wheel_max = robot.a_max, robot.wheel_speed_max
    ts, n = ref.ts, ref.steps
    k = np.asarray(gains, dtype=float).reshape(-1, 6)
    q = np.array(poses, dtype=float).reshape(-1, 3)
    b = q.shape[0]
    delay = np.asarray(delay, dtype=np.int64)
    dmax = int(delay.max())
    fifo = np.zeros((b, dmax + 1, 2))  # fifo[:, j] = the command computed j steps ago
    prev = np.zeros((b, 2))  # the last command the wheels received, after the limit
    actual = np.zeros((b, 2))  # the wheels' speeds after the lag
    lag = 1.0 - math.exp(-ts / lag_tau) if lag_tau > 0 else 1.0
    ise = np.zeros(b)
    final = np.zeros((b, 3))
    rec_u = np.zeros((b, n, 2))
    rec_q = np.zeros((b, n + 1, 3))
    rec_q[:, 0] = q
    rows = np.arange(b)
    for j in range(n + 1):
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        dx, dy = ref.x[j] - q[:, 0], ref.y[j] - q[:, 1]
        e1, e2, e3 = c * dx + s * dy, -s * dx + c * dy, wrap(ref.theta[j] - q[:, 2])
        assert np.all(np.hypot(e1, e2) <= 10.0), "an oracle case diverged"
        final = np.stack([e1, e2, e3], axis=1)
        if j == n:
            break
        ise += ts * (e1 * e1 + e2 * e2 + e3 * e3)
        # 1. the law; 2. one sigma for every speed limit.
        v = ref.v[j] * np.cos(e3) + k[:, 0] * e1 + k[:, 1] * e2 + k[:, 2] * e3
        om = ref.w[j] + k[:, 3] * e1 + k[:, 4] * e2 + k[:, 5] * e3
        sigma = np.maximum.reduce(
            [np.ones(b), np.abs(v) / v_max, np.abs(om) / w_max,
             (np.abs(v) + np.abs(om) * L / 2) / wheel_max]
        )  # fmt: skip
        v, om = v / sigma, om / sigma
        # 3. wheel commands with the controller's L; 4. the FIFO of d steps.
        fifo = np.roll(fifo, 1, axis=1)
        fifo[:, 0] = np.stack([v + om * L / 2, v - om * L / 2], axis=1)
        got = np.where((j >= delay)[:, None], fifo[rows, np.minimum(delay, j)], 0.0)
        # 5. the acceleration limit against the previous received command.
        dv = got - prev
        with np.errstate(invalid="ignore"):
            got = np.where(np.abs(dv) > a_max * ts, prev + np.sign(dv) * a_max * ts, got)
        prev = got
        # 6. lag; 7. mismatch: ground speeds and the real wheel base.
        actual = actual + lag * (got - actual) if lag_tau > 0 else got
        ground = actual * wheel_scale
        v = (ground[:, 0] + ground[:, 1]) / 2
        om = (ground[:, 0] - ground[:, 1]) / (base_scale * L)
        rec_u[:, j] = np.stack([v, om], axis=1)
        half = om * ts / 2
        arc = v * ts * sinc(half)
        phi = q[:, 2] + half
        q = np.stack(
            [q[:, 0] + arc * np.cos(phi), q[:, 1] + arc * np.sin(phi), wrap(q[:, 2] + om * ts)],
            axis=1,
        )
        rec_q[:, j + 1] = q
    return {"ise": ise, "final_error": final, "inputs": rec_u, "poses": rec_q}


def assert_agree(r: w.SimulationResult, o: dict[str, np.ndarray], rtol: float = 1e-9) -> None:
    assert not r.diverged.any()
    np.testing.assert_allclose(r.ise, o["ise"], rtol=rtol, atol=0)
    # The final error is a difference of O(1) poses: relative to the larger of the two.
    scale = np.maximum(np.abs(o["final_error"]).max(axis=1, keepdims=True), 1.0)
    assert np.all(np.abs(r.final_error - o["final_error"]) <= rtol * scale), (
        r.final_error,
        o["final_error"],
    )
    assert r.inputs is not None and r.poses is not None
    np.testing.assert_allclose(r.inputs, o["inputs"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.poses[..., :2], o["poses"][..., :2], rtol=0, atol=1e-9)


ERRORS = np.array([[0.1, -0.1, 0.0], [0.0, 0.2, 0.3], [-0.15, 0.05, -0.4], [0.05, 0.0, 0.1]])
# Box, wheel-speed and acceleration limits that all act on these errors.
TIGHT = w.Robot(wheel_base=0.2, v_max=0.4, w_max=2.0, a_max=0.6, wheel_speed_max=0.38)
LIMITS = {"none": None, "small": w.Robot.small(), "tight": TIGHT}
SCALES = {
    "ideal": (1.0, (1.0, 1.0)),
    "base": (1.05, (1.0, 1.0)),
    "wheels": (0.95, (1.03, 0.97)),
}
CASES = {
    "figure_eight": (w.Reference.figure_eight(duration=10.0), BOOK_K),
    "circle_reverse": (w.Reference.circle(duration=6.0, direction=-1), REVERSE_K),
}


@pytest.mark.parametrize("lag", [0.0, 0.05])
@pytest.mark.parametrize("scales", list(SCALES))
@pytest.mark.parametrize("delay", [0, 1, 2, 3])
@pytest.mark.parametrize("limits", list(LIMITS))
@pytest.mark.parametrize("case", list(CASES))
def test_shared_plant_matches_the_numpy_loop(
    case: str, limits: str, delay: int, scales: str, lag: float
) -> None:
    ref, gains = CASES[case]
    robot = LIMITS[limits]
    sb, sw = SCALES[scales]
    errors = ERRORS * (3.0 if limits == "tight" else 1.0)
    p0 = start_poses(ref, errors)
    plant = w.Plant(delay_steps=delay, wheel_base_scale=sb, wheel_scale=sw)
    noise = w.Noise(lag_tau=lag)
    r = w.simulate(ref, gains, p0, robot=robot, plant=plant, noise=noise, record=True)
    b = len(p0)
    o = plant_loop(
        ref, np.broadcast_to(np.asarray(gains, float).reshape(6), (b, 6)), p0, robot,
        np.full(b, delay), np.full(b, sb), np.broadcast_to(sw, (b, 2)), lag,
    )  # fmt: skip
    assert_agree(r, o)
    if limits == "tight":  # the limits act, or this would not test them with the plant
        assert r.saturated_fraction.max() > 0.05


@pytest.mark.parametrize("lag", [0.0, 0.05])
@pytest.mark.parametrize("limits", list(LIMITS))
def test_per_rollout_plants_match_the_numpy_loop(limits: str, lag: float) -> None:
    ref, gains = CASES["figure_eight"]
    robot = LIMITS[limits]
    combos = list(itertools.product([0, 1, 2, 3], [0.95, 1.0, 1.05], [(1.0, 1.0), (1.03, 0.98)]))
    b = len(combos)
    delay = np.array([c[0] for c in combos])
    sb = np.array([c[1] for c in combos])
    sw = np.array([c[2] for c in combos])
    errors = np.resize(ERRORS, (b, 3)) * (3.0 if limits == "tight" else 1.0)
    p0 = start_poses(ref, errors)
    # Gains per rollout too: each rollout is its own robot and controller.
    k = np.broadcast_to(np.asarray(gains, float), (b, 2, 3)).copy()
    k[:, 0, 0] = np.linspace(1.0, 3.0, b)
    plant = w.Plant(delay_steps=delay, wheel_base_scale=sb, wheel_scale=sw)
    assert plant.table.shape == (b, 4)
    r = w.simulate(ref, k, p0, robot=robot, plant=plant, noise=w.Noise(lag_tau=lag), record=True)
    o = plant_loop(ref, k.reshape(b, 6), p0, robot, delay, sb, sw, lag)
    assert_agree(r, o)
    # One by one, with a shared plant, the same bits: rollouts do not see each other's plant.
    for i in (0, b // 2, b - 1):
        one = w.Plant(int(delay[i]), float(sb[i]), tuple(sw[i]))
        ri = w.simulate(ref, k[i], p0[i], robot=robot, plant=one, noise=w.Noise(lag_tau=lag))
        assert ri.ise[0] == r.ise[i]
        np.testing.assert_array_equal(ri.final_error[0], r.final_error[i])


def test_measured_agreement_is_far_below_the_tolerance() -> None:
    """The worst relative ISE difference over every combination above, for the record."""
    ref, gains = CASES["figure_eight"]
    worst = 0.0
    for robot, d, (sb, sw), lag in itertools.product(
        LIMITS.values(), range(4), SCALES.values(), (0.0, 0.05)
    ):
        errors = ERRORS * (3.0 if robot is TIGHT else 1.0)
        p0 = start_poses(ref, errors)
        r = w.simulate(
            ref, gains, p0, robot=robot, plant=w.Plant(d, sb, sw), noise=w.Noise(lag_tau=lag)
        )
        b = len(p0)
        o = plant_loop(
            ref, np.broadcast_to(np.asarray(gains, float).reshape(6), (b, 6)), p0, robot,
            np.full(b, d), np.full(b, sb), np.broadcast_to(sw, (b, 2)), lag,
        )  # fmt: skip
        worst = max(worst, float(np.max(np.abs(r.ise - o["ise"]) / o["ise"])))
    assert worst < 1e-9, worst


def test_ideal_plant_is_no_plant_and_delay_starts_at_rest() -> None:
    ref, gains = CASES["figure_eight"]
    p0 = start_poses(ref, ERRORS)
    none = w.simulate(ref, gains, p0, robot=w.Robot.small(), record=True)
    ideal = w.simulate(ref, gains, p0, robot=w.Robot.small(), record=True, plant=w.Plant())
    for name in ("ise", "final_error", "settling_time", "saturated_fraction", "poses", "inputs"):
        np.testing.assert_array_equal(getattr(none, name), getattr(ideal, name), err_msg=name)
    # d steps of delay: the body stands still the first d steps (it receives the rest command).
    r = w.simulate(ref, gains, p0, plant=w.Plant(delay_steps=3), record=True)
    assert r.inputs is not None
    assert np.all(r.inputs[:, :3] == 0.0) and np.all(np.abs(r.inputs[:, 3, 0]) > 0)
    # Without limits the body then moves with the command of three steps before (to rounding).
    r0 = w.simulate(ref, gains, r.poses[:, 0], plant=w.Plant(delay_steps=0), record=True)
    assert r0.inputs is not None
    np.testing.assert_allclose(r.inputs[:, 3], r0.inputs[:, 0], rtol=1e-14, atol=1e-15)


def test_wheel_mismatch_turns_a_straight_command() -> None:
    """A smaller right wheel (s_R < s_L) turns the robot clockwise on a straight command; a
    wider real wheel base turns it slower: w = (v_R' - v_L') / (s_B L)."""
    ref = w.Reference.line(duration=2.0, speed=0.3)
    p0 = [ref.x[0], ref.y[0], ref.theta[0]]
    zero = np.zeros((2, 3))  # feedforward only
    r = w.simulate(ref, zero, p0, plant=w.Plant(wheel_scale=(0.98, 1.02)), record=True)
    assert r.inputs is not None
    # The first step, from zero error: v = (0.98 + 1.02)/2 v_r, w = (0.98 - 1.02) v_r / L.
    np.testing.assert_allclose(r.inputs[0, 0], [0.3, 0.3 * (0.98 - 1.02) / 0.16], rtol=1e-12)
    assert r.final_error[0, 1] > 0.01  # it drifted to the right of the line
    circle = w.Reference.circle(duration=2.0)
    q0 = [circle.x[0], circle.y[0], circle.theta[0]]
    wide = w.simulate(circle, zero, q0, plant=w.Plant(wheel_base_scale=1.1), record=True)
    assert wide.inputs is not None
    np.testing.assert_allclose(wide.inputs[0, 0], [circle.v[0], circle.w[0] / 1.1], rtol=1e-12)


# --- the moved boundary --------------------------------------------------------------------------


def test_one_step_of_delay_moves_the_boundary_to_k11_ts_1() -> None:
    """SPEC §9: with limits off the e1 channel e_{k+1} = e_k - k11 Ts e_{k-1} is stable iff
    k11 Ts < 1. On a line (w_r = 0, e1 decoupled) the map shows it in both the sampled radius and
    the nonlinear rollouts; without delay the same cells all converge (the bound is 2)."""
    ref = w.Reference.line(duration=15.0, speed=0.3)
    k11 = np.array([0.8, 0.9, 0.95, 1.05, 1.1, 1.2, 1.5]) / ref.ts
    base = [[0, 0, 0], [0, 5.0, 0]]
    delayed = w.run_sweep(
        ref, k11, [5.0], samples=16, base_gains=base, plant=w.Plant(delay_steps=1)
    )
    rho = delayed.cells["sampled_spectral_radius"][:, 0]
    div = delayed.cells["diverged_fraction"][:, 0]
    stable = k11 * ref.ts < 1.0
    assert np.all(rho[stable] < 1.0) and np.all(rho[~stable] > 1.0), rho
    assert np.all(div[stable] == 0.0), div
    assert np.all(div[k11 * ref.ts >= 1.1] == 1.0), div
    assert np.all(delayed.cells["converged_fraction"][:, 0][k11 * ref.ts <= 0.9] == 1.0)
    assert delayed.attrs["linear_delay_steps"] == "1"
    ideal = w.run_sweep(ref, k11, [5.0], samples=16, base_gains=base)
    assert np.all(ideal.cells["diverged_fraction"] == 0.0)
    assert np.all(ideal.cells["sampled_spectral_radius"] < 1.0)


@pytest.mark.parametrize(("d", "bound"), [(2, (math.sqrt(5) - 1) / 2), (3, 0.445)])
def test_longer_delays_move_the_boundary_further(d: int, bound: float) -> None:
    ref = w.Reference.line(duration=20.0, speed=0.3)
    k11 = np.array([0.85, 1.15]) * bound / ref.ts
    m = w.run_sweep(
        ref, k11, [5.0], samples=8, base_gains=[[0, 0, 0], [0, 5.0, 0]],
        plant=w.Plant(delay_steps=d),
    )  # fmt: skip
    rho = m.cells["sampled_spectral_radius"][:, 0]
    assert rho[0] < 1.0 < rho[1], rho
    div = m.cells["diverged_fraction"][:, 0]
    assert div[0] == 0.0 and div[1] == 1.0, div
