"""grasp6d: learning 6-DOF grasps for a three-finger underactuated hand from one depth image.

A re-implementation of Zhou & Hauser, "6DOF Grasp Planning by Optimizing a Deep Learning Scoring
Function", with a Rust core (rapier, parry). The subpackages follow the data flow: objects ->
geometry (the hand, qualified sampling, distance, depth images) -> simulation -> dataset ->
model -> training -> planning -> evaluation; viz draws, cli parses the command line. The names
below are the public API of the first stages (arrays in, arrays out; no torch needed).
"""

from ._core import __version__
from .geometry.depth import Camera, random_rotations, render_depth
from .geometry.hand import Hand
from .geometry.queries import hand_distance, hand_intersects
from .geometry.sampling import SampleStats, sample_qualified, sample_qualified_with_stats
from .objects.mesh import Object
from .simulation import SimulationResult, simulate

__all__ = [
    "Camera",
    "Hand",
    "Object",
    "SampleStats",
    "SimulationResult",
    "__version__",
    "hand_distance",
    "hand_intersects",
    "random_rotations",
    "render_depth",
    "sample_qualified",
    "sample_qualified_with_stats",
    "simulate",
]
