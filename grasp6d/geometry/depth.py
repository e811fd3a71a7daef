"""Top-down depth images (paper III.B): the object, rotated about its centre of mass, seen by a
fixed camera above it, one real raycast of its mesh per pixel (Rust core, parry).

Conventions (defined once, in grasp6d-core's ``depth`` module; summarised here):

* The object's centre of mass is at the world origin; image i shows it rotated by ``R_i`` (an
  object-frame point p is at ``R_i p`` in the world). A (4, 4) pose may also move it (``R p + t``).
* Camera frame: origin at ``(0, 0, distance)``; x right in the image = world +x; y down the image =
  world -y; z along the view = world -z (see `camera_pose`).
* Pixel (u, v) is column u, row v (``image[v, u]``, row 0 at the top) and its centre is at image
  coordinates (u, v); the optical axis meets the image at ((W - 1) / 2, (H - 1) / 2).
* Perspective: the image width spans the horizontal field of view ``fov``. Orthographic: the image
  width spans ``window`` metres.
* Depth: camera-frame z of the first surface hit, metres, float32. Only surfaces with
  near <= z <= far are seen; pixels that see nothing read ``far`` (`Camera.background`).

The defaults (the core's `camera_defaults()`) keep one metric scale for every object, since the CNN
must know sizes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import _core
from .._internal import seeds
from .._internal.checks import as_count, as_seed, as_threads, is_number
from ..objects.mesh import Object, core_object

_DEFAULTS = _core.camera_defaults()
PROJECTIONS = ("perspective", "orthographic")


@dataclass(frozen=True)
class Camera:
    """A top-down depth camera above the object's centre of mass. Stored with every dataset
    (`to_dict` / `from_dict`) so images are always read with the camera that made them.

    Attributes:
        width, height: image size in pixels (columns, rows).
        distance: height of the camera centre above the centre of mass (m).
        projection: "perspective" (default) or "orthographic".
        fov: perspective only: full horizontal field of view (radians).
        window: orthographic only: width (m) the image spans.
        near, far: depth range (m) in which surfaces are seen; ``far`` is also the background.
    """

    width: int = _DEFAULTS["width"]
    height: int = _DEFAULTS["height"]
    distance: float = _DEFAULTS["distance"]
    projection: str = _DEFAULTS["projection"]
    fov: float = _DEFAULTS["fov"]
    window: float = _DEFAULTS["window"]
    near: float = _DEFAULTS["near"]
    far: float = _DEFAULTS["far"]

    def __post_init__(self):
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"camera: {name} must be an integer number of pixels, got {v!r}")
            if not 0 < v < 2**31:
                raise ValueError(f"camera: {name} must be a positive number of pixels, got {v}")
            object.__setattr__(self, name, int(v))
        for name in ("distance", "fov", "window", "near", "far"):
            v = getattr(self, name)
            if not is_number(v):
                raise ValueError(f"camera: {name} must be a number, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"camera: {name} must be finite, got {v}")
            object.__setattr__(self, name, float(v))
        if self.projection not in PROJECTIONS:
            raise ValueError(f"camera: projection must be one of {PROJECTIONS}, got {self.projection!r}")
        _core.camera_pose(self.to_dict())  # the core validates the rest, naming what is wrong

    @classmethod
    def orthographic(cls, **changes) -> Camera:
        """The default orthographic camera (window of about the perspective default's width at
        the centre of mass), with optional changes."""
        return cls(projection="orthographic", **changes)

    def to_dict(self) -> dict:
        """Plain JSON-able dict of every parameter (to store with a dataset)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Camera:
        """Inverse of `to_dict`. Every parameter must be present (a stored camera must not
        silently take today's defaults); unknown keys are refused."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown, missing = set(d) - names, names - set(d)
        if unknown or missing:
            raise ValueError(f"camera dict: unknown keys {sorted(unknown)}, missing keys {sorted(missing)}")
        return cls(**d)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of an image."""
        return (self.height, self.width)

    @property
    def background(self) -> float:
        """Depth of pixels that see nothing (= far)."""
        return float(np.float32(self.far))

    @property
    def focal_length(self) -> float:
        """Pixels per unit of x / z (perspective) or per metre (orthographic)."""
        if self.projection == "perspective":
            return self.width / 2 / math.tan(self.fov / 2)
        return self.width / self.window

    @property
    def half_width(self) -> float:
        """Half the width (m) the image spans at the depth of the centre of mass."""
        if self.projection == "perspective":
            return self.distance * math.tan(self.fov / 2)
        return self.window / 2

    @property
    def intrinsics(self) -> np.ndarray:
        """3x3 matrix K mapping camera-frame (x, y, z) to pixel (u, v) (pixel centres at integers):
        perspective: (u, v, 1) ~ K (x, y, z); orthographic: (u, v, 1) = K (x, y, 1)."""
        s = self.focal_length
        return np.array([[s, 0, (self.width - 1) / 2], [0, s, (self.height - 1) / 2], [0, 0, 1]])

    def fits(self, radius) -> bool:
        """Whether an object (a grasp6d.Object, using its bounding-sphere radius about the centre of
        mass, or a radius in m) is seen whole in every orientation."""
        r = radius.radius if isinstance(radius, Object) else float(radius)
        if not (math.isfinite(r) and r >= 0):
            raise ValueError(f"radius must be a finite distance >= 0 m, got {r}")
        return bool(_core.camera_fits(r, self.to_dict()))


