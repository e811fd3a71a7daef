"""Type stubs of grasp6d._core, the Rust extension (thin bindings of rust/core).

Arrays are numpy: poses (n, 4, 4) float64 row-major (the hand frame in the object frame), joint
vectors (J,) float64 radians. Core errors raise ValueError; a Rust panic raises RuntimeError.
Long calls release the GIL; `threads=None` uses every core and never changes results.
"""

from typing import Optional, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

def _panic_for_tests() -> None: ...

# --- hand ---
class Hand:
    @staticmethod
    def robotiq() -> Hand: ...
    @staticmethod
    def from_text(urdf: str, params: str) -> Hand: ...
    @property
    def command_max(self) -> float: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def link_names(self) -> list[str]: ...
    @property
    def finger_names(self) -> list[str]: ...
    @property
    def finger_joints(self) -> list[tuple[int, int, int]]: ...
    @property
    def joint_limits(self) -> list[tuple[float, float]]: ...
    @property
    def radius(self) -> float: ...
    def grasp_center(self) -> tuple[float, float, float]: ...
    def unobstructed_angles(self, g: float) -> tuple[float, float, float]: ...
    def joint_angles(self, g: Sequence[float], scissor: float) -> npt.NDArray[np.float64]: ...
    def link_poses(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def boxes(
        self, q: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]: ...

# --- object ---
class ObjectShape:
    def __init__(self, vertices: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]) -> None: ...
    @property
    def vertices(self) -> npt.NDArray[np.float64]: ...
    @property
    def faces(self) -> npt.NDArray[np.int64]: ...
    @property
    def input_center(self) -> tuple[float, float, float]: ...
    @property
    def volume(self) -> float: ...
    @property
    def watertight(self) -> bool: ...
    @property
    def solid(self) -> bool: ...
    @property
    def dropped_faces(self) -> int: ...
    @property
    def radius(self) -> float: ...
    @property
    def bounds(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]: ...

# --- geometry ---
def sample_qualified(
    hand: Hand,
    obj: ObjectShape,
    n: int,
    seed: int,
    step: float = 0.005,
    closing: Optional[Sequence[float]] = None,
    offset_fraction: float = 0.5,
    max_lines: int = 200_000,
    threads: Optional[int] = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
def hand_distance(
    hand: Hand,
    obj: ObjectShape,
    poses: npt.NDArray[np.float64],
    q: Optional[npt.NDArray[np.float64]] = None,
    threads: Optional[int] = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def hand_intersects(
    hand: Hand,
    obj: ObjectShape,
    poses: npt.NDArray[np.float64],
    g: Optional[Sequence[float]] = None,
    threads: Optional[int] = None,
) -> npt.NDArray[np.bool_]: ...

# --- depth ---
# Camera keyword arguments shared by the functions below are those of grasp6d.images.Camera:
# width, height (pixels), distance (m), projection ("perspective" | "orthographic"), fov (rad),
# window (m), near, far (m). Conventions: grasp6d.images / rust/core/src/depth.rs.
def camera_defaults() -> dict[str, int | float | str]: ...
def render_depth(
    obj: ObjectShape,
    transforms: npt.NDArray[np.float64],
    *,
    width: int,
    height: int,
    distance: float,
    projection: str,
    fov: float,
    window: float,
    near: float,
    far: float,
    threads: Optional[int] = None,
    traversal: str = "tiles",
) -> npt.NDArray[np.float32]: ...
def camera_pose(
    *, width: int, height: int, distance: float, projection: str, fov: float, window: float, near: float, far: float
) -> npt.NDArray[np.float64]: ...
def project_points(
    points: npt.NDArray[np.float64],
    *,
    width: int,
    height: int,
    distance: float,
    projection: str,
    fov: float,
    window: float,
    near: float,
    far: float,
) -> npt.NDArray[np.float64]: ...
def camera_fits(
    radius: float,
    *,
    width: int,
    height: int,
    distance: float,
    projection: str,
    fov: float,
    window: float,
    near: float,
    far: float,
) -> bool: ...
# --- end depth ---
