"""Issue 10: every rollout in the one lane kernel — the same bits with and without a record,
with ``Noise()`` and with no noise, for any thread count, and noise that is exact standard normal
(moments and a Kolmogorov–Smirnov test by scipy on the kernel's own draws, recovered from a
rollout)."""

import numpy as np
import pytest
from scipy import stats

import wmr_fast as w

REF = w.Reference.figure_eight(duration=6.0)
K = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]


def _poses(b: int) -> np.ndarray:
    rng = np.random.default_rng(4)
    p = np.tile([REF.x[0], REF.y[0], REF.theta[0]], (b, 1))
    return p + rng.uniform(-1, 1, (b, 3)) * [0.2, 0.2, 0.4]


def _bits(r: w.SimulationResult) -> tuple[bytes, ...]:
    return tuple(
        np.ascontiguousarray(getattr(r, n)).tobytes()
        for n in ("ise", "final_error", "diverged", "converged", "settling_time",
                  "saturated_fraction")
    )  # fmt: skip


NOISES = [
    None,
    w.Noise(pose_std=(0.01, 0.01, 0.02)),
    w.Noise(slip_std=0.05),
    w.Noise(lag_tau=0.05),
    w.Noise(pose_std=(0.005, 0.01, 0.03), slip_std=0.03, lag_tau=0.05),
]


@pytest.mark.parametrize("noise", NOISES, ids=["none", "pose", "slip", "lag", "all"])
@pytest.mark.parametrize("robot", [None, w.Robot.small()], ids=["free", "small"])
def test_a_record_and_the_thread_count_never_change_the_bits(noise, robot) -> None:  # type: ignore[no-untyped-def]
    p = _poses(75)  # a partial group too
    plain = w.simulate(REF, K, p, robot=robot, noise=noise, seed=9, threads=1)
    for threads in (1, 2, None):
        rec = w.simulate(REF, K, p, robot=robot, noise=noise, seed=9, threads=threads,
                         record=True)  # fmt: skip
        assert _bits(rec) == _bits(plain), threads
    # The recorded poses are those the metrics came from: the final error is the last pose's.
    assert rec.poses is not None
    q, (x, y) = rec.poses[:, -1], (REF.x[-1], REF.y[-1])
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    e1 = c * (x - q[:, 0]) + s * (y - q[:, 1])
    live = ~rec.diverged
    np.testing.assert_allclose(e1[live], rec.final_error[live, 0], atol=1e-12)


def test_noise_of_zeros_is_no_noise_to_the_bit() -> None:
    p = _poses(20)
    none = w.simulate(REF, K, p, robot=w.Robot.small(), seed=3)
    zero = w.simulate(REF, K, p, robot=w.Robot.small(), noise=w.Noise(), seed=3)
    assert _bits(none) == _bits(zero)


def test_first_sample_reruns_one_rollout_of_a_noisy_batch() -> None:
    noise = w.Noise(pose_std=(0.01, 0.01, 0.02), slip_std=0.03, lag_tau=0.05)
    p = _poses(40)
    whole = w.simulate(REF, K, p, robot=w.Robot.small(), noise=noise, seed=3)
    for s in (0, 5, 39):
        one = w.simulate(REF, K, p[s], robot=w.Robot.small(), noise=noise, seed=3, first_sample=s)
        assert one.ise[0] == whole.ise[s]
        assert np.array_equal(one.final_error[0], whole.final_error[s])
    other = w.simulate(REF, K, p[5], robot=w.Robot.small(), noise=noise, seed=3, first_sample=6)
    assert other.ise[0] != whole.ise[5]
    for bad, err in (("1", TypeError), (True, TypeError), (-1, ValueError), (2**64, ValueError)):
        with pytest.raises(err, match="first_sample"):
            w.simulate(REF, K, p[0], noise=noise, first_sample=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="first_sample"):
        w.simulate(REF, K, p, noise=noise, first_sample=2**64 - 3)


def test_the_pose_noise_the_controller_sees_is_standard_normal() -> None:
    """The draws, recovered from the law: with pose noise on x alone, K = [[k11, 0, 0], [0, 0, 0]]
    and the robot on a reference at rest (v_r = w_r = 0, heading 0), the first command is
    v = k11·e1 = −k11·σ·n. Each rollout has its own stream, so the first draws of 20000 rollouts
    are an i.i.d. sample."""
    line = w.Reference.line(ts=0.1, duration=0.2, speed=0.0)
    b, sigma, k11 = 20_000, 0.01, 2.0
    p = np.tile([line.x[0], line.y[0], line.theta[0]], (b, 1))
    r = w.simulate(line, [[k11, 0, 0], [0, 0, 0]], p, noise=w.Noise(pose_std=(sigma, 0, 0)),
                   record=True, seed=1)  # fmt: skip
    assert r.inputs is not None
    n = -r.inputs[:, 0, 0] / (k11 * sigma)  # v = k11 e1, e1 = −σ n on the reference
    assert abs(n.mean()) < 5 / np.sqrt(b)
    assert abs(n.var() - 1) < 5 * np.sqrt(2 / b)
    assert stats.kstest(n, "norm").pvalue > 1e-3
    # Independent across samples: neighbours' draws are uncorrelated.
    assert abs(np.corrcoef(n[1:], n[:-1])[0, 1]) < 5 / np.sqrt(b)
