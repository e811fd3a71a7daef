"""Object estimates from one frame, for verified planning to simulate on: the observed solid
itself ("solid", conservative: it holds the object's shadow) or its symmetric completion
("symmetric", after Bohg et al. 2011, "Mind the Gap"): the seen surface mirrored about the
vertical plane through the estimated centre of mass facing the camera, the heightfield of seen and
mirrored points filled down to the plane, and clipped to the solid, which always holds the true
object: each column runs from the lower of its points' top and the solid's top down to the
solid's bottom (the plane, or higher where the seen surface overhangs it: a lying cylinder's
underside, a knot's loops).

An estimate other than the solid is built in the same input coordinates as the solid (the plane
frame of `observed.observe`), so its `input_center` says where its own object frame (at its
centre of mass, as `Object.from_arrays` puts it) lies: `Object.origin_in` turns poses between
the two.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .. import _core
from ..geometry.depth import Camera, render_depth
from ..objects.mesh import Object
from .frame import Frame, FrameError
from .observed import MIN_HEIGHT, Observation, convex_parts

#: The estimates verified planning can simulate on, and the default: on the measured frames the
#: completion finds about twice the solid's plans that hold on the true object, as precisely
#: (docs/results.md, Planning from a depth frame).
ESTIMATES = ("solid", "symmetric")
DEFAULT_ESTIMATE = "symmetric"
#: The completion's grid cell, in the frame's pixels at the object's median depth: a seen top
#: face tilted 30 degrees to the camera spreads its points to 1 / cos 30 = 1.15 pixels on the table.
CELL_PIXELS = 1.5
#: The grid's cells across the window, at most (its triangles, about 4 per cell, stay few).
MAX_CELLS = 128
#: The grid's window over the solid's bounding radius, as in `Observation.estimate_centre`.
WINDOW_RADII = 2.2
#: The grid camera's clearance above the solid's bounding sphere (m), as `estimate_centre`'s.
CLEARANCE = 0.1
#: Gaps between the binned points closed, at most this many cells wide.
CLOSING_CELLS = 3
#: Below this length the horizontal viewing direction is undefined (a camera straight above the
#: centre): the mirror is skipped, since from there the seen top is the whole heightfield.
MIN_DIRECTION = 1e-6


def check_estimate(estimate: str) -> None:
    """Refuses an estimate that is not one of `ESTIMATES`, before any work is done."""
    if estimate not in ESTIMATES:
        raise ValueError(f"estimate must be one of {ESTIMATES}, got {estimate!r}")


def estimate_object(frame: Frame, obs: Observation, estimate: str) -> Object:
    """The object `estimate` (one of `ESTIMATES`) of an observation of `frame`."""
    check_estimate(estimate)
    return obs.obj if estimate == "solid" else symmetric_completion(frame, obs)


def seen_points(frame: Frame, obs: Observation) -> np.ndarray:
    """(n, 3) the object's pixels with readings, back-projected into the object frame."""
    points, idx = frame.points()
    points = points[obs.segmentation.mask.reshape(-1)[idx]]
    if not len(points):
        raise FrameError("the object's pixels have no depth readings; check the mask and the frame")
    T = obs.camera_in_object
    return points @ T[:3, :3].T + T[:3, 3]


def mirrored(points: np.ndarray, obs: Observation) -> np.ndarray:
    """`points` mirrored about the vertical plane through `obs.centre` whose normal is the
    direction from the camera to the centre, along the table (none if the camera is above it)."""
    n = obs.centre - obs.camera_in_object[:3, 3]
    n[2] = 0.0
    length = float(np.linalg.norm(n))
    if length < MIN_DIRECTION:
        return np.zeros((0, 3))
    n /= length
    return points - 2.0 * ((points - obs.centre) @ n)[:, None] * n


def grid_camera(frame: Frame, obs: Observation, points: np.ndarray) -> Camera:
    """The orthographic top-down camera above `obs.centre` whose pixels are the completion's
    cells: about `CELL_PIXELS` of the frame's pixels wide, at most `MAX_CELLS` across."""
    r = float(np.abs(obs.obj.bounds).max())
    window = WINDOW_RADII * r
    depth = float(np.median(np.linalg.norm(points - obs.camera_in_object[:3, 3], axis=1)))
    cell = CELL_PIXELS * depth / min(frame.intrinsics.fx, frame.intrinsics.fy)
    cells = int(np.clip(np.ceil(window / cell), 2, MAX_CELLS))
    return Camera.orthographic(
        width=cells, height=cells, window=window, distance=r + CLEARANCE, far=2 * (r + CLEARANCE)
    )


