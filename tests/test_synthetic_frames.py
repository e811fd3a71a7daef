"""Synthetic table frames (grasp6d.observation.synthetic): exact depths against independent ray-plane
intersections, stable poses that rest, the sensor model's statistics, and reproducibility.

The truth here comes from the documented conventions alone: pixel (u, v) sees the camera-frame ray
((u - cx) / fx, (v - cy) / fy, 1), depth is camera-frame z, the table is the plane z = 0 of the
table frame, the sensor's axial sigma is Nguyen et al.'s 1.2 mm + 1.9 mm (z - 0.4 m)^2 / m^2.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

import grasp6d
from grasp6d._internal import seeds
from grasp6d.observation.frame import Intrinsics
from grasp6d.observation.synthetic import (
    SensorModel,
    default_intrinsics,
    look_at,
    random_viewpoint,
    render_camera,
    stable_poses,
    table_frame,
)

OBJECTS = Path(grasp6d.__file__).resolve().parent / "fixtures" / "objects"
SMALL = default_intrinsics(160, 120)
CLEAN = SensorModel.none()
HALF = np.array([0.05, 0.035, 0.025])  # the test box's half extents (m)


@pytest.fixture(scope="module")
def box():
    return grasp6d.Object.from_trimesh(trimesh.creation.box(extents=2 * HALF), name="box")


@pytest.fixture(scope="module")
def bottle():
    return grasp6d.Object.load(OBJECTS / "bottle.ply")


def rays(k: Intrinsics) -> np.ndarray:
    """(H, W, 3) each pixel's camera-frame ray with unit z."""
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    return np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)], -1)


def plane_depth(normal, point, k: Intrinsics) -> np.ndarray:
    """(H, W) depth at which each pixel's ray meets the plane through `point` with `normal`."""
    with np.errstate(divide="ignore"):
        return (normal @ point) / (rays(k) @ normal)


def edges(depth: np.ndarray, threshold: float = 0.02) -> np.ndarray:
    """Pixels with a 4-neighbour more than `threshold` away in depth (NaN neighbours excluded)."""
    p = np.pad(depth.astype(np.float64), 1, constant_values=np.nan)
    c = p[1:-1, 1:-1]
    out = np.zeros(depth.shape, dtype=bool)
    for n in (p[:-2, 1:-1], p[2:, 1:-1], p[1:-1, :-2], p[1:-1, 2:]):
        out |= np.abs(n - c) > threshold
    return out


@pytest.mark.parametrize("index", range(3))
def test_pixels_that_see_the_table_have_its_exact_depth(box, index):
    s = table_frame(box, 1, index, SMALL, CLEAN)
    table = plane_depth(s.table_in_camera[:3, 2], s.table_in_camera[:3, 3], SMALL)
    sees = ~s.true_mask & np.isfinite(s.clean_depth)
    assert sees.mean() > 0.5 and s.true_mask.sum() > 100
    np.testing.assert_allclose(s.clean_depth[sees], table[sees], rtol=0, atol=1e-5)
    assert np.all(s.clean_depth[s.true_mask] < table[s.true_mask])  # the object is in front of the table
    assert s.clean_depth.dtype == np.float32 and s.frame.depth.dtype == np.float32
    assert np.array_equal(s.frame.depth, s.clean_depth, equal_nan=True)  # a perfect sensor
    assert s.frame.mask is None and s.frame.intrinsics == SMALL
    np.testing.assert_allclose(s.frame.camera_pose @ s.table_in_camera, np.eye(4), atol=1e-12)


def test_the_table_beyond_the_far_plane_or_the_horizon_is_missing(box):
    s = table_frame(box, 1, 0, SMALL, CLEAN, distance=(0.9, 0.9), tilt_deg=(80.0, 80.0))
    table = plane_depth(s.table_in_camera[:3, 2], s.table_in_camera[:3, 3], SMALL)
    gone = ~((table > 0) & (table <= render_camera(SMALL).far)) & ~s.true_mask
    assert 0 < gone.sum() < gone.size
    assert np.isnan(s.clean_depth[gone]).all() and np.isfinite(s.clean_depth[~gone]).all()


