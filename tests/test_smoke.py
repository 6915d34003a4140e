"""The book case converges, and the public objects behave as documented."""

import math
import pickle

import numpy as np
import pytest

import wmr_fast as w


def test_book_case_converges_with_and_without_limits() -> None:
    ref = w.Reference.figure_eight()
    assert ref.ts == 0.033 and ref.steps == 909 and len(ref.t) == 910
    gains = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
    for robot in (None, w.Robot.small()):
        r = w.simulate(ref, gains, [1.1, 0.8, 0.0], robot=robot)
        assert r.converged[0] and not r.diverged[0]
        assert np.linalg.norm(r.final_error[0, :2]) < 0.02
        assert 0.0 < r.settling_time[0] < 29.0


def test_pickle_round_trips_bit_for_bit() -> None:
    for ref in (
        w.Reference.figure_eight(direction=-1),
        w.Reference.circle(),
        w.Reference.line(speed=0.0),
        w.Reference.from_samples([0, 0.1, 0.2, 0.3], [0, 1, 2, 3.5], [0, 0, 0.1, 0.2]),
    ):
        again = pickle.loads(pickle.dumps(ref))
        assert again == ref and again.kind == ref.kind
        np.testing.assert_array_equal(again.w, ref.w)
    robot = w.Robot(wheel_base=0.3, v_max=1.0)
    assert pickle.loads(pickle.dumps(robot)) == robot
    assert robot.w_max == math.inf


def test_record_shapes() -> None:
    ref = w.Reference.circle(duration=2.0)
    r = w.simulate(ref, np.zeros((4, 2, 3)), [1.0, 0.0, math.pi / 2], record=True)
    n = ref.steps
    assert r.poses is not None and r.inputs is not None
    assert r.poses.shape == (4, n + 1, 3) and r.inputs.shape == (4, n, 2)
    assert len(r) == 4


def test_errors_name_the_argument() -> None:
    ref = w.Reference.figure_eight()
    with pytest.raises(ValueError, match="gains"):
        w.simulate(ref, np.zeros(5), [0, 0, 0])
    with pytest.raises(ValueError, match="law"):
        w.simulate(ref, np.zeros((2, 3)), [0, 0, 0], law="pid")
    with pytest.raises(w.ReferenceStopError):
        w.Reference.from_samples(range(7), [0, 1, 2, 2, 2, 3, 4], [0] * 7)
