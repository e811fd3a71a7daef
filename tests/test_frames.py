"""Depth frames from files, and a frame's support plane and object, on analytic scenes: an exact
numpy raycaster of the table (the plane z = 0 of the world), spheres, boxes, finite cylinders and a
torus (a mug's handle), seen by a 640 x 480 pinhole camera 0.5 to 0.9 m from its target, tilted 0
to 30 degrees from looking straight down. World: z up, metres."""

import math

import numpy as np
import pytest
from PIL import Image

from grasp6d._internal import seeds
from grasp6d.observation.frame import Frame, FrameError, Intrinsics, load_depth
from grasp6d.observation.segment import Plane, Segmentation, fit_plane, segment

#: A 640 x 480 depth camera (about 63 degrees horizontally).
K = Intrinsics(fx=520.0, fy=520.0, cx=319.5, cy=239.5, width=640, height=480)
Z = np.array([0.0, 0.0, 1.0])


# --- the raycaster: each primitive's `hit(o, d)` is the ray parameter t of the nearest hit of the
# rays o + t d (inf where none); d has unit camera z, so t is the pixel's depth.


def frame_of(axis) -> np.ndarray:
    """A rotation whose third column is the unit `axis` (columns: a local frame in the world)."""
    w = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    a = np.array([1.0, 0.0, 0.0]) if abs(w[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(a, w)
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(w, u), w])


def nearest(*ts) -> np.ndarray:
    """The smallest positive of candidate ray parameters (NaN and t <= 0 count as no hit)."""
    t = np.stack(ts)
    t = np.where(np.isfinite(t) & (t > 1e-9), t, np.inf)
    return t.min(axis=0)


class Table:
    def hit(self, o, d):
        with np.errstate(divide="ignore", invalid="ignore"):
            return nearest(-o[2] / d[:, 2])


class Sphere:
    def __init__(self, centre, radius):
        self.c, self.r = np.asarray(centre, dtype=np.float64), radius
        self.bound = radius  # the radius of a sphere about c that holds it

    def hit(self, o, d):
        oc = o - self.c
        a, b, c = np.einsum("ij,ij->i", d, d), 2 * d @ oc, oc @ oc - self.r**2
        with np.errstate(invalid="ignore"):
            return nearest((-b - np.sqrt(b * b - 4 * a * c)) / (2 * a))


class Box:
    """A box standing on its face: centre, half sizes and a turn about the vertical."""

    def __init__(self, centre, half, yaw=0.0):
        self.c, self.h = np.asarray(centre, dtype=np.float64), np.asarray(half, dtype=np.float64)
        c, s = math.cos(yaw), math.sin(yaw)
        self.R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.bound = float(np.linalg.norm(half))

    def hit(self, o, d):
        ol, dl = (o - self.c) @ self.R, d @ self.R
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-self.h - ol) / dl, (self.h - ol) / dl
            near, far = np.minimum(t1, t2).max(axis=1), np.maximum(t1, t2).min(axis=1)
            return nearest(np.where(far >= near, near, np.inf))


class Cylinder:
    """A solid finite cylinder: centre, radius, half length and axis."""

    def __init__(self, centre, radius, half_length, axis=Z):
        self.c, self.r, self.hl, self.R = np.asarray(centre, dtype=np.float64), radius, half_length, frame_of(axis)
        self.bound = math.hypot(radius, half_length)

    def hit(self, o, d):
        ol, dl = (o - self.c) @ self.R, d @ self.R
        a = dl[:, 0] ** 2 + dl[:, 1] ** 2
        b = 2 * (ol[0] * dl[:, 0] + ol[1] * dl[:, 1])
        c = ol[0] ** 2 + ol[1] ** 2 - self.r**2
        with np.errstate(divide="ignore", invalid="ignore"):
            side = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
            side[np.abs(ol[2] + side * dl[:, 2]) > self.hl] = np.inf
            caps = []
            for end in (-self.hl, self.hl):
                t = (end - ol[2]) / dl[:, 2]
                x, y = ol[0] + t * dl[:, 0], ol[1] + t * dl[:, 1]
                caps.append(np.where(x * x + y * y <= self.r**2, t, np.inf))
        return nearest(side, *caps)


