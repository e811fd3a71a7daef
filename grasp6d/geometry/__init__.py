"""The hand and the geometry between hand and object, each a thin layer over the Rust core: the
hand model (`hand`), intersection and signed distance (`queries`), qualified grasps (`sampling`)
and top-down depth images (`depth`)."""

from .depth import Camera, camera_pose, object_in_camera, project, random_rotations, render_depth
from .hand import Hand, core_hand
from .queries import hand_distance, hand_intersects
from .sampling import DEFAULT_CLOSING, SampleStats, sample_qualified, sample_qualified_with_stats, sampling_defaults

__all__ = [
    "DEFAULT_CLOSING",
    "Camera",
    "Hand",
    "SampleStats",
    "camera_pose",
    "core_hand",
    "hand_distance",
    "hand_intersects",
    "object_in_camera",
    "project",
    "random_rotations",
    "render_depth",
    "sample_qualified",
    "sample_qualified_with_stats",
    "sampling_defaults",
]