def test_stable_poses_are_drawn_by_their_probabilities():
    cone = grasp6d.Object.load(OBJECTS / "cone.ply")
    _, p = stable_poses(cone)
    drawn = [table_frame(cone, 8, i, default_intrinsics(8, 6), CLEAN).stable_pose for i in range(200)]
    counts = np.bincount(drawn, minlength=len(p))
    np.testing.assert_allclose(counts / 200, p / p.sum(), atol=0.08)


@pytest.mark.parametrize("index", range(3))
def test_pixels_that_see_the_box_top_have_the_top_face_depth(box, index):
    s = table_frame(box, 2, index, SMALL, CLEAN)
    T = s.object_in_camera
    up = T[:3, :3].T @ s.table_in_camera[:3, 2]  # the table's up in the box frame
    i = int(np.argmax(np.abs(up)))
    assert abs(up[i]) == pytest.approx(1.0, abs=1e-9)  # a box rests on a face
    n = T[:3, i] * np.sign(up[i])
    top = plane_depth(n, T[:3, 3] + n * HALF[i], SMALL)
    q = (top[..., None] * rays(SMALL) - T[:3, 3]) @ T[:3, :3]  # the hit points in the box frame
    others = [j for j in range(3) if j != i]
    inside = np.all(np.abs(q[..., others]) < HALF[others] - 0.003, axis=-1)
    assert inside.sum() > 50
    assert s.true_mask[inside].all()
    np.testing.assert_allclose(s.clean_depth[inside], top[inside], rtol=0, atol=1e-5)


@pytest.mark.parametrize("name", ["box.ply", "cone.ply", "cylinder.ply", "bottle.ply", "torus.ply"])
def test_stable_poses_rest_on_the_table(name):
    obj = grasp6d.Object.load(OBJECTS / name)
    T, p = stable_poses(obj)
    assert 1 <= len(T) <= 8 and T.shape[1:] == (4, 4) and p.shape == (len(T),)
    assert np.all(p > 0) and np.all(np.diff(p) <= 0) and p.sum() <= 1 + 1e-9
    for pose in T:
        R = pose[:3, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0) and np.array_equal(pose[3], [0, 0, 0, 1])
        v = obj.vertices @ R.T + pose[:3, 3]
        assert v[:, 2].min() == pytest.approx(0.0, abs=1e-9)
        com = pose[:3, 3]  # the object frame's origin is the centre of mass
        np.testing.assert_allclose(com[:2], 0.0, atol=1e-12)
        assert com[2] > 0
        contact = ConvexHull(v[v[:, 2] < 1e-6, :2])
        assert np.all(contact.equations[:, :2] @ com[:2] + contact.equations[:, 2] <= 1e-9)
    again = stable_poses(grasp6d.Object.load(OBJECTS / name))  # a new object: computed anew
    assert np.array_equal(again[0], T) and np.array_equal(again[1], p)
    first = stable_poses(obj, max_poses=1)
    assert np.array_equal(first[0], T[:1]) and np.array_equal(first[1], p[:1])


def test_axial_noise_matches_nguyen_et_al_at_0_7_m(box):
    axial = SensorModel(lateral_px=0.0, edge_dropout=0.0, random_dropout=0.0, quantum=0.0)
    want = 0.0012 + 0.0019 * (0.7 - 0.4) ** 2
    assert axial.sigma_z(0.7) == pytest.approx(want, rel=1e-12)
    d = axial.apply(np.full((200, 200), 0.7), seeds.rng(0, "frame-noise", 0)) - 0.7
    assert np.isfinite(d).all()
    assert np.std(d) == pytest.approx(want, rel=0.1) and abs(np.mean(d)) < 0.05 * want
    # a table seen straight down from 0.7 m above the box's centre of mass, in a real frame
    s = table_frame(box, 4, 0, SMALL, axial, distance=(0.7, 0.7), tilt_deg=(0.0, 0.0))
    table = ~s.true_mask
    z = s.clean_depth[table].astype(np.float64)
    assert np.ptp(z) < 1e-6  # flat and face-on
    r = (s.frame.depth[table] - z) / axial.sigma_z(z)
    assert table.sum() > 10_000 and np.std(r) == pytest.approx(1.0, rel=0.1)