class Torus:
    """A torus: centre, radius of the ring, radius of the tube and the ring's axis. Exact: the
    quartic's roots are the eigenvalues of its companion matrix, polished by Newton steps."""

    def __init__(self, centre, ring, tube, axis=Z):
        self.c, self.a, self.b, self.R = np.asarray(centre, dtype=np.float64), ring, tube, frame_of(axis)
        self.bound = ring + tube

    def hit(self, o, d):
        t = np.full(len(d), np.inf)
        scale = np.linalg.norm(d, axis=1)
        u = (d @ self.R) / scale[:, None]
        ol = (o - self.c) @ self.R
        k0 = u @ ol  # start each ray where it enters the bounding sphere, for well-scaled roots
        disc = k0**2 - ol @ ol + (self.a + self.b) ** 2
        rays = np.flatnonzero(disc > 0)
        s0 = np.maximum(-k0[rays] - np.sqrt(disc[rays]), 0.0)
        p, u = ol + s0[:, None] * u[rays], u[rays]
        A2, k, G = self.a**2, np.einsum("ij,ij->i", p, u), np.einsum("ij,ij->i", p, p) + self.a**2 - self.b**2
        c3, c2 = 4 * k, 4 * k * k + 2 * G - 4 * A2 * (u[:, 0] ** 2 + u[:, 1] ** 2)
        c1 = 4 * k * G - 8 * A2 * (p[:, 0] * u[:, 0] + p[:, 1] * u[:, 1])
        c0 = G * G - 4 * A2 * (p[:, 0] ** 2 + p[:, 1] ** 2)
        M = np.zeros((len(rays), 4, 4))
        M[:, 0] = -np.stack([c3, c2, c1, c0], axis=1)
        M[:, [1, 2, 3], [0, 1, 2]] = 1.0
        roots = np.linalg.eigvals(M)
        s = np.where(np.abs(roots.imag) < 1e-4 * (self.a + self.b), roots.real, np.inf)
        s = np.sort(np.where(s > 0, s, np.inf), axis=1)[:, 0]
        hit = np.isfinite(s)
        for _ in range(4):
            x, y = p[hit, 0] + s[hit] * u[hit, 0], p[hit, 1] + s[hit] * u[hit, 1]
            q = s[hit] ** 2 + c3[hit] / 2 * s[hit] + G[hit]
            f = q * q - 4 * A2 * (x * x + y * y)
            df = 2 * q * (2 * s[hit] + c3[hit] / 2) - 8 * A2 * (x * u[hit, 0] + y * u[hit, 1])
            s[hit] -= f / df
        t[rays] = (s0 + s) / scale[rays]
        return nearest(t)

    def distance(self, x):
        """Distance of world points (n, 3) from the torus's surface."""
        xl = (x - self.c) @ self.R
        return np.abs(np.hypot(np.hypot(xl[:, 0], xl[:, 1]) - self.a, xl[:, 2]) - self.b)


def camera(distance, tilt_deg, azimuth_deg=0.0, target=(0.0, 0.0, 0.04)) -> np.ndarray:
    """The pose (4, 4) of a camera `distance` from `target`, looking at it, tilted `tilt_deg` from
    straight down, from the side of azimuth `azimuth_deg`; the image's down is toward the camera."""
    th, ph = math.radians(tilt_deg), math.radians(azimuth_deg)
    toward = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
    centre = np.asarray(target) + distance * toward
    z = -toward
    h = np.array([math.cos(ph), math.sin(ph), 0.0])
    y = h - (h @ z) * z
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.column_stack([np.cross(y, z), y, z]), centre
    return T


def render(objects, pose, noise=0.0, index=0):
    """Depth (H, W) float32 of the table and `objects` from the camera at `pose`, NaN where no
    surface, with Gaussian noise of `noise` (m) along the view; and the label (H, W) of what each
    pixel sees: -1 nothing, 0 the table, i the i-th object."""
    d = K.rays().reshape(-1, 3) @ pose[:3, :3].T
    o = pose[:3, 3]
    t = np.full((1 + len(objects), len(d)), np.inf)
    t[0] = Table().hit(o, d)
    for i, p in enumerate(objects, 1):  # only the rays that pass within the object's bounding sphere
        near = np.linalg.norm(np.cross(p.c - o, d), axis=1) < p.bound * np.linalg.norm(d, axis=1)
        t[i, near] = p.hit(o, d[near])
    label = np.argmin(t, axis=0)
    depth = t[label, np.arange(len(d))]
    label[~np.isfinite(depth)] = -1
    if noise:
        depth = depth + seeds.rng(0, "frame-noise", index).normal(0.0, noise, size=depth.shape)
    return depth.reshape(K.shape).astype(np.float32), label.reshape(K.shape)


