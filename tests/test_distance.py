"""Signed hand-object distance: analytic and independent (FCL) values, gradients against central
finite differences, property tests over random poses and meshes, and clear errors."""

import fcl
import numpy as np
import pytest
import trimesh
from conftest import box_corners
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import grasp6d
from grasp6d.geometry import twist_matrix


def pose(t, rotvec=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def test_distance_to_a_slab_is_analytic(hand):
    # a wide slab 10 cm thick: the open hand below it, approaching along +z
    slab = grasp6d.Object.from_trimesh(trimesh.creation.box((0.6, 0.6, 0.1)))
    poses, half, _ = hand.boxes()
    tip = max(box_corners(T, h)[:, 2].max() for T, h in zip(poses, half, strict=True))  # fingertip height
    for gap in (0.003, 0.02, 0.1):
        P = pose([0.01, -0.02, -0.05 - tip - gap])
        d, g = grasp6d.hand_distance(hand, slab, P)
        assert abs(d[0] - gap) < 2e-6
        np.testing.assert_allclose(g[0, :3], [0, 0, -1], atol=1e-4)  # float32 witness points
    # penetrating by 4 mm
    d, g = grasp6d.hand_distance(hand, slab, pose([0, 0, -0.05 - tip + 0.004]))
    assert abs(d[0] + 0.004) < 2e-5 and g[0, 2] < -0.999


def fcl_distance(hand, obj, P):
    """Independent distance: FCL box-box (the object is a box primitive)."""
    lo, hi = obj.bounds
    ob = fcl.CollisionObject(fcl.Box(*(hi - lo)), fcl.Transform())
    best = np.inf
    for T, h in zip(*hand.boxes(pose=P)[:2], strict=True):
        b = fcl.CollisionObject(fcl.Box(*(2 * h)), fcl.Transform(T[:3, :3], T[:3, 3]))
        best = min(best, fcl.distance(b, ob, fcl.DistanceRequest(), fcl.DistanceResult()))
    return best


def random_separated_poses(hand, obj, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        P = pose(d * rng.uniform(0.1, 0.25), Rotation.random(random_state=rng).as_rotvec())
        if not grasp6d.hand_intersects(hand, obj, P)[0]:
            out.append(P)
    return np.array(out)


def test_distance_matches_fcl_on_a_box(hand, box_object):
    P = random_separated_poses(hand, box_object, 40, seed=1)
    d, _ = grasp6d.hand_distance(hand, box_object, P)
    ref = np.array([fcl_distance(hand, box_object, p) for p in P])
    np.testing.assert_allclose(d, ref, atol=2e-5)


@pytest.mark.parametrize("obj_name", ["box_object", "torus_object"])
def test_gradient_matches_central_differences(hand, obj_name, request):
    obj = request.getfixturevalue(obj_name)
    P = random_separated_poses(hand, obj, 12, seed=2)
    _, g, ph, _ = grasp6d.hand_distance(hand, obj, P, return_points=True)
    eps = 2e-4
    checked = 0
    for k in range(len(P)):
        fd = np.zeros(6)
        stable = True
        for i in range(6):
            xi = np.zeros(6)
            xi[i] = eps
            Pp, Pm = twist_matrix(xi) @ P[k], twist_matrix(-xi) @ P[k]
            (dp, _, hp, _), (dm, _, hm, _) = [grasp6d.hand_distance(hand, obj, X, return_points=True) for X in (Pp, Pm)]
            # the closest features must not switch within the stencil (the distance is smooth there)
            stable &= np.linalg.norm(hp[0] - ph[k]) < 20 * eps and np.linalg.norm(hm[0] - ph[k]) < 20 * eps
            fd[i] = (dp[0] - dm[0]) / (2 * eps)
        if not stable:
            continue
        checked += 1
        assert np.linalg.norm(fd - g[k]) <= 1e-3 * np.linalg.norm(g[k]) + 2e-5, (k, fd, g[k])
    assert checked >= 8, f"only {checked} smooth poses checked"


def test_distance_inside_a_closed_object_is_negative(hand):
    big = grasp6d.Object.from_trimesh(trimesh.creation.icosphere(3, radius=0.4))
    d, g = grasp6d.hand_distance(hand, big, np.eye(4))
    assert d[0] < -0.1  # every box is deep inside
    assert np.isfinite(g).all()


def test_bad_inputs(hand, box_object):
    with pytest.raises(ValueError, match="non-finite"):
        grasp6d.hand_distance(hand, box_object, np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="shape"):
        grasp6d.hand_distance(hand, box_object, np.eye(3))
    bad = np.eye(4)
    bad[0, 0] = 2
    with pytest.raises(ValueError, match="rotation"):
        grasp6d.hand_distance(hand, box_object, bad)
    with pytest.raises(ValueError, match="q must"):
        grasp6d.hand_distance(hand, box_object, np.eye(4), q=np.zeros(3))
    with pytest.raises(TypeError):
        grasp6d.hand_distance(hand, "box", np.eye(4))


@settings(max_examples=40, deadline=None)
@given(
    verts=st.lists(st.tuples(*[st.floats(-0.05, 0.05)] * 3), min_size=4, max_size=12),
    t=st.tuples(*[st.floats(-0.3, 0.3)] * 3),
    r=st.tuples(*[st.floats(-3.0, 3.0)] * 3),
)
def test_random_meshes_and_poses_never_crash(hand, verts, t, r):
    v = np.array(verts)
    try:
        hull = trimesh.convex.convex_hull(v)
    except Exception:
        return  # degenerate point set: nothing to build
    try:
        obj = grasp6d.Object.from_trimesh(hull)
    except ValueError as e:  # must be one of the documented refusals
        assert any(w in str(e) for w in ("degenerate", "absurd", "empty"))
        return
    P = pose(t, r)
    d, g = grasp6d.hand_distance(hand, obj, P)
    assert np.isfinite(d).all() and np.isfinite(g).all()
    hit = grasp6d.hand_intersects(hand, obj, P)
    assert hit[0] == (d[0] <= 1e-6) or abs(d[0]) < 1e-4
