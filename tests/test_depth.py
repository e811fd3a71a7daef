"""Depth images: exact depths of a box and a sphere against independent numpy raycasts, the camera
conventions (pose, projection, fixed metric scale), determinism and clear errors.

The truth here is built from the documented conventions alone (grasp6d.geometry.depth docstring), never
from the Rust code: pixel (u, v) has its centre at (u, v), the optical axis at ((W-1)/2, (H-1)/2),
perspective focal length (W/2)/tan(fov/2), orthographic scale W/window; camera at (0, 0, distance)
looking along world -z with image x = world +x and image y = world -y; depth = camera-frame z.
"""

import json

import numpy as np
import pytest
import trimesh
from conftest import benchmark
from scipy.spatial import cKDTree

import grasp6d
from grasp6d import _core
from grasp6d.geometry.depth import Camera, camera_pose, object_in_camera, project, random_rotations, render_depth

TOL = 1e-5  # m, the tolerance on every pixel
CAMERAS = [Camera(), Camera.orthographic(), Camera(width=96, height=64, fov=0.9, distance=0.4)]


def world_rays(cam: Camera, du: float = 0.0, dv: float = 0.0):
    """Per pixel (H, W): world ray origin and direction, direction scaled to camera-frame z = 1
    (so the ray parameter is the depth); optionally through (u + du, v + dv)."""
    W, H = cam.width, cam.height
    u, v = np.meshgrid(np.arange(W) + du, np.arange(H) + dv)
    cx, cy = (W - 1) / 2, (H - 1) / 2
    if cam.projection == "perspective":
        f = W / 2 / np.tan(cam.fov / 2)
        x, y = (u - cx) / f, (v - cy) / f
        o = np.broadcast_to([0.0, 0.0, cam.distance], (H, W, 3))
        d = np.stack([x, -y, -np.ones_like(x)], -1)
    else:
        s = cam.window / W
        x, y = (u - cx) * s, (v - cy) * s
        o = np.stack([x, -y, np.full_like(x, cam.distance)], -1)
        d = np.broadcast_to([0.0, 0.0, -1.0], (H, W, 3))
    return o.reshape(-1, 3), d.reshape(-1, 3)


def box_depth(cam, R, half, du=0.0, dv=0.0):
    """Slab test of every pixel ray against the box of half extents `half` rotated by R."""
    o, d = world_rays(cam, du, dv)
    o, d = o @ R, d @ R  # into the box frame: p_o = R^T p_w (row vectors)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-half - o) / d, (half - o) / d
    t1 = np.where(np.isnan(t1), -np.inf, t1)
    t2 = np.where(np.isnan(t2), np.inf, t2)
    tmin = np.minimum(t1, t2).max(1)
    tmax = np.maximum(t1, t2).min(1)
    # the first surface at depth >= near: the entry, or the exit when near cuts the box
    t = np.where(tmin >= cam.near, tmin, tmax)
    hit = (tmin <= tmax) & (t >= cam.near) & (t <= cam.far)
    return np.where(hit, t, cam.far).reshape(cam.height, cam.width)


def ambiguous(depth_fn, far, eps=1e-4):
    """Pixels whose hit/miss changes when the ray moves by `eps` pixel (about 3e-7 m on the
    object): rays grazing a silhouette, where f32 and f64 may honestly disagree."""
    ref = depth_fn(0.0, 0.0)
    amb = np.zeros(ref.shape, bool)
    for du, dv in ((eps, 0), (-eps, 0), (0, eps), (0, -eps)):
        amb |= (depth_fn(du, dv) < far) != (ref < far)
    return ref, amb


def rotations():
    def rz(a):
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

    return np.concatenate([np.eye(3)[None], rz(0.3)[None], random_rotations(4, seed=11)])


@pytest.fixture(scope="module")
def box():
    size = np.array([0.11, 0.07, 0.05])
    return grasp6d.Object.from_trimesh(trimesh.creation.box(size)), size / 2


