"""The record's memory is reused (``rust/src/pool.rs``): a record written into memory an earlier
record used holds no stale values, to the bit against a record in fresh memory, divergences
(NaN rows) and groups frozen from the start included; the memory goes back to the pool only when
no array uses it, and ``release_record_memory`` hands the idle memory to the OS."""

import numpy as np

import wmr_fast as w
from wmr_fast import _core

REF = w.Reference.figure_eight(duration=4.0)
BOOK = np.array([[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]])
# Some rollouts start beyond the bound (frozen at sample 0), unstable gains leave it later.
CRITERIA = w.Criteria(divergence_bound=0.3)


def _batch(b: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    gains = np.tile(BOOK, (b, 1, 1))
    wild = rng.random(b) < 0.4
    gains[wild] *= rng.uniform(15.0, 60.0, (int(wild.sum()), 1, 1))  # k11·Ts past 2: unstable
    e = rng.uniform(-1, 1, (b, 3)) * [0.25, 0.25, 0.5]
    e[-70:] = [0.35, 0.1, 0.0]  # a whole group (64 lanes) and more frozen from the start
    start = np.array([REF.x[0], REF.y[0], REF.theta[0]])
    return gains, start - e


def _run(b: int, seed: int) -> w.SimulationResult:
    gains, poses = _batch(b, seed)
    noise = w.Noise(pose_std=(0.01, 0.01, 0.01), slip_std=0.02) if seed % 2 else None
    return w.simulate(REF, gains, poses, record=True, criteria=CRITERIA, noise=noise, seed=seed)


def _bits(r: w.SimulationResult) -> tuple[bytes, bytes]:
    assert r.poses is not None and r.inputs is not None
    return r.poses.tobytes(), r.inputs.tobytes()


def _idle() -> int:
    return _core.record_memory()[0]


def test_a_record_in_reused_memory_is_the_record_in_fresh_memory_to_the_bit() -> None:
    # Sizes from 200 rollouts down to 101 all take the 200's buffer (at most twice their size).
    for b, seed in [(200, 2), (200, 3), (130, 4), (101, 5)]:
        w.release_record_memory()
        filler = _run(200, 1)
        assert filler.poses is not None and filler.inputs is not None
        filler.poses[...] = 1e300  # what a stale value would look like
        filler.inputs[...] = -7.0
        want = _run(b, seed)  # fresh memory: the pool is empty
        del filler
        assert _idle() > 0
        got = _run(b, seed)
        assert _idle() == 0, "the record did not take the idle buffer"
        assert got.poses is not None and got.inputs is not None
        assert _bits(got) == _bits(want), (b, seed)
        # The case is the one meant: divergences at several steps, rows after them NaN, and the
        # rollouts frozen from the start NaN after their first pose.
        dead = got.diverged
        assert 0 < dead[:-70].sum() < b - 70
        assert np.isnan(got.inputs[-70:]).all() and np.isnan(got.poses[-70:, 1:]).all()
        assert np.isfinite(got.poses[-70:, 0]).all()
        assert np.isfinite(got.poses[~dead]).all() and np.isfinite(got.inputs[~dead]).all()
        assert not (got.poses == 1e300).any() and not (got.inputs == -7.0).any()
        del want, got
    w.release_record_memory()


def test_the_arrays_own_one_buffer_that_outlives_them_only_in_the_pool() -> None:
    w.release_record_memory()
    assert _idle() == 0
    r = _run(100, 6)
    assert r.poses is not None and r.inputs is not None
    assert r.poses.base is r.inputs.base and type(r.poses.base).__name__ == "_RecordMemory"
    assert r.poses.flags.c_contiguous and r.inputs.flags.c_contiguous
    assert r.poses.flags.writeable and r.poses.flags.aligned
    view = r.inputs[7]
    keep = view.copy()
    del r
    assert _idle() == 0, "a view of the inputs still uses the buffer"
    assert w.release_record_memory() == 0
    other = _run(100, 6)  # cannot take the buffer the view is on
    np.testing.assert_array_equal(view, keep)
    del view
    idle = _idle()
    assert idle >= 100 * (5 * REF.steps + 3) * 8
    freed = w.release_record_memory()
    assert isinstance(freed, int) and freed == idle
    assert _idle() == 0 and w.release_record_memory() == 0
    assert other.poses is not None and np.isfinite(other.poses[~other.diverged]).all()


def test_the_pool_s_limit_is_at_most_four_gib() -> None:
    idle, limit = _core.record_memory()
    assert 0 <= idle <= limit <= 4 << 30
