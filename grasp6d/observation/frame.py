"""A depth frame as a camera gives it: depth in metres with holes, pinhole intrinsics, and
optionally the object's mask and the camera's pose in the world.

Camera frame (OpenCV's, the same as `grasp6d.geometry.depth`'s): x right in the image, y down,
z along the view; pixel (u, v) is column u, row v (``depth[v, u]``) and a pixel's centre is at
integer coordinates, so a pixel sees the ray through ((u - cx) / fx, (v - cy) / fy, 1). Depth is
the camera-frame z of the surface, metres; NaN marks a missing reading (a 0 in the input too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from .._internal.checks import as_rigid_poses, is_number

MIN_VALID_FRACTION = 0.01  # fewer valid pixels than this share: the sensor is out of range or blocked
MIN_VALID_PIXELS = 500  # nor fewer than this many, whatever the image size
MAX_MEDIAN_DEPTH = 20.0  # m: a median depth beyond any depth camera's range is millimetres read as metres
MIN_MEDIAN_DEPTH = 0.05  # m: a median depth nearer than any depth camera sees is metres scaled twice
# PIL modes of a 16-bit (or 32-bit integer) greyscale PNG
_DEPTH_PNG_MODES = ("I;16", "I;16B", "I;16L", "I;16N", "I")


class FrameError(ValueError):
    """A frame the pipeline cannot use; the message says what was found and what to do."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a `width` x `height` depth image: focal lengths (pixels) and the
    principal point (pixels, pixel centres at integers)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self):
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or not 0 < v < 2**20:
                raise ValueError(f"intrinsics: {name} must be a positive whole number of pixels, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("fx", "fy", "cx", "cy"):
            v = getattr(self, name)
            if not (is_number(v) and math.isfinite(v)):
                raise ValueError(f"intrinsics: {name} must be a finite number of pixels, got {v!r}")
            object.__setattr__(self, name, float(v))
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"intrinsics: fx and fy must be positive (pixels), got {self.fx}, {self.fy}")

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of an image."""
        return (self.height, self.width)

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 K: (u, v, 1) ~ K (x, y, z)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, K, width: int, height: int) -> Intrinsics:
        """From a 3x3 K (fx, fy on the diagonal, (cx, cy) in the last column)."""
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3):
            raise ValueError(f"intrinsics: K must be 3x3, got shape {K.shape}")
        return cls(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), width, height)

    def to_dict(self) -> dict:
        """The six fields as a dict (JSON, and the core's `intrinsics`)."""
        return {k: getattr(self, k) for k in ("fx", "fy", "cx", "cy", "width", "height")}

    @classmethod
    def from_dict(cls, d: dict) -> Intrinsics:
        """The intrinsics of a dict with exactly the keys of `to_dict`."""
        names = {"fx", "fy", "cx", "cy", "width", "height"}
        if set(d) - names or names - set(d):
            raise ValueError(f"intrinsics dict: need exactly the keys {sorted(names)}, got {sorted(d)}")
        return cls(**d)

    def rays(self) -> np.ndarray:
        """(H, W, 3) each pixel's ray direction with unit z (a point at depth z is z * ray)."""
        u = (np.arange(self.width) - self.cx) / self.fx
        v = (np.arange(self.height) - self.cy) / self.fy
        r = np.empty((self.height, self.width, 3))
        r[..., 0], r[..., 1], r[..., 2] = u[None, :], v[:, None], 1.0
        return r


@dataclass
class Frame:
    """One depth frame. `depth` (H, W) float32 metres, NaN where missing; `mask` (H, W) bool, the
    object's pixels when known; `camera_pose` (4, 4), the camera frame in the world, when known."""

    depth: np.ndarray
    intrinsics: Intrinsics
    mask: np.ndarray | None = None
    camera_pose: np.ndarray | None = None

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """The camera-frame points (n, 3) of the valid pixels, and those pixels' flat indices (n,)."""
        K = self.intrinsics
        z = self.depth.reshape(-1)
        idx = np.flatnonzero(np.isfinite(z))
        v, u = np.divmod(idx, K.width)
        zi = z[idx].astype(np.float64)
        return np.column_stack([(u - K.cx) / K.fx * zi, (v - K.cy) / K.fy * zi, zi]), idx

    @property
    def valid(self) -> np.ndarray:
        """(H, W) bool: the pixels with a depth."""
        return np.isfinite(self.depth)

    @classmethod
    def from_arrays(cls, depth, intrinsics: Intrinsics, mask=None, camera_pose=None) -> Frame:
        """A frame from arrays, every input checked: depth (H, W) in metres with the intrinsics'
        shape (0 and non-finite are holes, negatives refused), an optional bool mask of the same
        shape and an optional rigid 4x4 camera pose; then `check_units`."""
        if not isinstance(intrinsics, Intrinsics):
            raise TypeError(f"intrinsics must be an Intrinsics, got {type(intrinsics).__name__}")
        d = np.asarray(depth)
        if d.dtype.kind not in "fiu":
            raise FrameError(f"depth must be numeric (metres), got dtype {d.dtype}")
        if d.shape != intrinsics.shape:
            raise FrameError(
                f"depth has shape {d.shape} but the intrinsics are for (H, W) = {intrinsics.shape}: "
                "pass the intrinsics of the depth stream, at its resolution"
            )
        d = _holes_as_nan(d.astype(np.float32, copy=True), "depth")
        if mask is not None:
            mask = np.asarray(mask)
            if mask.dtype != np.bool_ or mask.shape != d.shape:
                raise FrameError(
                    f"mask must be a bool array of the depth's shape {d.shape}, got dtype {mask.dtype}, "
                    f"shape {mask.shape}"
                )
            mask = mask.copy()
        if camera_pose is not None:
            if np.shape(camera_pose) != (4, 4):
                raise FrameError(f"camera_pose must be one 4x4 transform, got shape {np.shape(camera_pose)}")
            try:
                camera_pose = as_rigid_poses(camera_pose, "camera_pose")[0].copy()
            except ValueError as e:
                raise FrameError(str(e)) from e
        frame = cls(d, intrinsics, mask, camera_pose)
        frame.check_units()
        return frame

    def check_units(self) -> None:
        """Raises FrameError for a frame that cannot be metres of a tabletop scene: too few valid
        pixels, or a median depth far out of any depth camera's range (a wrong unit)."""
        z = self.depth[np.isfinite(self.depth)]
        total = self.depth.size
        if z.size < max(MIN_VALID_FRACTION * total, MIN_VALID_PIXELS):
            raise FrameError(
                f"the frame is all holes: {z.size:,} of {total:,} pixels have a depth; check the sensor's "
                "range and the depth_scale"
            )
        median = float(np.median(z))
        if median > MAX_MEDIAN_DEPTH:
            raise FrameError(
                f"depths look like millimetres given as metres (median {median:.1f} m): divide by 1000, "
                "or load the 16-bit PNG with depth_scale=0.001"
            )
        if median < MIN_MEDIAN_DEPTH:
            raise FrameError(
                f"depths look like metres scaled twice or a wrong depth_scale (median {median:.2g} m): "
                "float metres load as they are; 16-bit millimetres take depth_scale=0.001"
            )


def load_depth(path, depth_scale: float = 0.001) -> np.ndarray:
    """A depth image from a file as float32 (H, W) metres, NaN where there is no reading.

    ``.npy`` of floats: metres, as they are. ``.npy`` of integers and 16-bit ``.png``: sensor units
    times `depth_scale` (0.001 for the millimetres of RealSense and Kinect). 0 and non-finite values
    are holes; 8-bit PNGs and negative depths are refused."""
    if not (is_number(depth_scale) and math.isfinite(depth_scale) and depth_scale > 0):
        raise ValueError(f"depth_scale must be a positive number (metres per unit), got {depth_scale!r}")
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".npy", ".png"):
        raise FrameError(f"{p}: a depth file must be .npy (metres, or integer units) or a 16-bit .png, got {suffix!r}")
    if not p.is_file():
        raise FileNotFoundError(f"no depth file at {p}")
    if suffix == ".npy":
        a = np.load(p, allow_pickle=False)
        if a.dtype.kind not in "fiu":
            raise FrameError(f"{p}: depth must be numeric, got dtype {a.dtype}")
    else:
        with Image.open(p) as im:
            if im.mode not in _DEPTH_PNG_MODES:
                raise FrameError(
                    f"{p}: depth PNGs must be 16-bit greyscale (mode I;16), got mode {im.mode} "
                    f"({'8-bit' if im.mode in ('1', 'L', 'P', 'LA', 'RGB', 'RGBA') else 'not depth'}); "
                    "save the depth as 16-bit millimetres"
                )
            a = np.array(im)
    if a.ndim != 2:
        raise FrameError(f"{p}: depth must be one (H, W) image, got shape {a.shape}")
    if a.dtype.kind == "f":
        z = a.astype(np.float32)
    else:
        z = (a.astype(np.float64) * depth_scale).astype(np.float32)
    return _holes_as_nan(z, str(p))


def _holes_as_nan(z: np.ndarray, name: str) -> np.ndarray:
    """`z` (float32, modified in place) with 0 and non-finite values as NaN; negatives refused."""
    with np.errstate(invalid="ignore"):
        negative = int(np.count_nonzero(z < 0))
    if negative:
        raise FrameError(f"{name}: {negative:,} pixels have a negative depth; a depth is a distance along the view")
    z[~np.isfinite(z) | (z == 0)] = np.nan
    return z