def test_depth_is_quantised_to_millimetres(bottle):
    s = table_frame(bottle, 0, 1, SMALL)
    d = s.frame.depth[np.isfinite(s.frame.depth)].astype(np.float64) * 1000
    assert d.size > 0.9 * s.frame.depth.size
    np.testing.assert_allclose(d, np.rint(d), rtol=0, atol=1e-3)
    assert np.median(np.abs(d - s.clean_depth[np.isfinite(s.frame.depth)] * 1000)) < 3  # noise, not a new scene


def test_edge_dropouts_remove_only_pixels_at_depth_edges(box):
    only_edges = SensorModel(
        axial_base=0.0, axial_quadratic=0.0, lateral_px=0.0, edge_dropout=0.5, random_dropout=0.0, quantum=0.0
    )
    s = table_frame(box, 3, 0, SMALL, CLEAN, tilt_deg=(20.0, 30.0))
    clean = s.clean_depth.copy()
    d = only_edges.apply(s.clean_depth, seeds.rng(3, "frame-noise", 0))
    assert np.array_equal(clean, s.clean_depth, equal_nan=True)  # the input is left as it was
    dropped = np.isnan(d) & np.isfinite(s.clean_depth)
    at_edges = edges(s.clean_depth)
    assert dropped.any() and not (dropped & ~at_edges).any()
    np.testing.assert_array_equal(d[~dropped], s.clean_depth[~dropped])
    step = np.full((100, 100), 0.6)
    step[:, 50:] = 0.7  # 200 edge pixels, either side of the step
    dropped = np.isnan(only_edges.apply(step, seeds.rng(0, "frame-noise", 1)))
    assert not dropped[:, :49].any() and not dropped[:, 51:].any()
    assert dropped.sum() / 200 == pytest.approx(0.5, abs=0.15)


def test_random_dropouts_and_lateral_noise(box):
    random = SensorModel(axial_base=0.0, axial_quadratic=0.0, lateral_px=0.0, edge_dropout=0.0, quantum=0.0)
    d = random.apply(np.full((200, 200), 0.7), seeds.rng(0, "frame-noise", 2))
    assert np.isnan(d).mean() == pytest.approx(0.005, abs=0.001)
    lateral = SensorModel(
        axial_base=0.0, axial_quadratic=0.0, edge_dropout=0.0, random_dropout=0.0, quantum=0.0
    )  # whole-pixel resampling of the clean image only
    step = np.full((100, 100), 0.6)
    step[:, 50:] = 0.7
    d = lateral.apply(step, seeds.rng(0, "frame-noise", 3))
    assert set(np.unique(d).tolist()) == {np.float32(0.6), np.float32(0.7)}
    changed = d != step.astype(np.float32)
    assert changed.sum() > 20  # a ragged edge ...
    assert not changed[:, :45].any() and not changed[:, 55:].any()  # ... only at the edge


def test_frames_are_reproducible_from_seed_and_index(bottle):
    a, b = table_frame(bottle, 5, 2, SMALL), table_frame(bottle, 5, 2, SMALL)
    for x, y in [
        (a.frame.depth, b.frame.depth),
        (a.clean_depth, b.clean_depth),
        (a.true_mask, b.true_mask),
        (a.object_in_camera, b.object_in_camera),
        (a.frame.camera_pose, b.frame.camera_pose),
    ]:
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes()
    assert a.stable_pose == b.stable_pose
    for other in (table_frame(bottle, 5, 3, SMALL), table_frame(bottle, 6, 2, SMALL)):
        assert not np.array_equal(other.frame.depth, a.frame.depth, equal_nan=True)
        assert not np.allclose(other.frame.camera_pose, a.frame.camera_pose)
    forced = table_frame(bottle, 5, 2, SMALL, pose=1)  # the same scene draws, another stable pose
    assert forced.stable_pose == 1
    np.testing.assert_allclose(forced.frame.camera_pose[:3, :3], a.frame.camera_pose[:3, :3], atol=1e-12)
    assert np.linalg.norm(forced.object_in_camera[:3, 3]) == pytest.approx(np.linalg.norm(a.object_in_camera[:3, 3]))
    with pytest.raises(ValueError, match="stable poses"):
        table_frame(bottle, 5, 2, SMALL, pose=99)