def _as_transforms(rotations) -> np.ndarray:
    a = np.asarray(rotations)
    if a.dtype.kind not in "fiu":
        raise ValueError(f"rotations must be numeric, got dtype {a.dtype}")
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape in ((3, 3), (4, 4)):
        a = a[None]
    if a.ndim != 3 or a.shape[1:] not in ((3, 3), (4, 4)):
        raise ValueError(f"rotations must have shape (k, 3, 3) or (k, 4, 4), got {a.shape}")
    finite = np.isfinite(a).all(axis=(1, 2))
    if not finite.all():
        raise ValueError(f"rotations[{int(np.flatnonzero(~finite)[0])}] has non-finite entries")
    return a


def _as_camera(camera) -> Camera:
    if not isinstance(camera, Camera):
        raise TypeError(f"camera must be a grasp6d.Camera, got {type(camera).__name__}")
    return camera


def render_depth(obj, rotations, camera: Camera = Camera(), threads=None) -> np.ndarray:
    """Depth images (k, H, W) float32 (m) of `obj` at k rotations (k, 3, 3) about its centre of
    mass, or k object poses in the world (k, 4, 4); a single (3, 3) or (4, 4) gives k = 1.

    Every pixel is a raycast of the object's mesh (parry, parallel over images and rows on
    `threads` threads, all cores by default; the result does not depend on it). Pixels that see
    nothing read ``camera.far``. Rotations must be orthonormal (to 1e-4); they are
    re-orthonormalised."""
    T = _as_transforms(rotations)
    cam = _as_camera(camera)
    return _core.render_depth(core_object(obj), T, cam.to_dict(), threads=as_threads(threads))


def random_rotations(k: int, seed: int) -> np.ndarray:
    """k rotations (k, 3, 3) float64, uniform on SO(3) (Shoemake's method), fully determined by
    `seed`; the first m of k are the m of ``random_rotations(m, seed)``."""
    k = as_count(k, "k")
    u = seeds.rng(as_seed(seed), "rotations").random((k, 3))
    a, b = np.sqrt(1 - u[:, 0]), np.sqrt(u[:, 0])
    x, y = a * np.sin(2 * np.pi * u[:, 1]), a * np.cos(2 * np.pi * u[:, 1])
    z, w = b * np.sin(2 * np.pi * u[:, 2]), b * np.cos(2 * np.pi * u[:, 2])
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def camera_pose(camera: Camera = Camera()) -> np.ndarray:
    """The camera frame's pose in the world (4, 4): x = world +x, y = world -y, z = world -z,
    origin at (0, 0, distance)."""
    return _core.camera_pose(_as_camera(camera).to_dict())


def object_in_camera(rotations, camera: Camera = Camera()) -> np.ndarray:
    """The object frame's pose in the camera frame (k, 4, 4) for k rotations (k, 3, 3) or object
    poses in the world (k, 4, 4): a grasp G (object frame) is ``object_in_camera(R) @ G`` in the
    image's camera frame."""
    T = _as_transforms(rotations)
    if T.shape[1] == 3:
        P = np.zeros((len(T), 4, 4))
        P[:, :3, :3], P[:, 3, 3] = T, 1.0
        T = P
    return np.linalg.inv(camera_pose(camera)) @ T


def project(camera: Camera, points, return_depth: bool = False):
    """Pixel coordinates (n, 2) of world points (n, 3) (pixel centres at integers, so
    ``np.round`` gives the pixel (u, v) = (column, row)); with `return_depth`, also their depths
    (n,) (camera-frame z). A single point (3,) gives (2,). Perspective points at or behind the
    camera plane get NaN coordinates."""
    p = np.asarray(points)
    if p.dtype.kind not in "fiu":
        raise ValueError(f"points must be numeric, got dtype {p.dtype}")
    single = p.shape == (3,)
    p = np.ascontiguousarray(p.reshape(1, 3) if single else p, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3) or (3,), got {np.shape(points)}")
    q = _core.project_points(p, _as_camera(camera).to_dict())
    uv, z = q[:, :2], q[:, 2]
    if single:
        uv, z = uv[0], z[0]
    return (uv, z) if return_depth else uv
