"""grasp6d: learning 6-DOF grasps for a three-finger underactuated hand from one depth image.

A re-implementation of Zhou & Hauser, "6DOF Grasp Planning by Optimizing a Deep Learning Scoring
Function", with a Rust core (rapier, parry). The modules follow the data flow:
objects -> sampling -> simulation -> images -> dataset -> model -> training -> planning -> evaluation.
"""

from ._core import __version__
from .geometry import hand_distance, hand_intersects
from .hand import Hand
from .objects import Object
from .sampling import SampleStats, sample_qualified, sample_qualified_with_stats

__all__ = [
    "Hand",
    "Object",
    "SampleStats",
    "__version__",
    "hand_distance",
    "hand_intersects",
    "sample_qualified",
    "sample_qualified_with_stats",
]

try:  # modules written alongside (depth images, simulation); absent while they are built
    from .images import Camera, random_rotations, render_depth

    __all__ += ["Camera", "random_rotations", "render_depth"]
except ImportError:  # pragma: no cover
    pass
try:
    from .simulation import simulate

    __all__ += ["simulate"]
except ImportError:  # pragma: no cover
    pass
