"""``simulate`` (the lane kernel, which runs every rollout) against a NumPy loop of SPEC §6–§7."""

import numpy as np
import pytest

import wmr_fast as w


def wrap(a: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a), np.cos(a))


def spec_loop(ref, gains, poses, robot, law):  # type: ignore[no-untyped-def]
    """ISE and final error of SPEC §7, vectorised over the batch, libm trigonometry."""
    ts, n = ref.ts, ref.steps
    lim = robot or w.Robot()
    x, y, th = (poses[:, i].copy() for i in range(3))
    prev = np.zeros((2, len(x)))
    ise = np.zeros(len(x))
    k = gains.reshape(-1, 6)
    for j in range(n + 1):
        s, c = np.sin(th), np.cos(th)
        dx, dy = ref.x[j] - x, ref.y[j] - y
        e = np.stack([c * dx + s * dy, -s * dx + c * dy, wrap(ref.theta[j] - th)])
        if j == n:
            return ise, e.T
        ise += ts * (e**2).sum(axis=0)
        vr, wr = ref.v[j], ref.w[j]
        if law.name == "linear":
            v = vr * np.cos(e[2]) + k[:, 0] * e[0] + k[:, 1] * e[1] + k[:, 2] * e[2]
            om = wr + k[:, 3] * e[0] + k[:, 4] * e[1] + k[:, 5] * e[2]
        elif law.name == "scheduled":
            k1 = 2 * law.zeta * np.sqrt(wr * wr + law.g * vr * vr)
            v, om = vr * np.cos(e[2]) + k1 * e[0], wr + law.g * vr * e[1] + k1 * e[2]
        else:
            sinc = np.where(np.abs(e[2]) < 1e-4, 1 - e[2] ** 2 / 6, np.sin(e[2]) / e[2])
            v = vr * np.cos(e[2]) + k[:, 0] * e[0]
            om = wr + law.g * vr * sinc * e[1] + k[:, 5] * e[2]
        wheel = np.abs(v) + np.abs(om) * lim.wheel_base / 2  # the faster wheel (SPEC §9.2)
        sigma = np.maximum(np.maximum(1.0, np.abs(v) / lim.v_max), np.abs(om) / lim.w_max)
        sigma = np.maximum(sigma, wheel / lim.wheel_speed_max)
        v, om = v / sigma, om / sigma
        if np.isfinite(lim.a_max):
            dv = lim.a_max * ts
            wheels = np.stack([v + 0.5 * om * lim.wheel_base, v - 0.5 * om * lim.wheel_base])
            step = wheels - prev
            wheels = np.where(np.abs(step) > dv, prev + np.copysign(dv, step), wheels)
            prev = wheels
            v, om = 0.5 * (wheels[0] + wheels[1]), (wheels[0] - wheels[1]) / lim.wheel_base
        half = 0.5 * om * ts
        with np.errstate(invalid="ignore"):
            sinc = np.where(np.abs(half) < 1e-4, 1 - half * half / 6, np.sin(half) / half)
        x, y = x + v * ts * sinc * np.cos(th + half), y + v * ts * sinc * np.sin(th + half)
        th = wrap(th + om * ts)
    raise AssertionError("unreachable")


@pytest.mark.parametrize("law", [w.Law("linear"), w.Law("scheduled"), w.Law("nonlinear")])
@pytest.mark.parametrize("robot", [None, w.Robot.small()])
def test_simulate_matches_the_spec_loop(law: w.Law, robot: w.Robot | None) -> None:
    ref = w.Reference.figure_eight()
    rng = np.random.default_rng(1)
    b = 67  # a partial lane group too
    gains = np.zeros((b, 2, 3))
    gains[:, 0, 0] = rng.uniform(1, 6, b)
    gains[:, 1, 1] = rng.uniform(1, 10, b)
    gains[:, 1, 2] = rng.uniform(1, 6, b)
    e = rng.uniform(-1, 1, (b, 3)) * [0.2, 0.2, 0.4]
    th = ref.theta[0] - e[:, 2]
    poses = np.stack(
        [
            ref.x[0] - (np.cos(th) * e[:, 0] - np.sin(th) * e[:, 1]),
            ref.y[0] - (np.sin(th) * e[:, 0] + np.cos(th) * e[:, 1]),
            th,
        ],
        axis=1,
    )
    r = w.simulate(ref, gains, poses, robot=robot, law=law)
    ise, final = spec_loop(ref, gains, poses, robot, law)
    assert not r.diverged.any()
    np.testing.assert_allclose(r.ise, ise, rtol=1e-9)
    np.testing.assert_allclose(r.final_error, final, rtol=1e-9, atol=1e-12)
    again = w.simulate(ref, gains, poses, robot=robot, law=law, threads=2)
    np.testing.assert_array_equal(again.ise, r.ise)
