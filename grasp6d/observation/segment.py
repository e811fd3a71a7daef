"""The support plane and the object's pixels of a depth frame (camera frame, metres).

The table is the plane with most points (seeded RANSAC, then least squares on its inliers); the
object is the connected group of pixels standing above it nearest the image centre. Every way this
can go wrong is a `FrameError` saying what was found and what to do: no plane, nothing above it, the
object cut by the image border, two objects in contact, and (from `Frame.check_units`) a frame of
holes or of depths in the wrong unit. A mask given with the frame replaces the search for the object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .._internal import seeds
from .._internal.checks import as_count, as_seed, is_number
from .frame import Frame, FrameError

PLANE_THRESHOLD = 0.006  # RANSAC's inlier band (m): 3 sigma of a RealSense D4xx's or Kinect's ~2 mm noise at 1 m
MIN_PLANE_FRACTION = 0.2  # the support plane must hold at least this share of the points it is fitted to
RANSAC_POINTS = 50_000  # at most this many points (a random subset) score the hypotheses and the refit
RANSAC_CONFIDENCE = 0.9999  # stop once a plane holding more points would have been drawn with this chance
SPLIT_SHARE = 0.15  # a part of the footprint counts as an object when it holds more of the pixels than this
FOOTPRINT_CELL = 0.002  # the footprint's raster cell (m), grown to the pixel spacing at the object's depth
FOOTPRINT_CELLS = 1000  # the footprint's raster is at most this many cells across (a larger cell beyond)
SPLIT_LEVEL = 0.75  # the footprint splits at a neck thinner than this share of both parts' inscribed discs
SPLIT_DIP_CELLS = 2  # and at least this many raster cells thinner (a thin object's ragged edge is no neck)
SPLIT_WIDTH = 0.5  # and each part holds a disc at least this share as wide as the footprint's widest
GAP_CELLS = 2  # footprint joined only by a thread up to twice this many cells wide has a gap, not a neck

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Plane:
    """The plane n . p + offset = 0 (camera frame), with the unit normal n pointing toward the
    camera, so `offset` (the camera's height above it, m) is positive for a camera above a table."""

    normal: np.ndarray
    offset: float

    def __post_init__(self):
        n = np.array(self.normal, dtype=np.float64)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or abs(np.linalg.norm(n) - 1.0) > 1e-6:
            raise ValueError(f"plane: normal must be a unit 3-vector, got {self.normal!r}")
        if not (is_number(self.offset) and math.isfinite(self.offset)):
            raise ValueError(f"plane: offset must be a finite number (m), got {self.offset!r}")
        n /= np.linalg.norm(n)
        n.flags.writeable = False
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "offset", float(self.offset))

    def __eq__(self, other):
        if not isinstance(other, Plane):
            return NotImplemented
        return bool(np.array_equal(self.normal, other.normal)) and self.offset == other.offset

    def __hash__(self):
        return hash((tuple(self.normal), self.offset))

    def height(self, points) -> np.ndarray:
        """(n,) signed heights n . p + offset of camera-frame points (n, 3): positive on the camera's side."""
        return np.asarray(points, dtype=np.float64) @ self.normal + self.offset

    def to_dict(self) -> dict:
        """The plane as a JSON-ready dict: `normal` (3 floats) and `offset`."""
        return {"normal": [float(x) for x in self.normal], "offset": self.offset}

    @classmethod
    def from_dict(cls, d: dict) -> Plane:
        """The plane of a dict with exactly the keys of `to_dict`."""
        if set(d) != {"normal", "offset"}:
            raise ValueError(f"plane dict: need exactly the keys ['normal', 'offset'], got {sorted(d)}")
        return cls(np.asarray(d["normal"], dtype=np.float64), d["offset"])


@dataclass(eq=False)
class Segmentation:
    """A frame's support plane and object. `mask`: (H, W) bool, the object's pixels; `table`: (H, W)
    bool, the plane's inliers; `pixels`: the object's pixel count; `centroid`: (3,) the mean of its
    visible points (camera frame, m); `top`: its highest visible point above the plane (m)."""

    plane: Plane
    mask: np.ndarray
    table: np.ndarray
    pixels: int
    centroid: np.ndarray
    top: float


