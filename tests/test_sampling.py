"""Qualified-grasp sampling, checked against independent geometry (exact box-box separating-axis
tests on a box object, and FCL on a non-convex mesh)."""

import fcl
import numpy as np
import pytest
from conftest import box_overlap

import grasp6d
from grasp6d.geometry.sampling import DEFAULT_CLOSING

TOL = 1e-5  # m: the core works in float32


def object_box(obj):
    lo, hi = obj.bounds
    return np.eye(4), (hi - lo) / 2


def test_every_sampled_pose_is_qualified_on_a_box(hand, box_object):
    poses = grasp6d.sample_qualified(hand, box_object, 300, seed=11)
    assert poses.shape == (300, 4, 4)
    To, ho = object_box(box_object)
    q_close = [hand.joint_angles(g) for g in DEFAULT_CLOSING]
    for P in poses:
        bp, bh, _ = hand.boxes(pose=P)
        assert max(box_overlap(T, h, To, ho) for T, h in zip(bp, bh, strict=True)) < TOL, "open hand touches the object"
        touched = False
        for q in q_close:
            bp, bh, _ = hand.boxes(q, pose=P)
            touched |= max(box_overlap(T, h, To, ho) for T, h in zip(bp, bh, strict=True)) > -TOL
        assert touched, "the closing hand never touches the object"


def fcl_collides(hand, obj_fcl, P, q=None):
    bp, bh, _ = hand.boxes(q, pose=P)
    req = fcl.CollisionRequest()
    for T, h in zip(bp, bh, strict=True):
        b = fcl.CollisionObject(fcl.Box(*(2 * h)), fcl.Transform(T[:3, :3], T[:3, 3]))
        if fcl.collide(b, obj_fcl, req, fcl.CollisionResult()):
            return True
    return False


def test_every_sampled_pose_is_qualified_on_a_torus(hand, torus_object):
    m = fcl.BVHModel()
    m.beginModel(len(torus_object.vertices), len(torus_object.faces))
    m.addSubModel(torus_object.vertices, torus_object.faces)
    m.endModel()
    obj_fcl = fcl.CollisionObject(m, fcl.Transform())
    poses = grasp6d.sample_qualified(hand, torus_object, 150, seed=5)
    mesh = torus_object.mesh
    q_close = [hand.joint_angles(g) for g in DEFAULT_CLOSING]
    for P in poses:
        # FCL treats the mesh as a surface: also check no open-hand box centre lies inside the solid
        assert not fcl_collides(hand, obj_fcl, P)
        centres = hand.boxes(pose=P)[0][:, :3, 3]
        assert not mesh.contains(centres).any()
        assert any(fcl_collides(hand, obj_fcl, P, q) for q in q_close)


def test_far_away_hand_is_never_qualified(hand, box_object):
    far = np.tile(np.eye(4), (20, 1, 1))
    far[:, :3, 3] = np.random.default_rng(0).normal(size=(20, 3))
    far[:, :3, 3] *= 1.0 / np.linalg.norm(far[:, :3, 3], axis=1, keepdims=True)  # 1 m away
    for g in (None, 128, 255):
        assert not grasp6d.hand_intersects(hand, box_object, far, command=g).any()


def test_seeds_and_threads(hand, torus_object):
    a = grasp6d.sample_qualified(hand, torus_object, 200, seed=3, threads=1)
    b = grasp6d.sample_qualified(hand, torus_object, 200, seed=3, threads=2)
    c = grasp6d.sample_qualified(hand, torus_object, 200, seed=3)
    d = grasp6d.sample_qualified(hand, torus_object, 200, seed=4)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    assert not np.array_equal(a, d)
    R = a[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-6)


def test_stats_and_errors(hand, box_object):
    _, st = grasp6d.sample_qualified_with_stats(hand, box_object, 50, seed=1)
    assert len(st.line) == 50 and st.line_qualified.sum() >= 50
    assert np.all(np.diff(st.line) >= 0) and 0 < st.yield_fraction < 1
    with pytest.warns(UserWarning, match="found only"):
        few = grasp6d.sample_qualified(hand, box_object, 10_000, seed=1, max_lines=3)
    assert len(few) < 10_000
    with pytest.raises(ValueError):
        grasp6d.sample_qualified(hand, box_object, -1)
    with pytest.raises(ValueError, match="step"):
        grasp6d.sample_qualified(hand, box_object, 5, step=0)
    with pytest.raises(ValueError, match="closing"):
        grasp6d.sample_qualified(hand, box_object, 5, closing=[400])
    with pytest.raises(ValueError, match="seed"):
        grasp6d.sample_qualified(hand, box_object, 5, seed=-2)
    for threads in (0, 100_000):  # a count of grasps passed as threads is refused, not started
        with pytest.raises(ValueError, match="threads"):
            grasp6d.sample_qualified(hand, box_object, 5, threads=threads)
    for max_lines in (-1, 2.7, 2**70):
        with pytest.raises(ValueError, match="max_lines"):
            grasp6d.sample_qualified(hand, box_object, 5, max_lines=max_lines)
    with pytest.raises(ValueError, match="at least one command"):
        grasp6d.sample_qualified(hand, box_object, 5, closing=[])
    one = grasp6d.sample_qualified(hand, box_object, 5, seed=1, closing=120)  # one command, as a number
    np.testing.assert_array_equal(one, grasp6d.sample_qualified(hand, box_object, 5, seed=1, closing=[120]))


def test_the_defaults_are_the_cores(hand, box_object):
    # the defaults come from the core: passing them changes nothing
    d = grasp6d.geometry.sampling_defaults()
    assert d["step"] == pytest.approx(0.005) and d["spacing"] == 0.0 and d["max_lines"] == 200_000
    np.testing.assert_array_equal(
        grasp6d.sample_qualified(hand, box_object, 30, seed=4),
        grasp6d.sample_qualified(hand, box_object, 30, seed=4, **d),
    )
    np.testing.assert_array_equal(
        grasp6d.sample_qualified(hand, box_object, 30, seed=4),
        grasp6d.sample_qualified(hand, box_object, 30, seed=4, closing=DEFAULT_CLOSING),
    )
    assert grasp6d.geometry.sampling_defaults()["closing"] == DEFAULT_CLOSING


def test_spacing_spreads_the_grasps_over_more_lines(hand, box_object):
    every, st0 = grasp6d.sample_qualified_with_stats(hand, box_object, 120, seed=2)
    spaced, st = grasp6d.sample_qualified_with_stats(hand, box_object, 120, seed=2, spacing=0.02)
    assert grasp6d.geometry.sampling_defaults()["spacing"] == 0.0
    assert st.lines > 2 * st0.lines
    # positions closer than the spacing to the last kept one are not even tested
    assert st.line_positions.sum() / st.lines < st0.line_positions.sum() / st0.lines
    for line in np.unique(st.line):
        centres = spaced[st.line == line, :3, 3]
        assert (np.linalg.norm(np.diff(centres, axis=0), axis=1) >= 0.02 - 1e-6).all()
    # a line's kept poses are its qualified ones, thinned
    first = every[st0.line == 0]
    assert all(any(np.allclose(p, q) for q in first) for p in spaced[st.line == 0])
    with pytest.raises(ValueError, match="spacing"):
        grasp6d.sample_qualified(hand, box_object, 5, spacing=-1.0)
