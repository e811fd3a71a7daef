"""Synthetic depth frames of a mesh resting on a table, for the studies and tests of the mesh-free
pipeline: the object in one of its stable poses, a camera at a random distance and tilt looking at
its centre of mass, the object raycast by the Rust core (`grasp6d.geometry.depth.render_depth`, one
ray per pixel), the table an exact infinite plane, then a published sensor noise model.

Table frame: z up, the table is the plane z = 0, the object's centre of mass lies above the origin.
Camera frame: OpenCV's, as in `frame` (x right, y down in the image, z along the view). A frame is
reproducible bit for bit from (seed, index): the scene draws from the stream "frame-scene", the
sensor from "frame-noise".
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from .._internal import seeds
from .._internal.checks import as_count, as_seed, is_number
from ..geometry.depth import Camera, camera_pose, render_depth
from ..objects.mesh import Object
from .frame import Frame, Intrinsics

#: Horizontal field of view (degrees) of `default_intrinsics`: an Intel RealSense D435's depth
#: aligned to its colour stream at 640 x 480 (fx = fy of about 615 px, as librealsense reports for
#: that mode; about 42.6 degrees vertically).
D435_FOV_DEG = 55.0
#: Depth range (m) in which the synthetic camera sees surfaces: near as the study's brief sets it;
#: far the top of the D435's ideal range in Intel's datasheet. Anything farther reads NaN.
NEAR, FAR = 0.1, 3.0

# stable poses of each object (all of them, most probable first), computed once per object
_STABLE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def stable_poses(obj: Object, max_poses: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """The object's resting poses on a table, most probable first: (k, 4, 4) transforms of the object
    frame into the table frame (z up, lowest point on z = 0, centre of mass above the origin) and the
    probability (k,) that a random drop comes to rest in each (they sum to at most 1: the poses past
    `max_poses` are left out).

    trimesh's quasi-static drop model on the convex hull. With ``sigma=0`` its one sample of the
    centre of mass is the centre of mass itself, so the result depends on no random draw."""
    if as_count(max_poses, "max_poses") < 1:
        raise ValueError(f"max_poses must be at least 1, got {max_poses}")
    if obj not in _STABLE:
        import trimesh.poses  # cost: trimesh takes ~2 s to import

        hull = obj.mesh.convex_hull
        # trimesh re-samples the centre of mass until it is strictly inside the hull: never, for a
        # flat mesh, so check first
        if not np.all(np.einsum("ij,ij->i", -hull.triangles_center, hull.face_normals) < 0):
            raise ValueError(f"{obj.name}: the centre of mass is not inside the convex hull (a flat mesh?)")
        T, p = trimesh.poses.compute_stable_poses(
            obj.mesh, center_mass=np.zeros(3), sigma=0.0, n_samples=1, threshold=0.0
        )
        if len(T) == 0:
            raise ValueError(f"{obj.name}: trimesh found no stable pose")
        _STABLE[obj] = (np.asarray(T, dtype=np.float64), np.asarray(p, dtype=np.float64))
    T, p = _STABLE[obj]
    return T[:max_poses].copy(), p[:max_poses].copy()


@dataclass(frozen=True)
class SensorModel:
    """A depth sensor's errors, after Nguyen, Izadi and Lovell (2012), "Modeling Kinect sensor noise
    for improved 3D reconstruction and tracking" (3DIMPVT): axial noise sigma_z(z) = axial_base +
    axial_quadratic (z - axial_offset)^2 and a lateral noise of `lateral_px` pixels; with dropouts at
    depth edges, random dropouts and quantisation, which their paper does not model. Their
    surface-angle terms are left out (the renderer gives no normals). `SensorModel.none()` is a
    perfect sensor."""

    axial_base: float = 0.0012  # m: Nguyen et al. 2012, axial sigma at its minimum (z = 0.4 m)
    axial_quadratic: float = 0.0019  # 1/m: Nguyen et al. 2012, growth of the axial sigma with (z - 0.4 m)^2
    axial_offset: float = 0.4  # m: Nguyen et al. 2012, the depth of the smallest axial sigma
    lateral_px: float = 0.8  # pixels: Nguyen et al. 2012, the constant term of their lateral sigma
    edge_threshold: float = 0.02  # m: this project's choice: a neighbour this much nearer or farther is an edge
    edge_dropout: float = 0.5  # this project's choice: the chance that an edge pixel reads nothing
    random_dropout: float = 0.005  # this project's choice: a small rate of isolated missing pixels
    quantum: float = 0.001  # m: the RealSense D400's default depth unit (librealsense's depth scale)

    def __post_init__(self):
        for name in ("axial_base", "axial_quadratic", "axial_offset", "lateral_px", "edge_threshold", "quantum"):
            v = getattr(self, name)
            if not (is_number(v) and math.isfinite(v) and v >= 0):
                raise ValueError(f"sensor: {name} must be a finite number >= 0, got {v!r}")
        for name in ("edge_dropout", "random_dropout"):
            v = getattr(self, name)
            if not (is_number(v) and 0 <= v <= 1):
                raise ValueError(f"sensor: {name} is a probability, in [0, 1], got {v!r}")

    @classmethod
    def none(cls) -> SensorModel:
        """A perfect sensor: `apply` returns the clean depth (as float32)."""
        return cls(
            axial_base=0.0, axial_quadratic=0.0, lateral_px=0.0, edge_dropout=0.0, random_dropout=0.0, quantum=0.0
        )

    def sigma_z(self, z) -> np.ndarray:
        """The axial standard deviation (m) at depth z (m)."""
        return self.axial_base + self.axial_quadratic * (np.asarray(z, dtype=np.float64) - self.axial_offset) ** 2

    def apply(self, depth, rng: np.random.Generator) -> np.ndarray:
        """The depth image (H, W) float32 the sensor reads of the clean `depth` (H, W) (m, NaN where
        nothing is seen), NaN where it drops a pixel. In order: lateral noise (each pixel reads the
        clean image at an offset drawn N(0, lateral_px) per axis, rounded to a whole pixel: ragged
        edges), dropouts (at pixels with a 4-neighbour more than `edge_threshold` away in that image,
        and at random), axial noise, quantisation to multiples of `quantum`."""
        d = np.array(depth, dtype=np.float64)  # a copy: the caller's image is never changed
        if d.ndim != 2:
            raise ValueError(f"depth must be an (H, W) image, got shape {d.shape}")
        H, W = d.shape
        if self.lateral_px > 0:
            off = np.rint(rng.normal(0.0, self.lateral_px, (2, H, W))).astype(np.intp)
            d = d[np.clip(np.arange(H)[:, None] + off[0], 0, H - 1), np.clip(np.arange(W)[None, :] + off[1], 0, W - 1)]
        drop = np.zeros((H, W), dtype=bool)
        if self.edge_dropout > 0:
            drop |= depth_edges(d, self.edge_threshold) & (rng.random((H, W)) < self.edge_dropout)
        if self.random_dropout > 0:
            drop |= rng.random((H, W)) < self.random_dropout
        if self.axial_base > 0 or self.axial_quadratic > 0:
            d = d + self.sigma_z(d) * rng.standard_normal((H, W))
        if self.quantum > 0:
            d = np.rint(d / self.quantum) * self.quantum
        d[drop] = np.nan
        return d.astype(np.float32)


def depth_edges(depth: np.ndarray, threshold: float) -> np.ndarray:
    """(H, W) bool: the pixels with a 4-neighbour whose depth differs by more than `threshold` (m);
    a missing (NaN) neighbour makes no edge."""
    d = np.asarray(depth, dtype=np.float64)
    e = np.zeros(d.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        dv = np.abs(np.diff(d, axis=0)) > threshold
        du = np.abs(np.diff(d, axis=1)) > threshold
    e[:-1] |= dv
    e[1:] |= dv
    e[:, :-1] |= du
    e[:, 1:] |= du
    return e


def look_at(target, distance: float, tilt: float, azimuth: float) -> np.ndarray:
    """The pose (4, 4) in the table frame of a camera `distance` m from `target`, looking at it, its
    optical axis tilted by `tilt` (rad) from the table's downward normal, from the side at `azimuth`
    (rad, about z from +x). Image y points down along the view of the table's downward direction, so
    the table's far side is at the top of the image; at tilt 0 it keeps its limit (image y along
    the azimuth), so the pose is never degenerate."""
    s, c = math.sin(tilt), math.cos(tilt)
    back = np.array([s * math.cos(azimuth), s * math.sin(azimuth), c])  # from the target to the camera
    z = -back
    y = np.array([c * math.cos(azimuth), c * math.sin(azimuth), -s])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = np.cross(y, z), y, z
    T[:3, 3] = np.asarray(target, dtype=np.float64) + distance * back
    return T


def _as_range(r, name: str, lo: float, hi: float) -> tuple[float, float]:
    a, b = (float(x) for x in r)
    if not (lo <= a <= b <= hi):
        raise ValueError(f"{name} must be a range (low, high) with {lo} <= low <= high <= {hi}, got {r!r}")
    return a, b


def random_viewpoint(rng: np.random.Generator, target=(0.0, 0.0, 0.0), distance=(0.5, 0.9), tilt_deg=(0.0, 30.0)):
    """A random camera pose (4, 4) in the table frame (`look_at`) looking at `target`: its distance
    uniform in `distance` (m), its direction uniform over the band of directions whose tilt from the
    table's normal is in `tilt_deg`, its azimuth uniform."""
    d0, d1 = _as_range(distance, "distance", 1e-3, 1e3)
    t0, t1 = (math.radians(t) for t in _as_range(tilt_deg, "tilt_deg", 0.0, 89.0))
    dist = d0 + (d1 - d0) * rng.random()
    tilt = math.acos(math.cos(t0) + (math.cos(t1) - math.cos(t0)) * rng.random())
    azimuth = 2 * math.pi * rng.random()
    return look_at(target, dist, tilt, azimuth)