def fit_plane(
    points, seed: int = 0, threshold: float = PLANE_THRESHOLD, iterations: int = 300
) -> tuple[Plane, np.ndarray]:
    """The plane holding most of the camera-frame `points` (n, 3), and its inlier mask (n,).

    Seeded RANSAC (stream "plane"): up to `iterations` planes through three random points (fewer
    once the best is certain, see RANSAC_CONFIDENCE), scored on at most `RANSAC_POINTS` of them by
    the count within `threshold` (m, a fixed band: see PLANE_THRESHOLD); then two least-squares
    refits (SVD) on those points' inliers, and the inliers among all points. Raises FrameError when
    the plane holds under MIN_PLANE_FRACTION of the points."""
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or not np.all(np.isfinite(P)):
        raise ValueError(f"points must be finite (n, 3) camera-frame points, got shape {P.shape}")
    if len(P) < 3:
        raise FrameError(f"a plane needs at least 3 points, got {len(P)}")
    if not (is_number(threshold) and threshold > 0):
        raise ValueError(f"threshold must be a positive distance (m), got {threshold!r}")
    iterations = as_count(iterations, "iterations")
    if iterations < 1:
        raise ValueError("iterations must be at least 1")
    g = seeds.rng(as_seed(seed), "plane")
    sub = P if len(P) <= RANSAC_POINTS else P[g.choice(len(P), RANSAC_POINTS, replace=False)]
    n, offset = _ransac(sub, sub[g.integers(0, len(sub), size=(iterations, 3))], threshold)
    for _ in range(2):  # on the subset too: 50,000 points pin a plane to microradians
        n, offset = _least_squares_plane(sub[np.abs(sub @ n + offset) < threshold])
    inliers = np.abs(P @ n + offset) < threshold
    share = np.count_nonzero(inliers) / len(P)
    if share < MIN_PLANE_FRACTION:
        raise FrameError(
            f"no support plane found: the largest plane holds {100 * share:.0f} % of the {len(P):,} points; "
            "the object must stand on a table that fills part of the frame, or pass the table's plane "
            "(segment(frame, plane=Plane(normal, offset)))"
        )
    if offset < 0:  # the normal toward the camera, at the origin
        n, offset = -n, -offset
    return Plane(n, offset), inliers


def _ransac(sub: np.ndarray, tri: np.ndarray, threshold: float) -> tuple[np.ndarray, float]:
    """The plane (unit normal, offset) through one of the point triples `tri` (k, 3, 3) with most of
    the points `sub` within `threshold`. Scored 32 at a time, in float32 (errors of 0.1 um), and
    stopped once a better plane would have been drawn with probability RANSAC_CONFIDENCE."""
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norms = np.linalg.norm(normals, axis=1)
    ok = norms > 1e-12
    normals[ok] /= norms[ok, None]
    offsets = -np.einsum("ij,ij->i", normals, tri[:, 0])
    scores = np.full(len(tri), -1, dtype=np.int64)
    subT = np.ascontiguousarray(sub.T, dtype=np.float32)
    for k in range(0, len(tri), 32):
        d = normals[k : k + 32].astype(np.float32) @ subT + offsets[k : k + 32, None].astype(np.float32)
        scores[k : k + 32] = np.where(ok[k : k + 32], np.count_nonzero(np.abs(d) < threshold, axis=1), -1)
        w = max(scores.max(), 0) / len(sub)  # the best inlier share so far
        if w**3 > 0 and k + 32 >= math.log(1 - RANSAC_CONFIDENCE) / math.log1p(-min(w**3, 1 - 1e-12)):
            break
    best = int(np.argmax(scores))
    return normals[best], float(offsets[best])


def _least_squares_plane(P: np.ndarray) -> tuple[np.ndarray, float]:
    """The total-least-squares plane (unit normal, offset) of points P (n >= 3, 3): the singular
    vector of least spread of their scatter about the centroid."""
    c = P.mean(axis=0)
    Q = P - c
    n = np.linalg.svd(Q.T @ Q)[2][-1]
    return n, float(-n @ c)


