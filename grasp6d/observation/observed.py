"""The object as one frame shows it: the observed solid and the model's top-down view of it.

The observed solid is the space behind the observed surface within the object's silhouette,
down to the support plane along the camera's rays (built in the Rust core:
`grasp6d._core.observed_solid`). It is what the planner's barrier keeps the hand out of, and
by default the estimate verified planning simulates on (`completion` completes it by symmetry);
no mesh of the object enters.

Frames: the *object frame* of an observation has its origin at the solid's centre of mass (all a
frame can know of the true one), z along the plane's normal (up, toward the camera) and x along
the camera's x projected onto the plane. The model's own camera looks down its -z from above
(`grasp6d.geometry.depth`), exactly as over a training object in its stored orientation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .. import _core
from ..geometry.depth import Camera, camera_pose, render_depth
from ..objects.mesh import Object
from .frame import Frame, FrameError, Intrinsics
from .segment import Plane, Segmentation

#: The observed surface is kept at least this far above the plane (m), so the solid has a volume
#: even where a reading lies on or under the table.
MIN_HEIGHT = 0.002
#: The solid's convex parts for simulation, at most (as many as the default decomposition keeps).
MAX_PARTS = 24
#: The solid is built from at most about this many 2 x 2 pixel blocks (a coarser pixel stride
#: above it): its triangles grow with the object's size in the image, the barrier's cost with
#: their logarithm.
MAX_BLOCKS = 4_000


#: Pixels across the straight-down view in which the centre of mass is estimated.
CENTRE_PIXELS = 160
#: What a model view shows where the frame's camera saw nothing (`Observation.model_view`).
OCCLUDED = ("solid", "background")
#: A model view's surface point counts as seen by the frame within this depth of its reading (m):
#: the solid's pixel grid and the sensor's noise, a few millimetres at a metre.
SEEN_TOLERANCE = 0.008


@dataclass
class Observation:
    """What one frame shows of the object: the solid (`obj`, in its object frame), where that
    frame is in the frame's camera frame, the support plane in the object frame, and the
    segmentation it was built from."""

    obj: Object
    object_in_camera: np.ndarray  #: (4, 4) the object frame in the camera frame
    plane: np.ndarray  #: (4,) (nx, ny, nz, offset) of the support plane in the object frame
    segmentation: Segmentation
    stride: int  #: the pixel stride the solid was built with
    depth: np.ndarray  #: (H, W) the frame's depths, the object's missing pixels filled
    intrinsics: Intrinsics
    #: the object's estimated centre of mass in the object frame (`estimate_centre`), which the
    #: model's camera looks down on; the origin (the solid's own centre of mass) lies behind and
    #: below the true one, since the solid holds the object's shadow
    centre: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    @property
    def view_pose(self) -> np.ndarray:
        """The object's pose (4, 4) in the world of the model's camera: shifted so that the
        camera is above the estimated centre of mass."""
        T = np.eye(4)
        T[:3, 3] = -self.centre
        return T

    @property
    def camera_in_object(self) -> np.ndarray:
        return np.linalg.inv(self.object_in_camera)

    def model_view(self, camera: Camera, occluded: str = "solid") -> np.ndarray:
        """The model's top-down depth image (H, W) float32 of the observed solid: a raycast of
        it from `camera` above its centre of mass, looking down the plane's normal. `occluded`:
        what the pixels show whose surface the frame's camera did not see: "solid" (the solid's
        walls behind the object, the shadow in its view) or "background" (holes: the camera's
        far plane, as a training image's background)."""
        if occluded not in OCCLUDED:
            raise ValueError(f"occluded must be one of {OCCLUDED}, got {occluded!r}")
        image = render_depth(self.obj, self.view_pose[None], camera=camera)[0]
        if occluded == "background":
            image[~self.seen(image, camera)] = camera.background
        return image

    def estimate_centre(self) -> np.ndarray:
        """The centre of mass of the columns under the surface the frame saw, seen straight down
        (object frame): the seen top surface filled down to the plane, without the shadow that
        the solid adds behind the object. An orthographic view of `CENTRE_PIXELS` pixels across
        the solid, so that every pixel's column has the same cross-section."""
        r = float(np.abs(self.obj.bounds).max())
        camera = Camera.orthographic(
            width=CENTRE_PIXELS, height=CENTRE_PIXELS, window=2.2 * r, distance=r + 0.1, far=2 * r + 0.2
        )
        image = self.model_view(camera, occluded="background")
        v, u = np.nonzero(image < camera.background)
        if not len(v):
            return np.zeros(3)
        s, c = camera.focal_length, (CENTRE_PIXELS - 1) / 2
        # orthographic: x = (u - c) / s right, y = -(v - c) / s up the image, height = distance - depth
        top = camera.distance - image[v, u].astype(np.float64) + self.centre[2]
        x, y = (u - c) / s + self.centre[0], -(v - c) / s + self.centre[1]
        floor = -self.plane[3]
        w = np.maximum(top - floor, 0.0)  # column heights: the volumes, up to one pixel's area
        if w.sum() <= 0:
            return np.zeros(3)
        return np.array([w @ x, w @ y, w @ ((top + floor) / 2)]) / w.sum()

    def seen(self, image: np.ndarray, camera: Camera) -> np.ndarray:
        """(H, W) bool: the pixels of a model view whose surface point the frame's camera saw
        (within `SEEN_TOLERANCE` of the frame's depth there); background pixels are False."""
        hit = image < camera.background
        v, u = np.nonzero(hit)
        z = image[v, u].astype(np.float64)
        points = (np.linalg.inv(camera.intrinsics) @ np.stack([u, v, np.ones_like(u)]).astype(np.float64)).T
        if camera.projection == "perspective":  # (u, v, 1) ~ K (x, y, z); orthographic: K (x, y, 1)
            points *= z[:, None]
        points[:, 2] = z  # the model camera frame
        to_frame = self.object_in_camera @ np.linalg.inv(self.view_pose) @ camera_pose(camera)
        p = points @ to_frame[:3, :3].T + to_frame[:3, 3]
        K = self.intrinsics
        pu = np.round(K.fx * p[:, 0] / p[:, 2] + K.cx).astype(int)
        pv = np.round(K.fy * p[:, 1] / p[:, 2] + K.cy).astype(int)
        inside = (pu >= 0) & (pu < K.width) & (pv >= 0) & (pv < K.height)
        ok = np.zeros(len(p), bool)
        ok[inside] = np.abs(self.depth[pv[inside], pu[inside]] - p[inside, 2]) < SEEN_TOLERANCE
        out = np.zeros(image.shape, bool)
        out[v, u] = ok
        return out


def plane_frame(plane: Plane) -> np.ndarray:
    """A rotation (3, 3) whose columns are the plane frame's axes in the camera frame: z the
    plane's normal (toward the camera), x the camera's x projected onto the plane."""
    z = np.asarray(plane.normal, dtype=np.float64)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-6:  # the camera's x along the normal: use its y
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def filled(frame: Frame, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mask with the missing readings it encloses added (dropouts inside the object, not the
    table seen through a hole such as a torus's), and the depth with every pixel of it that has
    no reading given its nearest reading's depth."""
    depth = frame.depth.copy()
    missing = ~np.isfinite(depth)
    mask = mask | (ndimage.binary_fill_holes(mask) & missing)
    valid = mask & ~missing
    if not valid.any():
        raise FrameError("the object's pixels have no depth readings; check the mask and the frame")
    holes = mask & missing
    if holes.any():
        _, (iv, iu) = ndimage.distance_transform_edt(~valid, return_indices=True)
        depth[holes] = depth[iv[holes], iu[holes]]
    return mask, depth


def convex_parts(vertices: np.ndarray, pixels: np.ndarray, stride: int) -> list[np.ndarray]:
    """The solid's convex parts for simulation, without a decomposition: the solid cut into
    square tiles of the image, each part the top and bottom vertices of one tile (their hull), the
    tiles overlapping by one pixel stride so the parts leave no gap. `vertices` (2n, 3) alternate
    top and bottom, `pixels` (n, 2) are the top vertices' image coordinates (any origin). The
    tiles are the smallest (growing by a quarter) that give at most `MAX_PARTS` parts."""
    span = float(np.ptp(pixels, axis=0).max()) + stride
    tile = max(2.0 * stride, span / 8)
    while True:
        lo = np.floor((pixels - pixels.min(axis=0) - stride) / tile).astype(int)
        hi = np.floor((pixels - pixels.min(axis=0)) / tile).astype(int)
        corners = np.concatenate([lo, hi, np.c_[lo[:, 0], hi[:, 1]], np.c_[hi[:, 0], lo[:, 1]]])
        keys = np.unique(corners, axis=0)
        if len(keys) <= MAX_PARTS or tile > span:
            break
        tile *= 1.25
    parts = []
    for a, b in keys:
        inside = ((lo[:, 0] == a) | (hi[:, 0] == a)) & ((lo[:, 1] == b) | (hi[:, 1] == b))
        if inside.sum() >= 2:
            idx = np.flatnonzero(inside)
            parts.append(np.ascontiguousarray(vertices[np.concatenate([2 * idx, 2 * idx + 1])]))
    return parts


def observe(frame: Frame, segmentation: Segmentation, min_height: float = MIN_HEIGHT) -> Observation:
    """The observed solid of the segmented object, in its object frame (see the module)."""
    mask, depth = filled(frame, segmentation.mask)
    stride = max(1, math.ceil(math.sqrt(mask.sum() / MAX_BLOCKS)))
    plane = segmentation.plane
    try:
        solid = _core.observed_solid(
            depth, mask, frame.intrinsics.to_dict(), tuple(plane.normal), float(plane.offset), min_height, stride
        )
    except ValueError as e:
        raise FrameError(f"cannot build the object's solid from the frame: {e}") from e
    R = plane_frame(plane)
    origin = -plane.offset * np.asarray(plane.normal)  # the camera's foot on the plane
    in_plane = (solid["vertices"] - origin) @ R
    obj = Object.from_arrays(in_plane, solid["faces"], name="observed")
    centre = obj.input_center  # the solid's centre of mass in the plane frame
    pixels = solid["vertices"][0::2, :2] / solid["vertices"][0::2, 2:] * [frame.intrinsics.fx, frame.intrinsics.fy]
    _core.sim_set_convex_parts(obj.shape, convex_parts(in_plane - centre, pixels, stride))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, origin + R @ centre
    obs = Observation(
        obj=obj,
        object_in_camera=T,
        plane=np.array([0.0, 0.0, 1.0, centre[2]]),
        segmentation=segmentation,
        stride=stride,
        depth=depth,
        intrinsics=frame.intrinsics,
    )
    return dataclasses.replace(obs, centre=obs.estimate_centre())