def true_plane(pose) -> tuple[np.ndarray, float]:
    """The table's plane in the camera frame: normal toward the camera, offset its height."""
    return pose[:3, :3].T @ Z, float(pose[2, 3])


def iou(a, b) -> float:
    return np.count_nonzero(a & b) / np.count_nonzero(a | b)


BOX = [Box((0.0, 0.0, 0.05), (0.04, 0.03, 0.05), yaw=0.35)]
CYLINDER = [Cylinder((0.0, 0.0, 0.06), 0.035, 0.06)]
SPHERE = [Sphere((0.0, 0.0, 0.045), 0.045)]
LYING = [Cylinder((0.0, 0.0, 0.03), 0.03, 0.075, axis=(math.cos(0.5), math.sin(0.5), 0.0))]
MUG = [Cylinder((0.0, 0.0, 0.05), 0.04, 0.05), Torus((0.04, 0.0, 0.058), 0.024, 0.006, axis=(0.0, 1.0, 0.0))]
#: a bar lying across another (a knot's crossing: one object that hides part of itself)
CROSS = [
    Cylinder((0.0, 0.0, 0.015), 0.015, 0.1, axis=(1.0, 0.0, 0.0)),
    Cylinder((0.0, 0.0, 0.045), 0.015, 0.1, axis=(0, 1, 0)),
]
RING = [Torus((0.0, 0.0, 0.012), 0.045, 0.012)]  # lying flat: the table shows through its middle
SINGLES = {
    "box": BOX,
    "cylinder": CYLINDER,
    "sphere": SPHERE,
    "lying cylinder": LYING,
    "mug": MUG,
    "cross": CROSS,
    "ring": RING,
}
#: the height (m) of each single object's top
TOPS = {"box": 0.1, "cylinder": 0.12, "sphere": 0.09, "lying cylinder": 0.06, "mug": 0.1, "cross": 0.06, "ring": 0.024}
#: (distance, tilt, azimuth) of the cameras the single objects are seen from
VIEWS = [(0.5, 0.0, 0.0), (0.7, 15.0, 90.0), (0.9, 30.0, 0.0), (0.6, 30.0, 200.0)]


def test_the_raycaster_is_exact():
    pose = camera(0.6, 20.0, 30.0)
    depth, label = render([*MUG, Sphere((0.1, 0.05, 0.03), 0.03)], pose)
    x = (K.rays() * depth[..., None].astype(np.float64)) @ pose[:3, :3].T + pose[:3, 3]
    assert np.abs(x[label == 0][:, 2]).max() < 1e-6  # the table
    assert np.abs(MUG[1].distance(x[label == 2])).max() < 1e-6
    assert np.abs(np.linalg.norm(x[label == 3] - [0.1, 0.05, 0.03], axis=1) - 0.03).max() < 1e-6
    assert np.count_nonzero(label == 2) > 100 and np.count_nonzero(label == 3) > 100


@pytest.mark.parametrize("noise", [0.0, 0.002])
@pytest.mark.parametrize("view", VIEWS)
def test_the_plane_matches_the_table(view, noise):
    pose = camera(*view)
    depth, label = render(CYLINDER, pose, noise)
    s = segment(Frame.from_arrays(depth, K))
    n, offset = true_plane(pose)
    assert np.abs(s.plane.normal - n).max() < 1e-3
    assert abs(s.plane.offset - offset) < 1e-3
    assert s.plane.offset > 0 and s.plane.height(np.zeros((1, 3)))[0] > 0  # the camera is above it
    assert iou(s.table, label == 0) > 0.95


