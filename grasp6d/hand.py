"""The RobotiQ 3-finger hand: description, named states, collision boxes, and a mesh for pictures.

The hand frame (docs/hand.md): origin at the palm frame origin, +z the approach direction,
+x toward the thumb. Each finger has one command g in [0, command_max] (0 open, 255 closed); the
unobstructed joint angles at g are the coupling table in `fixtures/hand/robotiq_3f.hand.json`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _core
from .data import FIXTURES

#: The hand description shipped with the project (the same text is embedded in the extension).
HAND_DIR = FIXTURES / "hand"


class Hand:
    """A hand model. Immutable; share one instance across calls (its shapes are built once)."""

    def __init__(self, core: _core.Hand):
        self.core = core

    @classmethod
    def default(cls) -> Hand:
        """The RobotiQ 3-finger adaptive gripper of the paper."""
        return cls(_core.Hand.robotiq())

    @classmethod
    def load(cls, urdf: str | Path, params: str | Path | None = None) -> Hand:
        """A hand from a URDF of box links and its parameter file (default: `<stem>.hand.json`
        beside the URDF)."""
        urdf = Path(urdf)
        params = Path(params) if params is not None else urdf.with_suffix(".hand.json")
        for p in (urdf, params):
            if not p.is_file():
                raise FileNotFoundError(f"hand description file not found: {p}")
        return cls(_core.Hand.from_text(urdf.read_text(), params.read_text()))

    # --- description -------------------------------------------------------------------------
    @property
    def command_max(self) -> float:
        """The fully closed command (255)."""
        return self.core.command_max

    @property
    def joint_names(self) -> list[str]:
        return self.core.joint_names

    @property
    def link_names(self) -> list[str]:
        return self.core.link_names

    @property
    def finger_names(self) -> list[str]:
        return self.core.finger_names

    @property
    def finger_joints(self) -> list[list[int]]:
        """For each finger, the indices of its (proximal, medial, distal) joints in a joint vector."""
        return [list(j) for j in self.core.finger_joints]

    @property
    def joint_limits(self) -> np.ndarray:
        """(J, 2) lower and upper limits in radians."""
        return np.asarray(self.core.joint_limits, dtype=np.float64)

    @property
    def radius(self) -> float:
        """Radius (m) of a sphere about the hand origin holding the hand, open or closed."""
        return self.core.radius

    def grasp_center(self) -> np.ndarray:
        """The point between the fingers (hand frame) that sampling aims at the object."""
        return np.asarray(self.core.grasp_center(), dtype=np.float64)

    # --- configurations ----------------------------------------------------------------------
    def unobstructed_angles(self, g: float) -> np.ndarray:
        """(theta1, theta2, theta3) in radians of a finger closing in free space at command g."""
        return np.asarray(self.core.unobstructed_angles(float(g)))

    def joint_angles(self, g=0.0, scissor: float = 0.0) -> np.ndarray:
        """Joint vector of the unobstructed hand at command g (scalar, or one per finger)."""
        g = np.broadcast_to(np.asarray(g, dtype=np.float64), (3,))
        return self.core.joint_angles([float(x) for x in g], float(scissor))

    def state(self, name: str) -> np.ndarray:
        """A named configuration: "open" (g = 0) or "closed" (g = command_max, unobstructed)."""
        states = {"open": 0.0, "closed": self.command_max}
        if name not in states:
            raise ValueError(f"unknown hand state {name!r}; known: {sorted(states)}")
        return self.joint_angles(states[name])

    def boxes(self, q=None, pose=None):
        """Collision boxes at joint angles `q` (default open): (poses (k,4,4), half extents (k,3),
        link index (k,)). Poses are in the hand frame, or in the frame of `pose` if given."""
        q = self.state("open") if q is None else np.ascontiguousarray(q, dtype=np.float64)
        poses, half, links = self.core.boxes(q)
        if pose is not None:
            poses = np.asarray(pose, dtype=np.float64) @ poses
        return poses, half, links

    def mesh(self, pose=None, q=None, g=None):
        """The hand's boxes as one trimesh.Trimesh (for pictures), at joint angles `q` or command
        `g` (default open), placed at `pose` (default identity). Palm grey, fingers blue."""
        import trimesh

        if q is None:
            q = self.joint_angles(0.0 if g is None else g)
        poses, half, links = self.boxes(q, pose)
        parts = []
        for T, h, link in zip(poses, half, links, strict=True):
            b = trimesh.creation.box(extents=2 * h, transform=T)
            color = (150, 150, 150, 255) if self.link_names[link] == "palm" else (70, 110, 200, 255)
            b.visual.face_colors = np.tile(color, (len(b.faces), 1))
            parts.append(b)
        return trimesh.util.concatenate(parts)

    def __repr__(self) -> str:
        return f"Hand(fingers={self.finger_names}, joints={len(self.joint_names)})"


def core_hand(hand) -> _core.Hand:
    """The `_core.Hand` of a Hand (or the core hand itself)."""
    if isinstance(hand, Hand):
        return hand.core
    if isinstance(hand, _core.Hand):
        return hand
    raise TypeError(f"expected a grasp6d.Hand, got {type(hand).__name__}")