@pytest.mark.parametrize("cam", CAMERAS, ids=["perspective", "orthographic", "perspective-96x64"])
def test_box_depth_is_exact_at_every_pixel(box, cam):
    obj, half = box
    R = rotations()
    img = render_depth(obj, R, cam)
    assert img.shape == (len(R), cam.height, cam.width) and img.dtype == np.float32
    n_amb = 0
    for i in range(len(R)):
        want, amb = ambiguous(lambda du, dv, cam=cam, i=i: box_depth(cam, R[i], half, du, dv), cam.far)
        n_amb += amb.sum()
        err = np.abs(img[i] - want)[~amb]
        assert err.max() < TOL, f"rotation {i}: worst {err.max():.2e} m"
        assert (want < cam.far).sum() > 200  # the box is really in view
    assert n_amb <= len(R)  # a grazing ray now and then, no more


def test_near_and_far_clip_the_box(box):
    """A near plane through the box shows its far side; a far plane through it, background."""
    obj, half = box
    R = rotations()[:3]
    for cam in (Camera(near=0.49), Camera(far=0.505), Camera.orthographic(near=0.49)):
        img = render_depth(obj, R, cam)
        for i in range(len(R)):
            want, amb = ambiguous(lambda du, dv, cam=cam, i=i: box_depth(cam, R[i], half, du, dv), cam.far)
            assert (want < cam.far).sum() > 100
            assert np.abs(img[i] - want)[~amb].max() < TOL


def ray_triangles(o, d, tri):
    """Moller-Trumbore in float64: nearest t > 0 of each ray (n,3) against its candidate triangles
    (n, m, 3, 3) (NaN-padded), inf on a miss."""
    a, b, c = tri[:, :, 0], tri[:, :, 1], tri[:, :, 2]
    e1, e2 = b - a, c - a
    dd = np.broadcast_to(d[:, None], e1.shape)
    p = np.cross(dd, e2)
    det = (e1 * p).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = o[:, None] - a
        u = (s * p).sum(-1) * inv
        q = np.cross(s, e1)
        v = (dd * q).sum(-1) * inv
        t = (e2 * q).sum(-1) * inv
    ok = (np.abs(det) > 1e-18) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return np.where(ok, t, np.inf).min(1)


def sphere_mesh_depth(cam, mesh, radius, du=0.0, dv=0.0):
    """Depth of every pixel ray against the tessellated sphere's own triangles (numpy), testing
    for each ray the triangles near where it meets the true sphere."""
    o, d = world_rays(cam, du, dv)
    A, B, C = (d * d).sum(1), (o * d).sum(1), (o * o).sum(1) - radius**2
    disc = B * B - A * C
    out = np.full(len(o), np.inf)
    rays = np.flatnonzero(disc >= 0)  # a ray missing the circumscribed sphere misses the mesh
    entry = o[rays] + d[rays] * ((-B[rays] - np.sqrt(disc[rays])) / A[rays])[:, None]
    tri = mesh.vertices[mesh.faces]
    cen = tri.mean(1)
    circ = np.linalg.norm(tri - cen[:, None], axis=2).max()
    r_in = np.abs((mesh.face_normals * tri[:, 0]).sum(1)).min()
    # the mesh lies in the shell r_in <= |p| <= R: a ray meets it, if at all, within
    # 2 sqrt(R^2 - r_in^2) of where it enters the outer sphere
    reach = 2 * np.sqrt(radius**2 - r_in**2) + circ
    near = cKDTree(cen).query_ball_point(entry, reach)
    m = max(len(n) for n in near)
    cand = np.full((len(rays), m, 3, 3), np.nan)
    for k, n in enumerate(near):
        cand[k, : len(n)] = tri[n]
    out[rays] = ray_triangles(o[rays], d[rays], cand)
    hit = np.isfinite(out) & (out >= cam.near) & (out <= cam.far)
    return np.where(hit, out, cam.far).reshape(cam.height, cam.width), r_in