@pytest.mark.parametrize("noise", [0.0, 0.002])
@pytest.mark.parametrize("view", VIEWS)
@pytest.mark.parametrize("shape", list(SINGLES))
def test_a_single_object_is_its_true_pixels(shape, view, noise):
    pose = camera(*view)
    depth, label = render(SINGLES[shape], pose, noise)
    s = segment(Frame.from_arrays(depth, K))
    assert isinstance(s, Segmentation)
    truth = label >= 1
    assert iou(s.mask, truth) > 0.95
    assert s.pixels == np.count_nonzero(s.mask)
    assert not (s.mask & s.table).any()
    # the visible centroid, in the world, is over the object's footprint, under its top
    c = pose[:3, :3] @ s.centroid + pose[:3, 3]
    top = TOPS[shape] + 5 * noise + 1e-6
    assert np.hypot(c[0], c[1]) < 0.05 and 0 < c[2] < top
    assert TOPS[shape] - 1e-3 < s.top < top


def test_the_object_nearest_the_centre_is_chosen():
    pose = camera(0.7, 10.0)
    depth, label = render(
        [*CYLINDER, Sphere((0.15, 0.12, 0.04), 0.04), Box((-0.2, 0.1, 0.02), (0.03, 0.03, 0.02))], pose
    )
    s = segment(Frame.from_arrays(depth, K))
    assert iou(s.mask, label == 1) > 0.95


def test_segmentation_is_deterministic_under_its_seed():
    depth, _ = render(MUG, camera(0.8, 25.0, 40.0), noise=0.002)
    frame = Frame.from_arrays(depth, K)
    a, b = segment(frame, seed=3), segment(frame, seed=3)
    assert a.plane == b.plane and np.array_equal(a.mask, b.mask) and np.array_equal(a.table, b.table)
    P, _ = frame.points()
    (p1, i1), (p2, i2) = fit_plane(P, seed=5), fit_plane(P, seed=5)
    assert p1 == p2 and np.array_equal(i1, i2)


def test_the_table_is_found_under_a_large_object():
    g = seeds.rng(0, "frame-scene", 1)
    n = np.array([0.0, -0.5, -1.0]) / math.sqrt(1.25)
    table = g.uniform(-0.3, 0.3, (7000, 3))
    table -= np.outer(table @ n + 0.6, n)  # onto n . p + 0.6 = 0, n toward the camera
    blob = g.normal(0.0, 0.03, (3000, 3)) + np.array([0.0, 0.0, 0.55])
    plane, inliers = fit_plane(np.vstack([table, blob]), seed=0)
    assert np.abs(plane.normal - n).max() < 1e-9 and abs(plane.offset - 0.6) < 1e-9
    assert inliers[:7000].all() and np.count_nonzero(inliers[7000:]) < 300


def test_a_mask_given_is_the_object():
    pose = camera(0.7, 20.0)
    depth, label = render(TWO_CYLINDERS, pose, noise=0.002)
    mask = label == 2
    s = segment(Frame.from_arrays(depth, K, mask=mask))
    assert np.array_equal(s.mask, mask & np.isfinite(depth))
    assert not (s.table & mask).any()
    n, offset = true_plane(pose)
    assert np.abs(s.plane.normal - n).max() < 1e-3 and abs(s.plane.offset - offset) < 1e-3
    with pytest.raises(FrameError, match="the mask holds 0 pixels"):
        segment(Frame.from_arrays(depth, K, mask=np.zeros(K.shape, dtype=bool)))
    with pytest.raises(FrameError, match="the frame's mask must be a bool array"):
        segment(Frame(depth, K, mask=mask[1:]))


def test_a_plane_given_replaces_the_fit():
    pose = camera(0.6, 10.0)
    depth, label = render(SPHERE, pose)
    n, offset = true_plane(pose)
    s = segment(Frame.from_arrays(depth, K), plane=Plane(n, offset))
    assert s.plane == Plane(n, offset) and iou(s.mask, label == 1) > 0.95


def test_a_plane_round_trips_and_refuses_a_non_unit_normal():
    p = Plane(np.array([0.0, -0.6, -0.8]), 0.7)
    assert Plane.from_dict(p.to_dict()) == p
    assert p.height(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.875]])) == pytest.approx([0.7, 0.0])
    with pytest.raises(ValueError, match="unit"):
        Plane(np.array([0.0, 0.0, 2.0]), 0.5)


# --- the errors


