"""grasp6d: learning 6-DOF grasps for a three-finger underactuated hand from one depth image.

A re-implementation of Zhou & Hauser, "6DOF Grasp Planning by Optimizing a Deep Learning Scoring
Function", with a Rust core (rapier, parry). The modules follow the data flow:
objects -> sampling -> simulation -> images -> dataset -> model -> training -> planning -> evaluation.
"""

from ._core import __version__
from .hand import Hand
from .objects import Object
from .sampling import sample_qualified, SampleStats, sample_qualified_with_stats
from .geometry import hand_distance, hand_intersects

__all__ = [
    "__version__",
    "Hand",
    "Object",
    "sample_qualified",
    "sample_qualified_with_stats",
    "SampleStats",
    "hand_distance",
    "hand_intersects",
]

try:  # modules written alongside (depth images, simulation); absent while they are built
    from .images import Camera, render_depth, random_rotations  # noqa: F401

    __all__ += ["Camera", "render_depth", "random_rotations"]
except ImportError:  # pragma: no cover
    pass
try:
    from .simulation import simulate  # noqa: F401

    __all__ += ["simulate"]
except ImportError:  # pragma: no cover
    pass
