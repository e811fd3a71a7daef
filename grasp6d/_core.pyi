"""Type stubs of grasp6d._core, the Rust extension (thin bindings of rust/core).

Arrays are numpy: poses (n, 4, 4) float64 row-major (the hand frame in the object frame), joint
vectors (J,) float64 radians. Core errors raise ValueError; a Rust panic raises RuntimeError.
Long calls release the GIL; `threads=None` uses every core and never changes results.
"""

import os
from collections.abc import Mapping, Sequence
from typing import Any, TypedDict, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "SIM_FINGER_STOP_NAMES",
    "SIM_INVALID_NAMES",
    "SIM_LABEL_NAMES",
    "BfgsRuns",
    "BfgsSettings",
    "Hand",
    "ObjectShape",
    "ObjectiveTerms",
    "PlanObjective",
    "PlanSettings",
    "PoseHead",
    "__version__",
    "_panic_for_tests",
    "camera_defaults",
    "camera_fits",
    "camera_pose",
    "check_poses",
    "features_of_rpy",
    "hand_distance",
    "hand_intersects",
    "observed_solid",
    "plane_distance",
    "project_points",
    "render_depth",
    "sample_qualified",
    "sampling_defaults",
    "sim_check_params",
    "sim_convex_parts",
    "sim_decomposition_defaults",
    "sim_default_params",
    "sim_is_cached",
    "sim_replay",
    "sim_set_convex_parts",
    "simulate",
]

__version__: str

def _panic_for_tests() -> None: ...

# --- hand ---
@final
class Hand:
    @staticmethod
    def shipped(name: str) -> Hand: ...
    @staticmethod
    def shipped_names() -> list[str]: ...
    @staticmethod
    def shipped_mesh_bytes(name: str) -> dict[str, bytes]: ...
    @staticmethod
    def from_text(
        urdf: str,
        actuation: str,
        base_dir: str | os.PathLike[str] | None = None,
        package_dirs: Sequence[str | os.PathLike[str]] = ...,
        cache_dir: str | os.PathLike[str] | None = None,
        mesh_bytes: Mapping[str, bytes] | None = None,
        decomposition: Mapping[str, float] | None = None,
    ) -> Hand: ...
    @property
    def meshes(self) -> list[dict[str, Any]]: ...
    @property
    def merged_links(self) -> list[tuple[str, str]]: ...
    @property
    def shape_hulls(self) -> list[tuple[list[list[float]], list[list[int]]] | None]: ...
    @property
    def name(self) -> str: ...
    @property
    def urdf_text(self) -> str: ...
    @property
    def actuation_text(self) -> str: ...
    @property
    def mimic_mismatches(self) -> list[str]: ...
    @property
    def simulation_defaults(self) -> dict[str, float | int]: ...
    @property
    def posture(self) -> tuple[str, float]: ...
    @property
    def finger_rules(self) -> list[str]: ...
    @property
    def sampler_closing(self) -> list[float]: ...
    @property
    def grip_force(self) -> tuple[float, float, float]: ...
    @property
    def command_max(self) -> float: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def link_names(self) -> list[str]: ...
    @property
    def finger_names(self) -> list[str]: ...
    @property
    def finger_joints(self) -> list[list[int]]: ...
    @property
    def finger_links(self) -> list[list[int]]: ...
    @property
    def shape_kinds(self) -> list[tuple[str, float, float]]: ...
    @property
    def joint_prismatic(self) -> list[bool]: ...
    @property
    def joint_limits(self) -> list[tuple[float, float]]: ...
    @property
    def radius(self) -> float: ...
    def grasp_center(self) -> tuple[float, float, float]: ...
    def unobstructed_angles(self, g: float, finger: int = 0) -> list[float]: ...
    def joint_angles(self, g: Sequence[float], posture: float | None = None) -> npt.NDArray[np.float64]: ...
    def link_poses(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def boxes(
        self, q: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]: ...
    def plausibility(self, grip_force: float | None = None) -> dict[str, Any]: ...

# --- object ---
@final
class ObjectShape:
    def __new__(cls, vertices: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]) -> ObjectShape: ...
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
    step: float | None = None,
    closing: Sequence[float] | None = None,
    offset_fraction: float | None = None,
    spacing: float | None = None,
    max_lines: int | None = None,
    threads: int | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