def segment(
    frame: Frame, seed: int = 0, min_height: float = 0.008, min_pixels: int = 50, plane: Plane | None = None
) -> Segmentation:
    """The support plane and the object's pixels of `frame`.

    With `frame.mask`, the object is the mask's valid pixels and the plane is fitted to the valid
    pixels outside it. Otherwise the object is the 8-connected group of at least `min_pixels`
    pixels standing more than `min_height` (m) above the plane (and off it) nearest the principal
    point; it must not touch the image border nor split into two objects in contact. `plane`, when
    given, replaces the fit. Raises FrameError (see the module docstring)."""
    if not isinstance(frame, Frame):
        raise TypeError(f"frame must be a Frame, got {type(frame).__name__}")
    if not (is_number(min_height) and min_height > 0):
        raise ValueError(f"min_height must be a positive height (m), got {min_height!r}")
    min_pixels = as_count(min_pixels, "min_pixels")
    if plane is not None and not isinstance(plane, Plane):
        raise TypeError(f"plane must be a Plane or None, got {type(plane).__name__}")
    frame.check_units()
    P, idx = frame.points()
    shape = frame.depth.shape
    if frame.mask is not None:
        return _segment_masked(frame, frame.mask, P, idx, seed, min_pixels, plane)
    plane, inliers = _support(P, seed, plane)
    height = np.full(frame.depth.size, np.nan)
    height[idx] = plane.height(P)
    above = np.zeros(frame.depth.size, dtype=bool)
    above[idx] = (height[idx] > min_height) & ~inliers
    labels, _ = ndimage.label(above.reshape(shape), structure=_EIGHT)
    sizes = np.bincount(labels.ravel())
    keep = np.flatnonzero(sizes >= min_pixels)
    keep = keep[keep > 0]
    if len(keep) == 0:
        found = int(np.count_nonzero(above))
        groups = f" (none in a group of {min_pixels} or more)" if found else ""
        raise FrameError(
            f"no object above the support plane: {found:,} pixels stand more than {1000 * min_height:g} mm "
            f"above it{groups}; point the camera at the object, or pass its mask"
        )
    mask = labels == _nearest_centre(labels, keep, frame)
    _check_border(mask)
    _check_split(mask, frame, plane)
    table = np.zeros(frame.depth.size, dtype=bool)
    table[idx] = inliers
    return _result(plane, mask, table.reshape(shape), frame, height.reshape(shape))


def _support(P: np.ndarray, seed: int, plane: Plane | None) -> tuple[Plane, np.ndarray]:
    """The plane (fitted, or the one given) and its inliers among points P."""
    if plane is None:
        return fit_plane(P, seed)
    return plane, np.abs(plane.height(P)) < PLANE_THRESHOLD


def _segment_masked(
    frame: Frame, given: np.ndarray, P, idx, seed: int, min_pixels: int, plane: Plane | None
) -> Segmentation:
    """`segment` of a frame whose mask (`given`) is the object: the plane from the valid pixels off it."""
    shape = frame.depth.shape
    given = np.asarray(given)
    if given.dtype != np.bool_ or given.shape != shape:
        raise FrameError(
            f"the frame's mask must be a bool array of the depth's shape {shape}, got dtype {given.dtype}, "
            f"shape {given.shape}"
        )
    mask = given & frame.valid
    if np.count_nonzero(mask) < max(min_pixels, 1):
        raise FrameError(
            f"the mask holds {np.count_nonzero(mask):,} pixels with a depth, fewer than min_pixels = {min_pixels}: "
            "check that the mask is aligned with the depth image"
        )
    off = ~given.reshape(-1)[idx]
    plane, inliers = _support(P[off], seed, plane)
    table = np.zeros(frame.depth.size, dtype=bool)
    table[idx[off]] = inliers
    height = np.full(frame.depth.size, np.nan)
    height[idx] = plane.height(P)
    return _result(plane, mask, table.reshape(shape), frame, height.reshape(shape))


def _result(plane: Plane, mask, table, frame: Frame, height) -> Segmentation:
    """The Segmentation of an object mask: its pixel count, visible centroid and top."""
    return Segmentation(
        plane=plane,
        mask=mask,
        table=table,
        pixels=int(np.count_nonzero(mask)),
        centroid=_points_of(frame, mask).mean(axis=0),
        top=float(np.max(height[mask])),
    )


def _points_of(frame: Frame, mask: np.ndarray) -> np.ndarray:
    """The camera-frame points (n, 3) of a mask's pixels (all valid), in row-major order."""
    K = frame.intrinsics
    v, u = np.nonzero(mask)
    z = frame.depth[v, u].astype(np.float64)
    return np.column_stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z])


def _nearest_centre(labels: np.ndarray, keep: np.ndarray, frame: Frame) -> int:
    """The label among `keep` whose nearest pixel is nearest the principal point."""
    K = frame.intrinsics
    v, u = np.nonzero(labels)
    lab = labels[v, u]
    d2 = (u - K.cx) ** 2 + (v - K.cy) ** 2
    nearest = np.full(int(lab.max()) + 1, np.inf)
    np.minimum.at(nearest, lab, d2)
    return int(keep[int(np.argmin(nearest[keep]))])


