"""Hand-object geometry: intersection tests and the signed distance with its gradient, used by the
planner's collision barrier (paper IV.B).

Gradients are with respect to a twist xi = (v, w) applied on the left to the hand pose in the
object frame, T' = expm(xi^) @ T: v translates the hand, w rotates it about the object origin.
"""

from __future__ import annotations

import numpy as np

from . import _core
from ._checks import as_poses, as_threads
from .hand import core_hand
from .objects import core_object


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


def hand_intersects(hand, obj, poses, g=None, threads=None) -> np.ndarray:
    """(n,) bool: whether the hand (open, or unobstructed at command g, scalar or per finger)
    intersects the object at each pose (n,4,4)."""
    P = as_poses(poses)
    if g is not None:
        g = [float(x) for x in np.broadcast_to(np.asarray(g, dtype=np.float64), (3,))]
    return _core.hand_intersects(core_hand(hand), core_object(obj), P, g=g, threads=as_threads(threads))


def twist_matrix(xi) -> np.ndarray:
    """The 4x4 rigid transform expm(xi^) of a twist xi = (v, w), rotation by Rodrigues' formula
    and translation v (the first-order convention the gradients use: p -> R p + v)."""
    xi = np.asarray(xi, dtype=np.float64)
    v, w = xi[:3], xi[3:]
    th = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        R = np.eye(3) + K
    else:
        R = np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * K @ K
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = v
    return T