def check_poses(poses: npt.NDArray[np.float64], name: str = "poses") -> None: ...
def sampling_defaults(hand: Hand | None = None) -> dict[str, float | int | list[float]]: ...
def hand_distance(
    hand: Hand,
    obj: ObjectShape,
    poses: npt.NDArray[np.float64],
    q: npt.NDArray[np.float64] | None = None,
    threads: int | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def hand_intersects(
    hand: Hand,
    obj: ObjectShape,
    poses: npt.NDArray[np.float64],
    g: Sequence[float] | None = None,
    threads: int | None = None,
) -> npt.NDArray[np.bool_]: ...

# --- depth ---
# `camera` below is a dict as grasp6d.images.Camera.to_dict() gives it: width, height (pixels),
# distance (m), projection ("perspective" | "orthographic"), fov (rad), window (m), near, far (m).
# Conventions: grasp6d.images / rust/core/src/depth.rs.
class _CameraDict(TypedDict):
    width: int
    height: int
    distance: float
    projection: str
    fov: float
    window: float
    near: float
    far: float

def camera_defaults() -> _CameraDict: ...
def render_depth(
    obj: ObjectShape,
    transforms: npt.NDArray[np.float64],
    camera: dict[str, int | float | str],
    *,
    threads: int | None = None,
    traversal: str = "tiles",
) -> npt.NDArray[np.float32]: ...
def camera_pose(camera: dict[str, int | float | str]) -> npt.NDArray[np.float64]: ...
def project_points(
    points: npt.NDArray[np.float64], camera: dict[str, int | float | str]
) -> npt.NDArray[np.float64]: ...
def camera_fits(radius: float, camera: dict[str, int | float | str]) -> bool: ...

# --- end depth ---

# --- simulation ---
# Grasp labels by physics (rust/core/src/sim). `params` keys are those of sim_default_params (SI
# units); `decomposition` keys those of sim_decomposition_defaults. Per-grasp dicts hold numpy
# arrays: label (n,) int8 (SIM_LABEL_NAMES), shakes_survived (n,) int32, invalid_code (n,) int8
# (SIM_INVALID_NAMES), invalid_reason (list of n str), object_start / object_after_closing /
# object_final (n, 4, 4) in the hand frame, displacement (n, 3), rotation (n,),
# speed_after_closing (n, 2), touching (n, L) bool, finger_angles / finger_targets / blocked_at
# (n, 3, 3), finger_command (n, 3), finger_stop (n, 3) int8 (SIM_FINGER_STOP_NAMES), sim_time,
# closing_time, shake_slip, max_penetration, penetration_after_closing, max_speed (n,) float64,
# steps (n,) int64, refinements (n,) int32, left_region (n,) bool, cpu_seconds (n, 3) (set-up,
# closing, shaking; every attempt).
SIM_LABEL_NAMES: list[str]
SIM_INVALID_NAMES: list[str]
SIM_FINGER_STOP_NAMES: list[str]

class _SimReplay(TypedDict):
    times: npt.NDArray[np.float64]  # (T,) s
    phase: npt.NDArray[np.int32]  # (T,) 0: closing, k: shake k
    links: npt.NDArray[np.float64]  # (T, L, 4, 4)
    object: npt.NDArray[np.float64]  # (T, 4, 4)
    outcome: dict[str, npt.NDArray[np.generic] | list[str]]  # as `simulate` gives it, for one grasp

def simulate(
    hand: Hand,
    obj: ObjectShape,
    poses: npt.NDArray[np.float64],
    seed: int,
    params: dict[str, float | int | bool | None] | None = None,
    decomposition: dict[str, float | int] | None = None,
    threads: int | None = None,
) -> dict[str, npt.NDArray[np.generic] | list[str]]: ...
def sim_replay(
    hand: Hand,
    obj: ObjectShape,
    pose: npt.NDArray[np.float64],
    seed: int,
    index: int = 0,
    params: dict[str, float | int | bool | None] | None = None,
    decomposition: dict[str, float | int] | None = None,
) -> _SimReplay: ...
def sim_default_params(hand: Hand) -> dict[str, float | int | bool | None]: ...
def sim_check_params(hand: Hand, params: dict[str, float | int | bool | None] | None = None) -> None: ...
def sim_decomposition_defaults() -> dict[str, float | int]: ...
def sim_convex_parts(
    obj: ObjectShape, decomposition: dict[str, float | int] | None = None
) -> list[npt.NDArray[np.float64]]: ...
def sim_set_convex_parts(
    obj: ObjectShape, parts: Sequence[npt.NDArray[np.float64]], decomposition: dict[str, float | int] | None = None
) -> int: ...
def sim_is_cached(obj: ObjectShape, decomposition: dict[str, float | int] | None = None) -> bool: ...

# --- end simulation ---

# --- planning ---
# The planner's objective and its BFGS (rust/core/src/planning.rs). A plan g (n, 6) is
# (x, y, z, roll, pitch, yaw) of the hand in the camera frame. Settings and results cross as
# named classes (PlanSettings, BfgsSettings, ObjectiveTerms, BfgsRuns).
_Arr = npt.NDArray[np.float64]

@final
class PoseHead:
    def __new__(
        cls,
        h0: _Arr,
        w0: _Arr,
        offset: _Arr,
        scale: _Arr,
        layers: Sequence[tuple[str] | tuple[str, float] | tuple[str, float, float] | tuple[str, _Arr, _Arr]],
    ) -> PoseHead: ...
    @property
    def dim(self) -> int: ...
    def scores(self, features: _Arr, with_grad: bool = True) -> tuple[_Arr, _Arr | None]: ...

@final
class PlanObjective:
    def __new__(
        cls,
        head: PoseHead,
        hand: Hand,
        obj: ObjectShape,
        encoding: str,
        camera_in_object: _Arr,
        workspace_radius: float,
        plane: tuple[float, float, float, float] | None = None,
    ) -> PlanObjective: ...
    def evaluate(
        self,
        g: _Arr,
        settings: PlanSettings,
        scores: _Arr | None = None,
        score_grads: _Arr | None = None,
        threads: int | None = None,
    ) -> ObjectiveTerms: ...
    def bfgs(self, g: _Arr, settings: PlanSettings, bfgs: BfgsSettings, threads: int | None = None) -> BfgsRuns: ...

@final
class PlanSettings:
    def __new__(
        cls,
        *,
        alpha: float,
        eps: float,
        barrier: bool,
        workspace_weight: float,
        log_prob: bool,
        margin_translation: float,
        margin_rotation: float,
    ) -> PlanSettings: ...
    @property
    def alpha(self) -> float: ...
    @property
    def eps(self) -> float: ...
    @property
    def barrier(self) -> bool: ...
    @property
    def workspace_weight(self) -> float: ...
    @property
    def log_prob(self) -> bool: ...
    @property
    def margin_translation(self) -> float: ...
    @property
    def margin_rotation(self) -> float: ...

@final
class BfgsSettings:
    def __new__(
        cls,
        *,
        max_iter: int,
        gtol: float,
        ftol: float,
        max_step_translation: float,
        max_step_rotation: float,
        step_translation: float,
        step_rotation: float,
    ) -> BfgsSettings: ...
    @property
    def max_iter(self) -> int: ...
    @property
    def gtol(self) -> float: ...
    @property
    def ftol(self) -> float: ...
    @property
    def max_step_translation(self) -> float: ...
    @property
    def max_step_rotation(self) -> float: ...
    @property
    def step_translation(self) -> float: ...
    @property
    def step_rotation(self) -> float: ...

@final
class ObjectiveTerms:
    @property
    def value(self) -> _Arr: ...
    @property
    def grad(self) -> _Arr: ...
    @property
    def score(self) -> _Arr: ...
    @property
    def score_grad(self) -> _Arr: ...
    @property
    def distance(self) -> _Arr: ...
    @property
    def distance_grad(self) -> _Arr: ...
    @property
    def workspace(self) -> _Arr: ...
    @property
    def workspace_grad(self) -> _Arr: ...

@final
class BfgsRuns:
    @property
    def g(self) -> _Arr: ...
    @property
    def value(self) -> _Arr: ...
    @property
    def score(self) -> _Arr: ...
    @property
    def distance(self) -> _Arr: ...
    @property
    def iterations(self) -> npt.NDArray[np.int64]: ...
    @property
    def evaluations(self) -> npt.NDArray[np.int64]: ...
    @property
    def success(self) -> npt.NDArray[np.bool_]: ...
    @property
    def trajectory_lengths(self) -> npt.NDArray[np.int64]: ...
    @property
    def trajectories(self) -> _Arr: ...

def features_of_rpy(g: _Arr, encoding: str) -> tuple[_Arr, _Arr]: ...

# --- end planning ---

# --- observation ---
# A depth frame's object as geometry (rust/core/src/observed.rs). `intrinsics`: fx, fy, cx, cy,
# width, height (grasp6d.observation.frame.Intrinsics.to_dict()); a plane n.p + offset = 0 with
# unit normal n toward its free side.
def observed_solid(
    depth: npt.NDArray[np.float32],
    mask: npt.NDArray[np.bool_],
    intrinsics: dict[str, float | int],
    normal: tuple[float, float, float],
    offset: float,
    min_height: float,
    stride: int = 1,
) -> dict[str, Any]: ...
def plane_distance(
    hand: Hand,
    poses: _Arr,
    normal: tuple[float, float, float],
    offset: float,
    threads: int | None = None,
) -> dict[str, _Arr]: ...

# --- end observation ---