def _check_border(mask: np.ndarray) -> None:
    """Raises FrameError when the object's pixels reach the image border (the object is cut off)."""
    edge = np.zeros_like(mask)
    edge[[0, -1], :] = True
    edge[:, [0, -1]] = True
    n = int(np.count_nonzero(mask & edge))
    if n:
        raise FrameError(
            f"the object touches the image border ({n:,} pixels on the edge): it is cut off; move the camera "
            "back or centre the object"
        )


def _check_split(mask: np.ndarray, frame: Frame, plane: Plane) -> None:
    """Raises FrameError when the object's pixels are two objects in contact: its footprint on the
    plane splits at a neck into two or more parts of over SPLIT_SHARE of its pixels each
    (`_footprint_parts`).

    Objects in contact along a face, which make one convex footprint, pass (nothing in one view
    tells them from one object), and so do pieces of footprint with a gap between them (bridged at
    most by a thread of GAP_CELLS): the image joins them, so the camera cannot see what lies in the
    gap (a tube passing under another). Two objects one behind the other, the nearer hiding where
    they meet, often leave such a gap and pass too: a mask is the way to segment those."""
    points = _points_of(frame, mask)
    spacing = float(np.median(points[:, 2])) / min(frame.intrinsics.fx, frame.intrinsics.fy)
    big = _footprint_parts(points, plane.normal, max(FOOTPRINT_CELL, spacing))
    if len(big) >= 2:
        parts = " and ".join(f"{int(s):,}" for s in np.sort(big)[::-1])
        raise FrameError(
            f"two objects touch: the object nearest the centre splits into {len(big)} parts of {parts} pixels; "
            "separate them or pass the object's mask"
        )


def _footprint_parts(points: np.ndarray, normal: np.ndarray, cell: float) -> np.ndarray:
    """The point counts of the parts, of over SPLIT_SHARE of the points each, into which one
    connected piece of the points' footprint on the plane splits at a neck: two or more, or none.

    The footprint is rasterised at `cell`, closed and filled, and measured by its distance
    transform d (the radius of the largest disc inside it about each cell). Going down the levels t,
    a piece splits when the set d > t holds two parts in it with a disc of radius at least
    t / SPLIT_LEVEL each (and SPLIT_DIP_CELLS more than t, and SPLIT_WIDTH of the largest), seen
    over at least half of their cells (the filled middle of a loop, where the table shows through,
    is no body): two solid bodies of like widths joined by a neck under SPLIT_LEVEL of the smaller
    one's width. A convex footprint never splits, nor does a narrow arm, tube or handle off a wider
    body, nor a knot's loops. Each point goes to its nearest part."""
    a = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(normal, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    ab = points @ np.stack([e1, e2]).T
    cell = max(cell, float(np.ptp(ab, axis=0).max()) / FOOTPRINT_CELLS)
    ij = np.floor((ab - ab.min(axis=0)) / cell).astype(np.intp) + 2
    grid = np.zeros(tuple(ij.max(axis=0) + 3), dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    seen = ndimage.binary_closing(grid, structure=_EIGHT)
    grid = ndimage.binary_fill_holes(seen)
    dist = ndimage.distance_transform_edt(grid)
    piece = ndimage.label(dist > GAP_CELLS, structure=_EIGHT)[0]  # joined through more than a thread
    for t in np.arange(SPLIT_LEVEL * dist.max(), 1.0, -0.5):  # every half cell down, from the highest that can split
        parts, k = ndimage.label(dist > t, structure=_EIGHT)
        if k < 2:
            continue
        ids = np.arange(1, k + 1)
        peaks = np.asarray(ndimage.maximum(dist, parts, ids))
        solid = np.asarray(ndimage.mean(seen, parts, ids)) >= 0.5  # not the filled middle of a loop
        wide = peaks >= SPLIT_WIDTH * dist.max()
        strong = np.flatnonzero(solid & wide & (t <= SPLIT_LEVEL * peaks) & (peaks - t >= SPLIT_DIP_CELLS)) + 1
        if len(strong) < 2:
            continue
        cores = np.where(np.isin(parts, strong), parts, 0)
        nearest = ndimage.distance_transform_edt(cores == 0, return_distances=False, return_indices=True)
        sizes = np.bincount(cores[nearest[0], nearest[1]][ij[:, 0], ij[:, 1]], minlength=k + 1)
        big = strong[sizes[strong] > SPLIT_SHARE * len(points)]
        where = np.asarray(ndimage.maximum(piece, parts, big))  # the piece each big part lies in
        for w in np.unique(where):
            if np.count_nonzero(where == w) >= 2:
                return sizes[big[where == w]]
    return np.zeros(0, dtype=np.intp)