def default_intrinsics(width: int = 640, height: int = 480, fov_deg: float = D435_FOV_DEG) -> Intrinsics:
    """Intrinsics of a RealSense-D435-like depth camera (`D435_FOV_DEG`): square pixels, the principal
    point at the image centre, the full width spanning `fov_deg` (so a smaller image is the same view
    at a lower resolution). The project's `Camera` renders exactly these (`render_camera`)."""
    if not 0 < fov_deg < 180:
        raise ValueError(f"fov_deg must be in (0, 180), got {fov_deg!r}")
    f = width / 2 / math.tan(math.radians(fov_deg) / 2)
    return Intrinsics(f, f, (width - 1) / 2, (height - 1) / 2, width, height)


def render_camera(intrinsics: Intrinsics, far: float = FAR) -> Camera:
    """The project's `Camera` whose raycast has exactly these intrinsics (square pixels, principal
    point at the image centre; others are refused), seeing surfaces from `NEAR` to `far` (m)."""
    k = intrinsics
    if not (
        abs(k.fx - k.fy) <= 1e-9 * k.fx
        and abs(k.cx - (k.width - 1) / 2) <= 1e-9
        and abs(k.cy - (k.height - 1) / 2) <= 1e-9
    ):
        raise ValueError(
            f"synthetic frames need square pixels and the principal point at the image centre "
            f"((W - 1) / 2, (H - 1) / 2) = ({(k.width - 1) / 2}, {(k.height - 1) / 2}), got fx = {k.fx}, "
            f"fy = {k.fy}, cx = {k.cx}, cy = {k.cy}: use default_intrinsics(width, height, fov_deg)"
        )
    fov = 2 * math.atan(k.width / 2 / k.fx)
    return Camera(width=k.width, height=k.height, distance=1.0, fov=fov, near=NEAR, far=far)


