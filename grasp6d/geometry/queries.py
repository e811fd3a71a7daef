"""Hand-object queries: intersection tests, and the signed distance with its gradient that the
planner's collision barrier uses (paper IV.B). Gradients follow the twist convention of
`grasp6d.poses`: a twist (v, w) applied on the left in the object frame."""

from __future__ import annotations

import numpy as np

from .. import _core
from .._internal.checks import as_poses, as_threads, renamed
from ..objects.mesh import core_object
from .hand import core_hand, finger_commands


def hand_distance(hand, obj, poses, q=None, threads=None, return_points: bool = False):
    """Signed distance (n,) between the hand (open, or at joint angles `q`) and the object at each
    pose (n,4,4), and its gradient (n,6) w.r.t. an object-frame twist (v, w).

    Positive when apart; the negative penetration depth when a box crosses the surface; minus the
    distance to the surface when a box lies inside a closed object. With `return_points`, also the
    witness points on the hand and on the object (n,3) each, in the object frame."""
    P = as_poses(poses)
    if q is not None:
        q = np.ascontiguousarray(q, dtype=np.float64)
    d, g, ph, po = _core.hand_distance(core_hand(hand), core_object(obj), P, q=q, threads=as_threads(threads))
    return (d, g, ph, po) if return_points else (d, g)


def hand_intersects(hand, obj, poses, command=None, threads=None, *, g=None) -> np.ndarray:
    """(n,) bool: whether the hand (open, or unobstructed at finger `command`, scalar or one per
    finger; `g` is its deprecated former name) intersects the object at each pose (n,4,4)."""
    P = as_poses(poses)
    command = renamed(command, g, "command", "g")
    core = core_hand(hand)
    fingers = None if command is None else finger_commands(command, len(core.finger_names))
    return _core.hand_intersects(core, core_object(obj), P, g=fingers, threads=as_threads(threads))