@pytest.mark.parametrize("cam", CAMERAS[:2], ids=["perspective", "orthographic"])
def test_sphere_depth_matches_its_triangles_and_the_true_sphere(cam):
    radius = 0.08
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    obj = grasp6d.Object.from_trimesh(mesh)
    R = random_rotations(1, seed=5)[0]
    img = render_depth(obj, R, cam)[0]
    # the rendered object is the mesh rotated about its centre of mass (the origin here)
    rotated = trimesh.Trimesh(mesh.vertices @ R.T, mesh.faces, process=False)
    want, amb = ambiguous(lambda du, dv: sphere_mesh_depth(cam, rotated, radius, du, dv)[0], cam.far)
    r_in = sphere_mesh_depth(cam, rotated, radius)[1]
    assert amb.sum() <= 2
    err = np.abs(img - want)[~amb]
    assert err.max() < TOL, f"worst {err.max():.2e} m"
    # Looser, against the true sphere: every hit lies between the circumscribed sphere (radius)
    # and the inscribed one (r_in, the nearest face plane), and no ray missing the outer one hits.
    o, d = world_rays(cam)
    A, B = (d * d).sum(1), (o * d).sum(1)

    def t_of(r):
        return (-B - np.sqrt(np.maximum(B * B - A * ((o * o).sum(1) - r**2), 0))) / A

    outer_hit = (B * B - A * ((o * o).sum(1) - radius**2)) >= 0
    inner_hit = (B * B - A * ((o * o).sum(1) - r_in**2)) >= 0
    z = img.ravel()
    assert np.all(z[~outer_hit] == cam.far)
    assert np.all(z[inner_hit] >= t_of(radius)[inner_hit] - TOL)
    assert np.all(z[inner_hit] <= t_of(r_in)[inner_hit] + TOL)
    assert inner_hit.sum() > 1000


def test_tiles_and_single_rays_give_the_same_images(torus_object):
    R = random_rotations(8, seed=2)
    for cam in CAMERAS:
        kw = cam.to_dict()
        a = _core.render_depth(torus_object.shape, R, kw, traversal="tiles")
        b = _core.render_depth(torus_object.shape, R, kw, traversal="rays")
        diff = np.abs(a - b)
        # rays start at different points in the two (f32 rounding); grazing rays may flip
        assert (diff > TOL).sum() <= 2, diff.max()


def test_same_input_same_image_any_thread_count(torus_object):
    R = random_rotations(6, seed=1)
    a = render_depth(torus_object, R)
    assert np.array_equal(a, render_depth(torus_object, R))
    assert np.array_equal(a, render_depth(torus_object, R, threads=1))
    assert np.array_equal(a, render_depth(torus_object.shape, R, threads=2))  # a bare ObjectShape works too


def shifted(cam, R, dx_px, dy_px, depth):
    """(4, 4) pose: rotation R and a sideways move of (dx_px, dy_px) pixels (image right, down)
    at the given depth."""
    px = depth / (cam.width / 2 / np.tan(cam.fov / 2)) if cam.projection == "perspective" else cam.window / cam.width
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [dx_px * px, -dy_px * px, 0.0]
    return T


def test_footprint_does_not_change_with_position_orthographic(torus_object):
    cam = Camera.orthographic()
    R = random_rotations(1, seed=3)[0]
    a = render_depth(torus_object, R, cam)[0]
    b = render_depth(torus_object, shifted(cam, R, 9, -6, 0), cam)[0]
    # moved by whole pixels: the same image, shifted, depths included (a grazing ray may flip)
    assert (np.abs(a[6:, :-9] - b[:-6, 9:]) > TOL).sum() <= 2
    assert abs(int((a < cam.far).sum()) - int((b < cam.far).sum())) <= 2 and (a < cam.far).sum() > 500


def test_footprint_does_not_change_with_position_perspective():
    cam = Camera()
    f = cam.width / 2 / np.tan(cam.fov / 2)
    top = cam.distance - 0.001  # depth of a 2 mm plate's top face
    # plate edges half-way between pixel centres (the axis is at 63.5), so rounding cannot move them
    wx, wy = 42 * top / f, 24 * top / f
    obj = grasp6d.Object.from_trimesh(trimesh.creation.box((wx, wy, 0.002)))
    masks = []
    for dx, dy in ((0, 0), (20, 0), (-15, 25), (30, -30)):
        img = render_depth(obj, shifted(cam, np.eye(3), dx, dy, top), cam)[0]
        m = img < cam.far
        masks.append(np.roll(m, (-dy, -dx), axis=(0, 1)))
    assert masks[0].sum() == 42 * 24
    for m in masks[1:]:
        assert np.array_equal(m, masks[0])