@dataclass
class SyntheticFrame:
    """A synthetic frame and its truth. `frame`: the sensor's depth (mask None; camera_pose the
    camera in the table frame); `object_in_camera`, `table_in_camera` (4, 4): the object frame's and
    the table frame's poses in the camera frame; `true_mask` (H, W) bool: the pixels that see the
    object (before noise); `stable_pose`: its index in `stable_poses(obj)`; `clean_depth` (H, W)
    float32: the depth before the sensor (NaN where nothing is seen in [NEAR, FAR])."""

    frame: Frame
    object_in_camera: np.ndarray
    table_in_camera: np.ndarray
    true_mask: np.ndarray
    stable_pose: int
    clean_depth: np.ndarray


def _rigid_inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _render(obj: Object, object_in_camera, table_in_camera, intrinsics: Intrinsics, cam: Camera):
    """(clean depth (H, W) float32, NaN where nothing is seen; the object's pixels (H, W) bool): the
    object raycast, the table an exact plane, the nearest of the two per pixel."""
    seen = render_depth(obj, camera_pose(cam) @ object_in_camera, cam)[0].astype(np.float64)
    seen[seen >= cam.background] = np.inf
    n, origin = table_in_camera[:3, 2], table_in_camera[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        table = (n @ origin) / (intrinsics.rays() @ n)  # z of the ray z (u', v', 1) on n . p = n . origin
    table[~((table >= cam.near) & (table <= cam.far))] = np.inf
    mask = seen < table
    depth = np.where(mask, seen, table)
    depth[~np.isfinite(depth)] = np.nan
    return depth.astype(np.float32), mask


def table_frame(
    obj: Object,
    seed: int,
    index: int,
    intrinsics: Intrinsics | None = None,
    sensor: SensorModel = SensorModel(),
    distance=(0.5, 0.9),
    tilt_deg=(0.0, 30.0),
    pose: int | None = None,
    max_poses: int = 8,
) -> SyntheticFrame:
    """Frame `index` of `obj` resting on a table, fully determined by (seed, index): one of the
    `max_poses` most probable stable poses, drawn by their probabilities (renormalised over those
    kept), or the given `pose` index of `stable_poses(obj, max_poses)`, turned about the
    table's normal by a uniform angle, seen from `random_viewpoint` (`distance` m from its centre of
    mass, tilted by `tilt_deg`), through `intrinsics` (`default_intrinsics()` when None) and
    `sensor` (`SensorModel.none()` for the clean depth)."""
    seed, index = as_seed(seed), as_count(index, "index")
    intrinsics = default_intrinsics() if intrinsics is None else intrinsics
    if not isinstance(sensor, SensorModel):
        raise TypeError(f"sensor must be a SensorModel, got {type(sensor).__name__}")
    cam = render_camera(intrinsics)
    poses, probs = stable_poses(obj, max_poses)
    rng = seeds.rng(seed, "frame-scene", index)
    u = rng.random()  # drawn even when `pose` is given, so the rest of the scene stays the same
    if pose is None:
        k = min(int(np.searchsorted(np.cumsum(probs) / probs.sum(), u, side="right")), len(probs) - 1)
    else:
        k = as_count(pose, "pose")
        if k >= len(poses):
            raise ValueError(f"pose must be the index of one of the {len(poses)} stable poses, got {pose}")
    turn = 2 * math.pi * rng.random()
    Rz = np.eye(4)
    Rz[:2, :2] = [[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]]
    object_in_table = Rz @ poses[k]
    camera_in_table = random_viewpoint(rng, object_in_table[:3, 3], distance, tilt_deg)
    table_in_camera = _rigid_inverse(camera_in_table)
    object_in_camera = table_in_camera @ object_in_table
    clean, mask = _render(obj, object_in_camera, table_in_camera, intrinsics, cam)
    depth = sensor.apply(clean, seeds.rng(seed, "frame-noise", index))
    return SyntheticFrame(
        frame=Frame(depth, intrinsics, mask=None, camera_pose=camera_in_table),
        object_in_camera=object_in_camera,
        table_in_camera=table_in_camera,
        true_mask=mask,
        stable_pose=k,
        clean_depth=clean,
    )