TWO_CYLINDERS = [Cylinder((-0.035, 0.0, 0.05), 0.035, 0.05), Cylinder((0.035, 0.0, 0.06), 0.035, 0.06)]
TWO_SPHERES = [Sphere((-0.04, 0.0, 0.04), 0.04), Sphere((0.04, 0.0, 0.04), 0.04)]
BOX_AND_CYLINDER = [Box((-0.045, 0.0, 0.04), (0.045, 0.05, 0.04)), Cylinder((0.03, 0.0, 0.075), 0.03, 0.075)]
#: Views of the pairs above (in contact along the world's x) that show where they meet. A camera
#: looking along x sees the nearer of two hide their contact, and the table behind it: nothing
#: in the frame then tells them from one object with a hidden middle, and they are not refused
#: (a known limit: pass the object's mask there).
CONTACT_VIEWS = [(0.5, 0.0, 0.0), (0.7, 15.0, 90.0), (0.9, 30.0, 100.0), (0.6, 30.0, 250.0)]


@pytest.mark.parametrize("noise", [0.0, 0.002])
@pytest.mark.parametrize("view", CONTACT_VIEWS)
@pytest.mark.parametrize("scene", [TWO_CYLINDERS, TWO_SPHERES, BOX_AND_CYLINDER], ids=["cylinders", "spheres", "box"])
def test_two_objects_in_contact_are_refused(scene, view, noise):
    depth, _ = render(scene, camera(*view), noise)
    with pytest.raises(
        FrameError, match=r"two objects touch: the object nearest the centre splits into \d parts of [\d,]+ and"
    ):
        segment(Frame.from_arrays(depth, K))


def test_no_plane_is_refused():
    v, u = np.indices(K.shape)
    depth = 0.7 + 0.15 * np.sin(u / 9.0) * np.sin(v / 9.0) + 0.0004 * u  # an egg box: no plane holds 20 %
    with pytest.raises(FrameError, match=r"no support plane found: the largest plane holds \d % of the 307,200 points"):
        segment(Frame.from_arrays(depth, K))


def test_no_object_is_refused():
    depth, _ = render([], camera(0.7, 20.0))
    with pytest.raises(FrameError, match="no object above the support plane: 0 pixels stand more than 8 mm above it;"):
        segment(Frame.from_arrays(depth, K))
    depth, _ = render([], camera(0.7, 20.0), noise=0.002)  # a few pixels of noise, none in a group
    with pytest.raises(FrameError, match=r"no object above the support plane: \d+ pixels .* \(none in a group of 50"):
        segment(Frame.from_arrays(depth, K))
    depth, _ = render([Sphere((0.0, 0.0, -0.05), 0.062)], camera(0.7, 0.0))  # a cap 12 mm high, 600 px
    with pytest.raises(FrameError, match=r"no object above the support plane: [\d,]+ pixels stand more than 20 mm"):
        segment(Frame.from_arrays(depth, K), min_height=0.02)


def test_an_object_cut_by_the_border_is_refused():
    pose = camera(0.6, 0.0)  # the image's x is the world's y
    depth, label = render([Cylinder((0.0, 0.35, 0.06), 0.035, 0.06)], pose)
    assert (label[:, -1] == 1).any()
    with pytest.raises(
        FrameError, match=r"the object touches the image border \([\d,]+ pixels on the edge\): it is cut off"
    ):
        segment(Frame.from_arrays(depth, K))


def test_wrong_units_and_holes_are_refused():
    depth, _ = render(CYLINDER, camera(0.7, 20.0))
    with pytest.raises(FrameError, match=r"depths look like millimetres given as metres \(median 7\d\d\.\d m\)"):
        Frame.from_arrays(depth * 1000, K)
    with pytest.raises(FrameError, match="depths look like metres scaled twice"):
        Frame.from_arrays(depth * 0.001, K)
    holes = np.full(K.shape, np.nan, dtype=np.float32)
    holes[:10, :40] = 0.7
    with pytest.raises(FrameError, match="the frame is all holes: 400 of 307,200 pixels have a depth"):
        Frame.from_arrays(holes, K)
    for bad in (depth * 1000, holes):  # segment checks a frame made without from_arrays
        with pytest.raises(FrameError, match=r"millimetres|all holes"):
            segment(Frame(bad, K))