def test_metric_scale_is_fixed_across_objects():
    """Boxes of different sizes cover exactly the pixels whose centres fall inside them at the
    camera's fixed scale: the camera never adapts to the object."""
    for cam in (Camera.orthographic(), Camera()):
        for s in (0.04, 0.08, 0.17):
            obj = grasp6d.Object.from_trimesh(trimesh.creation.box((s, s, 0.01)))
            got = render_depth(obj, np.eye(3), cam)[0] < cam.far
            # pixel size where the top face is seen (depth distance - 0.005)
            px = (
                cam.window / cam.width
                if cam.projection == "orthographic"
                else (cam.distance - 0.005) * 2 * np.tan(cam.fov / 2) / cam.width
            )
            inside = np.abs(np.arange(cam.width) - (cam.width - 1) / 2) * px <= s / 2
            n = int(inside.sum())
            assert got.sum() == n * n, (cam.projection, s, got.sum(), n)


def test_camera_pose_and_projection_agree_with_the_images(box):
    obj, half = box
    for cam in CAMERAS:
        C = camera_pose(cam)
        np.testing.assert_array_equal(C, [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, cam.distance], [0, 0, 0, 1]])
        R = random_rotations(1, seed=7)[0]
        img = render_depth(obj, R, cam)[0]
        v, u = np.nonzero(img < cam.far)
        z = img[v, u].astype(np.float64)
        # back-project the hit pixels to 3-D with the intrinsics, then project them again
        Kinv = np.linalg.inv(cam.intrinsics)
        uv1 = np.stack([u, v, np.ones_like(u)], -1).astype(float)
        if cam.projection == "perspective":
            p_cam = (uv1 @ Kinv.T) * z[:, None]
        else:
            p_cam = np.concatenate([(uv1 @ Kinv.T)[:, :2], z[:, None]], 1)
        p_world = p_cam @ C[:3, :3].T + C[:3, 3]
        # the points lie on the box surface
        p_obj = p_world @ R
        np.testing.assert_allclose((np.abs(p_obj) / half).max(1), 1.0, atol=1e-3)
        uv, depth = project(cam, p_world, return_depth=True)
        np.testing.assert_allclose(uv, np.stack([u, v], -1), atol=1e-6)
        np.testing.assert_allclose(depth, z, atol=1e-12)
    cam = Camera()
    np.testing.assert_allclose(project(cam, [0.0, 0.0, 0.0]), [(cam.width - 1) / 2, (cam.height - 1) / 2])
    u, v = project(cam, [0.01, 0.02, 0.0])
    assert u > (cam.width - 1) / 2 and v < (cam.height - 1) / 2  # world +x right, +y up


def test_object_in_camera_maps_object_points_to_camera_frame():
    cam = Camera()
    R = random_rotations(3, seed=4)
    T = object_in_camera(R, cam)
    p = np.array([0.01, -0.02, 0.03, 1.0])
    for i in range(3):
        world = R[i] @ p[:3]
        uv, z = project(cam, world, return_depth=True)
        q = T[i] @ p
        f = cam.intrinsics
        np.testing.assert_allclose([f[0, 0] * q[0] / q[2] + f[0, 2], f[1, 1] * q[1] / q[2] + f[1, 2]], uv, atol=1e-9)
        assert abs(q[2] - z) < 1e-12


def test_defaults_fit_objects_up_to_035_m():
    for cam in (Camera(), Camera.orthographic()):
        assert cam.fits(0.175) and not cam.fits(0.3)
        assert cam.background == cam.far
        for bad in (-1.0, float("nan")):
            with pytest.raises(ValueError, match="radius"):
                cam.fits(bad)
    # a 0.35 m object is seen whole in any orientation: no object pixel on the image border
    obj = grasp6d.Object.from_trimesh(trimesh.creation.box((0.2, 0.2, 0.2)))  # 0.346 m diagonal
    assert Camera().fits(obj)
    img = render_depth(obj, random_rotations(16, seed=9))
    border = np.concatenate([img[:, 0], img[:, -1], img[:, :, 0], img[:, :, -1]], 1)
    assert np.all(border == Camera().far)


def test_random_rotations_are_uniform_deterministic_rotations():
    R = random_rotations(20000, seed=42)
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    assert np.array_equal(R, random_rotations(20000, seed=42))
    assert np.array_equal(R[:7], random_rotations(7, seed=42))
    assert not np.array_equal(R[:7], random_rotations(7, seed=43))
    # Haar measure: every entry has mean 0 and variance 1/3; the angle has density (1 - cos)/pi
    assert np.abs(R.mean(0)).max() < 0.02
    np.testing.assert_allclose((R**2).mean(0), 1 / 3, atol=0.01)
    angle = np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert abs(angle.mean() - (np.pi / 2 + 2 / np.pi)) < 0.02
    assert random_rotations(0, seed=1).shape == (0, 3, 3)


