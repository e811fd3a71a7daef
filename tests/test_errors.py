"""Failure modes: a Rust panic is an exception, never an abort; bad arguments are clear errors."""

import numpy as np
import pytest

import grasp6d
from grasp6d import _core


def test_a_rust_panic_becomes_a_runtime_error():
    for _ in range(2):  # and the interpreter goes on working
        with pytest.raises(RuntimeError, match=r"internal error.*deliberate test panic"):
            _core._panic_for_tests()
    assert grasp6d.Hand.default().command_max == 255


@pytest.mark.parametrize(
    "poses,match",
    [
        (np.zeros((2, 4, 3)), "shape"),
        (np.zeros((2, 4, 4)), "bottom row"),
        (np.array([["a"] * 4] * 4), "numeric"),
        (np.full((1, 4, 4), np.inf), "non-finite"),
    ],
)
def test_bad_pose_arrays(hand, box_object, poses, match):
    with pytest.raises(ValueError, match=match):
        grasp6d.hand_intersects(hand, box_object, poses)


def test_poses_need_no_copy_when_contiguous(hand, box_object):
    from grasp6d._internal.checks import as_poses

    P = np.tile(np.eye(4), (3, 1, 1))
    assert as_poses(P) is P
    assert as_poses(np.asfortranarray(P)).flags.c_contiguous


def test_a_bad_pose_among_many_is_named_once():
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[2, 0, 3] = np.nan
    with pytest.raises(ValueError, match=r"pose 2: pose entry \(0, 3\) is not finite") as err:
        _core.check_poses(poses)
    assert str(err.value).count("invalid input") == 1


def test_constructors_refuse_what_they_cannot_wrap(box_object):
    with pytest.raises(TypeError, match=r"Hand\.load"):
        grasp6d.Hand("robotiq_3f")
    with pytest.raises(TypeError, match=r"Object\.load"):
        grasp6d.Object(np.zeros((8, 3)))
    with pytest.raises(ValueError, match="lacks actuation"):
        grasp6d.Hand.from_record({"name": "mine", "urdf": "<robot/>"})


def test_simulate_refuses_record_every(hand, box_object):
    with pytest.raises(ValueError, match="argument of replay"):
        grasp6d.simulate(hand, box_object, np.eye(4), record_every=2)