# --- frames from arrays and files


def test_from_arrays_checks_its_inputs():
    depth, _ = render(CYLINDER, camera(0.7, 20.0))
    raw = depth.astype(np.float64)
    raw[0, 0] = 0.0
    f = Frame.from_arrays(raw, K)
    assert f.depth.dtype == np.float32 and np.isnan(f.depth[0, 0]) and f.valid.sum() == K.width * K.height - 1
    raw[1, 1] = 5.0
    assert f.depth[1, 1] != 5.0  # a copy
    with pytest.raises(
        FrameError, match=r"depth has shape \(480, 639\) but the intrinsics are for \(H, W\) = \(480, 640\)"
    ):
        Frame.from_arrays(depth[:, 1:], K)
    neg = depth.copy()
    neg[5:7, 5] = -0.7
    with pytest.raises(FrameError, match="2 pixels have a negative depth"):
        Frame.from_arrays(neg, K)
    sheared = np.eye(4)
    sheared[0, 1] = 0.2
    with pytest.raises(FrameError, match="camera_pose"):
        Frame.from_arrays(depth, K, camera_pose=sheared)
    with pytest.raises(FrameError, match="one 4x4"):
        Frame.from_arrays(depth, K, camera_pose=np.eye(3))
    with pytest.raises(FrameError, match="mask must be a bool array"):
        Frame.from_arrays(depth, K, mask=np.ones(K.shape, dtype=np.uint8))
    with pytest.raises(FrameError, match="depth must be numeric"):
        Frame.from_arrays(np.full(K.shape, "a"), K)
    pose = camera(0.7, 20.0)
    assert np.array_equal(Frame.from_arrays(depth, K, camera_pose=pose).camera_pose, pose)


def test_load_depth_reads_png_millimetres_and_npy_metres(tmp_path):
    depth, _ = render(MUG, camera(0.8, 30.0))
    depth[:3] = np.nan
    mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    Image.fromarray(mm).save(tmp_path / "d.png")
    z = load_depth(tmp_path / "d.png")
    assert z.dtype == np.float32 and z.shape == K.shape
    assert np.array_equal(np.isnan(z), mm == 0)
    assert np.nanmax(np.abs(z - depth)) < 0.0006
    np.save(tmp_path / "m.npy", depth)
    assert np.array_equal(load_depth(tmp_path / "m.npy"), depth, equal_nan=True)
    np.save(tmp_path / "u.npy", mm)
    assert np.nanmax(np.abs(load_depth(tmp_path / "u.npy", depth_scale=0.001) - depth)) < 0.0006
    assert np.allclose(load_depth(tmp_path / "u.npy", depth_scale=0.0001), z / 10, equal_nan=True)
    segment(Frame.from_arrays(z, K))  # a usable frame


def test_load_depth_refuses_what_is_not_a_depth_image(tmp_path):
    with pytest.raises(FileNotFoundError, match="no depth file"):
        load_depth(tmp_path / "none.png")
    Image.fromarray(np.full((48, 64), 100, dtype=np.uint8)).save(tmp_path / "8bit.png")
    with pytest.raises(FrameError, match="depth PNGs must be 16-bit"):
        load_depth(tmp_path / "8bit.png")
    Image.fromarray(np.zeros((48, 64, 3), dtype=np.uint8)).save(tmp_path / "rgb.png")
    with pytest.raises(FrameError, match="depth PNGs must be 16-bit"):
        load_depth(tmp_path / "rgb.png")
    (tmp_path / "d.jpg").write_bytes(b"")
    with pytest.raises(FrameError, match=r"must be \.npy .* or a 16-bit \.png"):
        load_depth(tmp_path / "d.jpg")
    np.save(tmp_path / "c.npy", np.ones((48, 64, 3), dtype=np.float32))
    with pytest.raises(FrameError, match=r"one \(H, W\) image, got shape \(48, 64, 3\)"):
        load_depth(tmp_path / "c.npy")
    np.save(tmp_path / "n.npy", -np.ones((48, 64), dtype=np.float32))
    with pytest.raises(FrameError, match="negative depth"):
        load_depth(tmp_path / "n.npy")
    with pytest.raises(ValueError, match="depth_scale"):
        load_depth(tmp_path / "n.npy", depth_scale=0)