def test_camera_dict_roundtrip_and_strictness():
    cam = Camera(width=64, height=48, projection="orthographic", window=0.3)
    d = json.loads(json.dumps(cam.to_dict()))
    assert Camera.from_dict(d) == cam
    with pytest.raises(ValueError, match="unknown keys"):
        Camera.from_dict({**d, "zoom": 2})
    with pytest.raises(ValueError, match="missing keys"):
        Camera.from_dict({k: v for k, v in d.items() if k != "far"})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"width": 0}, "width"),
        ({"height": 10.5}, "height"),
        ({"fov": 4.0}, "fov"),
        ({"fov": float("nan")}, "fov"),
        ({"distance": -1.0}, "distance"),
        ({"near": 2.0, "far": 1.0}, "near"),
        ({"near": 0.0}, "near > 0"),
        ({"projection": "fisheye"}, "projection"),
        ({"projection": "orthographic", "window": 0.0}, "window"),
        ({"width": -5}, "width must be a positive"),
        ({"height": 2**70}, "height must be a positive"),
        ({"window": float("nan")}, "window must be finite"),  # unused by a perspective camera, but stored
        ({"far": 1e40}, "float32"),
    ],
)
def test_bad_cameras_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Camera(**kwargs)


def test_bad_inputs_raise_clear_errors(box):
    obj, _ = box
    R = random_rotations(3, seed=0)
    bad = R.copy()
    bad[1, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"rotations\[1\] has non-finite"):
        render_depth(obj, bad)
    with pytest.raises(ValueError, match="shape"):
        render_depth(obj, np.zeros((3, 3, 4)))
    with pytest.raises(ValueError, match="shape"):
        render_depth(obj, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not a rotation"):
        render_depth(obj, R * 1.1)
    with pytest.raises(ValueError, match="not a rotation"):
        render_depth(obj, -R)  # a reflection
    T = np.zeros((1, 4, 4))
    T[0, :3, :3], T[0, 3] = np.eye(3), [0, 0, 1, 2]
    with pytest.raises(ValueError, match="bottom row"):
        render_depth(obj, T)
    with pytest.raises(ValueError, match="numeric"):
        render_depth(obj, np.array([["a"] * 3] * 3))
    with pytest.raises(ValueError, match="threads"):
        render_depth(obj, R, threads=0)
    with pytest.raises(TypeError, match="Camera"):
        render_depth(obj, R, camera={"width": 128})
    with pytest.raises(TypeError):
        render_depth("not an object", R)
    with pytest.raises(ValueError, match="points"):
        project(Camera(), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="not finite"):
        project(Camera(), [[np.inf, 0, 0]])
    with pytest.raises(ValueError, match="seed"):
        random_rotations(3, seed=-1)
    with pytest.raises(ValueError, match="k must"):
        random_rotations(-1, seed=0)
    assert render_depth(obj, np.zeros((0, 3, 3))).shape == (0, 128, 128)


def test_bench_geometry_runs_small(tmp_path, capsys):
    bench_geometry = benchmark("bench_geometry")

    out = tmp_path / "bench.json"
    assert (
        bench_geometry.main(
            ["--images", "4", "--poses", "50", "--qualified", "5", "--min-time", "0", "--json", str(out)]
        )
        == 0
    )
    r = json.loads(out.read_text())
    assert r["triangles"] == 16384
    assert r["depth"]["ours_1_thread"] > 0 and r["queries"]["distance_queries_per_s_1_thread"] > 0
    if "open3d_1_thread" in r["depth"]:
        assert r["depth"]["pixels_differing_over_1e-4_m"] <= 4
    assert "images/s" in capsys.readouterr().out


def test_fixture_is_the_generated_knot():
    FIXTURE, knot_mesh = benchmark("bench_geometry").FIXTURE, benchmark("bench_geometry").knot_mesh
    stored = trimesh.load(FIXTURE, process=False)
    fresh = knot_mesh()
    assert len(stored.faces) == 16384 and stored.is_watertight
    np.testing.assert_array_equal(stored.faces, fresh.faces)
    np.testing.assert_allclose(stored.vertices, fresh.vertices, atol=1e-7)  # stored as float32
