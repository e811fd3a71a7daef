"""grasp6d: learning 6-DOF grasps for an underactuated hand from one depth image.

A re-implementation of Zhou & Hauser, "6DOF Grasp Planning by Optimizing a Deep Learning Scoring
Function", with a Rust core (rapier, parry). The subpackages follow the data flow: objects ->
geometry (any hand from its URDF, qualified sampling, distance, depth images) -> simulation -> dataset ->
model -> training -> planning -> evaluation; viz draws, cli parses the command line. The names
below are the public API of the first stages (arrays in, arrays out; no torch needed), and
`plan_from_frame`, a grasp from one depth frame, imported when first used (it needs torch).
"""

from ._core import __version__
from .geometry.depth import Camera, random_rotations, render_depth
from .geometry.hand import Hand
from .geometry.queries import hand_distance, hand_intersects
from .geometry.sampling import SampleStats, sample_qualified, sample_qualified_with_stats
from .objects.mesh import Object
from .observation.frame import FrameError, Intrinsics
from .simulation import SimulationResult, simulate

__all__ = [
    "Camera",
    "FrameError",
    "Hand",
    "Intrinsics",
    "Object",
    "SampleStats",
    "SimulationResult",
    "__version__",
    "hand_distance",
    "hand_intersects",
    "plan_from_frame",
    "random_rotations",
    "render_depth",
    "sample_qualified",
    "sample_qualified_with_stats",
    "simulate",
]


def __getattr__(name: str):
    """`plan_from_frame`, imported on first use: planning imports torch, which `import grasp6d`
    must not (it takes seconds, and the geometry and simulation need none)."""
    if name == "plan_from_frame":
        from .planning.frame import plan_from_frame  # cost: imports torch

        return plan_from_frame
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