def test_the_camera_looks_at_the_object_from_within_the_ranges(bottle):
    tiny = default_intrinsics(32, 24)
    for index in range(12):
        s = table_frame(bottle, 7, index, tiny, CLEAN)
        com = s.object_in_camera[:3, 3]  # the centre of mass in the camera frame
        assert 0.5 <= np.linalg.norm(com) <= 0.9
        np.testing.assert_allclose(com[:2], 0.0, atol=1e-12)  # on the optical axis
        cam = s.frame.camera_pose
        tilt = np.degrees(np.arccos(np.clip(-cam[2, 2], -1, 1)))  # optical axis against the table's -z
        assert tilt <= 30 + 1e-9
        assert cam[2, 1] <= 1e-12  # image y never points up from the table
        assert cam[2, 3] > 0.4  # the camera is above the table
    s = table_frame(bottle, 7, 0, tiny, CLEAN, distance=(0.6, 0.6), tilt_deg=(20.0, 20.0))
    assert np.linalg.norm(s.object_in_camera[:3, 3]) == pytest.approx(0.6)
    assert np.degrees(np.arccos(-s.frame.camera_pose[2, 2])) == pytest.approx(20.0)
    tilts = []
    for index in range(200):
        T = random_viewpoint(seeds.rng(0, "frame-scene", index), (0.0, 0.0, 0.1), (0.5, 0.9), (10.0, 30.0))
        d = T[:3, 3] - [0.0, 0.0, 0.1]
        assert 0.5 <= np.linalg.norm(d) <= 0.9
        np.testing.assert_allclose(T[:3, 2], -d / np.linalg.norm(d), atol=1e-12)  # looks at the target
        tilts.append(np.degrees(np.arccos(d[2] / np.linalg.norm(d))))
    assert 10 - 1e-9 <= min(tilts) < 12 and 28 < max(tilts) <= 30 + 1e-9


@pytest.mark.parametrize("tilt", [0.0, 0.3])
def test_look_at_is_a_camera_pose_at_every_tilt(tilt):
    T = look_at([0.1, 0.2, 0.05], 0.7, tilt, 1.0)
    R = T[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(T[:3, 3] + 0.7 * R[:, 2], [0.1, 0.2, 0.05], atol=1e-12)
    np.testing.assert_allclose(R[:, 2] @ [0, 0, -1], np.cos(tilt), atol=1e-12)


def test_default_intrinsics_are_a_d435_that_the_camera_renders():
    k = default_intrinsics()
    assert (k.width, k.height, k.cx, k.cy) == (640, 480, 319.5, 239.5)
    assert k.fx == k.fy and 600 < k.fx < 630
    assert 40 < np.degrees(2 * np.arctan(k.height / 2 / k.fy)) < 45  # the vertical field of view
    for k in (default_intrinsics(), SMALL, default_intrinsics(96, 64, fov_deg=70.0)):
        np.testing.assert_allclose(render_camera(k).intrinsics, k.matrix, rtol=1e-12, atol=1e-9)
    with pytest.raises(ValueError, match="square pixels"):
        render_camera(Intrinsics(600.0, 610.0, 319.5, 239.5, 640, 480))
    with pytest.raises(ValueError, match="square pixels"):
        render_camera(Intrinsics(600.0, 600.0, 320.0, 240.0, 640, 480))


def test_sensor_model_checks_its_fields():
    with pytest.raises(ValueError, match="probability"):
        SensorModel(edge_dropout=1.5)
    with pytest.raises(ValueError, match="lateral_px"):
        SensorModel(lateral_px=-1.0)
    d = np.full((4, 5), 0.5)
    d[0, 0] = np.nan
    out = CLEAN.apply(d, seeds.rng(0, "frame-noise", 0))
    assert out.dtype == np.float32 and np.array_equal(out, d.astype(np.float32), equal_nan=True)


def test_importing_the_module_does_not_import_trimesh():
    code = "import sys, grasp6d.observation.synthetic; assert 'trimesh' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