def to_cells(points: np.ndarray, obs: Observation, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """The grid cells (row, column) of points (object frame) seen by `grid_camera`."""
    s, c = camera.focal_length, (camera.width - 1) / 2
    u = np.round((points[:, 0] - obs.centre[0]) * s + c).astype(int)
    v = np.round(c - (points[:, 1] - obs.centre[1]) * s).astype(int)
    return v, u


def solid_heights(obs: Observation, camera: Camera) -> np.ndarray:
    """(H, W) the solid's top over each cell (object frame z), NaN where it has none: an
    orthographic raycast from above its estimated centre, as `Observation.estimate_centre`."""
    image = render_depth(obs.obj, obs.view_pose[None], camera=camera)[0].astype(np.float64)
    top = camera.distance - image + obs.centre[2]
    top[image >= camera.background] = np.nan
    return top


def solid_bottoms(obs: Observation, camera: Camera, floor: float) -> np.ndarray:
    """(H, W) the solid's bottom under each cell (object frame z): a raycast of it turned upside
    down, at `floor` within `MIN_HEIGHT` of it and where the raycast sees nothing."""
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # a half turn about x: the rows reversed, z down
    image = render_depth(obs.obj, (flip @ obs.view_pose)[None], camera=camera)[0].astype(np.float64)[::-1]
    bottom = obs.centre[2] - camera.distance + image
    return np.where((image >= camera.background) | (bottom < floor + MIN_HEIGHT), floor, bottom)


def point_heights(points: np.ndarray, obs: Observation, camera: Camera) -> np.ndarray:
    """(H, W) the highest point in each cell, NaN where none falls."""
    v, u = to_cells(points, obs, camera)
    inside = (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
    top = np.full((camera.height, camera.width), -np.inf)
    np.maximum.at(top, (v[inside], u[inside]), points[inside, 2])
    top[~np.isfinite(top)] = np.nan
    return top


def completed_heights(points: np.ndarray, solid: np.ndarray) -> np.ndarray:
    """(H, W) the heightfield: the points' cells with small gaps closed and enclosed holes filled,
    a cell without a point given its nearest point's height; inside the solid's footprint and
    never above its top. NaN outside."""
    has = np.isfinite(points)
    if not has.any():
        return np.full(points.shape, np.nan)
    closing = np.ones((CLOSING_CELLS, CLOSING_CELLS), bool)
    footprint = ndimage.binary_fill_holes(ndimage.binary_closing(has, closing) | has) & np.isfinite(solid)
    _, (iv, iu) = ndimage.distance_transform_edt(~has, return_indices=True)
    heights = np.fmin(points[iv, iu], solid)
    return np.where(footprint, heights, np.nan)


def without_pinches(cells: np.ndarray) -> np.ndarray:
    """The cells with those that touch another only at a corner removed (one of each such pair),
    so that every edge of the heightfield's mesh has two faces."""
    cells = cells.copy()
    while True:
        a, b, c, d = cells[:-1, :-1], cells[:-1, 1:], cells[1:, :-1], cells[1:, 1:]
        diagonal = a & d & ~b & ~c
        anti = b & c & ~a & ~d
        if not (diagonal.any() or anti.any()):
            return cells
        cells[:-1, :-1] &= ~diagonal
        cells[:-1, 1:] &= ~anti


def at_corners(cells: np.ndarray, values: np.ndarray, reduce) -> np.ndarray:
    """(H + 1, W + 1) `reduce` (np.minimum or np.maximum) of the cells' values around each corner
    of the grid; NaN at corners of no cell."""
    h, w = cells.shape
    padded = np.full((h + 2, w + 2), np.nan)
    padded[1:-1, 1:-1][cells] = values[cells]
    around = np.stack([padded[:-1, :-1], padded[:-1, 1:], padded[1:, :-1], padded[1:, 1:]])
    empty = np.isnan(around).all(axis=0)
    fill = np.inf if reduce is np.minimum else -np.inf
    out = reduce.reduce(np.where(np.isnan(around), fill, around), axis=0)
    return np.where(empty, np.nan, out)


def column_mesh(cells: np.ndarray, tops: np.ndarray, bottoms: np.ndarray):
    """The closed mesh of the cells' columns, from `tops` down to `bottoms`, over the grid's corners
    (each corner's top the lowest of its cells', its bottom the highest, so the column stays within
    each cell's; at least `MIN_HEIGHT` under its top). Returns the corners' (row, column) (n, 2),
    vertices (2n, 3) in grid units with z in metres (top and bottom of each corner alternating) and
    triangles (m, 3) facing out."""
    top = at_corners(cells, tops, np.minimum)
    used = np.isfinite(top)
    bottom = np.minimum(at_corners(cells, bottoms, np.maximum), top - MIN_HEIGHT)
    index = np.full(top.shape, -1)
    index[used] = np.arange(used.sum())
    p, q = np.nonzero(used)
    vertices = np.repeat(np.c_[q, p, top[used]].astype(np.float64), 2, axis=0)
    vertices[1::2, 2] = bottom[used]
    return np.c_[p, q], vertices, column_faces(cells, index)


def column_faces(cells: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(m, 3) the triangles of the cells' columns: tops, bottoms and the walls where a cell has no
    neighbour; `index` (H + 1, W + 1) numbers the corners, whose top vertex is 2 i, bottom 2 i + 1."""
    v, u = np.nonzero(cells)
    # counterclockwise seen from above (x along columns, y against rows), each with its neighbour
    a, b, c, d = index[v + 1, u], index[v + 1, u + 1], index[v, u + 1], index[v, u]
    occupied = np.pad(cells, 1)
    edges = [(a, b, occupied[v + 2, u + 1]), (b, c, occupied[v + 1, u + 2])]
    edges += [(c, d, occupied[v, u + 1]), (d, a, occupied[v + 1, u])]
    faces = [np.c_[2 * a, 2 * b, 2 * c], np.c_[2 * a, 2 * c, 2 * d]]
    faces += [np.c_[2 * a + 1, 2 * c + 1, 2 * b + 1], np.c_[2 * a + 1, 2 * d + 1, 2 * c + 1]]
    for first, second, inner in edges:
        s, t = first[~inner], second[~inner]
        faces += [np.c_[2 * s + 1, 2 * t + 1, 2 * t], np.c_[2 * s + 1, 2 * t, 2 * s]]
    return np.concatenate(faces)


def symmetric_completion(frame: Frame, obs: Observation) -> Object:
    """The symmetric completion of the observed object (see the module), in the solid's input
    coordinates, with its convex parts for simulation (tiles of columns, as the solid's). The
    solid itself where no cell of the completion is left."""
    seen = seen_points(frame, obs)
    camera = grid_camera(frame, obs, seen)
    points = np.concatenate([seen, mirrored(seen, obs)])
    floor = -float(obs.plane[3])
    tops = completed_heights(point_heights(points, obs, camera), solid_heights(obs, camera))
    tops = np.maximum(tops, floor + MIN_HEIGHT)  # as the solid's own surface; NaN stays NaN
    bottoms = solid_bottoms(obs, camera, floor)
    with np.errstate(invalid="ignore"):
        cells = without_pinches(tops - bottoms >= MIN_HEIGHT)  # NaN: no cell
    if not cells.any():
        return obs.obj
    corners, vertices, faces = column_mesh(cells, tops, bottoms)
    s, c = camera.focal_length, (camera.width - 1) / 2
    # a corner sits half a cell before its cell's centre, in x and in y (see `to_cells`)
    vertices[:, 0] = (vertices[:, 0] - 0.5 - c) / s + obs.centre[0]
    vertices[:, 1] = -(vertices[:, 1] - 0.5 - c) / s + obs.centre[1]
    est = Object.from_arrays(vertices + obs.obj.input_center, faces, name="symmetric")
    _core.sim_set_convex_parts(est.shape, convex_parts(vertices + obs.obj.origin_in(est), corners, 1))
    return est
