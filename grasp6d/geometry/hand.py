"""A hand: its description (a URDF and an actuation file, docs/hands.md), named states, collision
boxes, and a mesh for pictures.

The hand frame (docs/hands.md): +z the approach direction. Each finger has one command in
[0, command_max] (0 open); the unobstructed joint positions at a command are the finger's
coupling curves, and its rule says how contacts change them. Three hands ship (`Hand.names()`),
the RobotiQ 3-finger of the paper first; their files are also embedded in the extension.
"""

from __future__ import annotations

import base64
import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import _core
from .._internal.checks import as_rigid_poses, renamed
from .._internal.shipped import HAND_DIR

__all__ = ["DEFAULT_HAND", "HAND_DIR", "Hand", "core_hand", "finger_commands"]

# trimesh is imported by `Hand.mesh`, for pictures only: it takes about two seconds to import.

#: The paper's hand, the default everywhere.
DEFAULT_HAND = "robotiq_3f"


def finger_commands(command, fingers: int = 3) -> list[float]:
    """A command for each of `fingers` fingers from a scalar or one value per finger."""
    c = np.asarray(command, dtype=np.float64)
    if c.ndim > 1 or (c.ndim == 1 and c.shape[0] not in (1, fingers)):
        raise ValueError(f"give one command or {fingers} (one per finger), got shape {c.shape}")
    return [float(x) for x in np.broadcast_to(c, (fingers,))]


class Hand:
    """A hand model. Immutable; share one instance across calls (its shapes are built once)."""

    def __init__(self, core: _core.Hand, mesh_bytes: dict[str, bytes] | None = None, decomposition: dict | None = None):
        if not isinstance(core, _core.Hand):
            raise TypeError(
                f"Hand wraps a _core.Hand, got {type(core).__name__}: use Hand.default(), "
                "Hand.shipped(name), Hand.load(urdf) or Hand.resolve(...)"
            )
        self.core = core
        #: the bytes of each collision mesh by its filename as the URDF writes it, and the
        #: decomposition settings they were reduced with: what a record needs to rebuild the hand
        self.mesh_bytes = dict(mesh_bytes or {})
        self.decomposition = decomposition

    @classmethod
    def default(cls) -> Hand:
        """The RobotiQ 3-finger adaptive gripper of the paper."""
        return cls(_core.Hand.shipped(_core.Hand.shipped_names()[0]))

    @staticmethod
    def names() -> list[str]:
        """The shipped hands, the default first."""
        return list(_core.Hand.shipped_names())

    @classmethod
    def shipped(cls, name: str) -> Hand:
        """A shipped hand by name (`Hand.names()`)."""
        return cls(_core.Hand.shipped(name), _core.Hand.shipped_mesh_bytes(name))

    @classmethod
    def load(
        cls,
        urdf: str | Path,
        actuation: str | Path | None = None,
        *,
        package_dirs: Sequence[str | Path] = (),
        cache_dir: str | Path | None = None,
        decomposition: dict | None = None,
    ) -> Hand:
        """A hand from a URDF and its actuation file (default: `<stem>.hand.json` beside the
        URDF), validated (docs/hands.md says what is checked). The URDF's `<mesh>`es are read
        from its folder (relative and `file://` paths) and `package://` ones found in its folder,
        its parents or `package_dirs`; each is reduced to convex pieces (`decomposition`: the
        settings of `grasp6d.simulation.decomposition_defaults()`), kept in memory and, with
        `cache_dir`, on disk."""
        urdf = Path(urdf)
        actuation = Path(actuation) if actuation is not None else urdf.with_suffix(".hand.json")
        for p in (urdf, actuation):
            if not p.is_file():
                raise FileNotFoundError(f"hand description file not found: {p}")
        core = _core.Hand.from_text(
            urdf.read_text(),
            actuation.read_text(),
            base_dir=urdf.resolve().parent,
            package_dirs=[Path(d) for d in package_dirs],
            cache_dir=None if cache_dir is None else Path(cache_dir),
            decomposition=decomposition,
        )
        # the files as the core found and hashed them (`sha256` checks they did not change since)
        mesh_bytes = {m["filename"]: Path(m["path"]).read_bytes() for m in core.meshes}
        hand = cls(core, mesh_bytes, decomposition)
        hand._check_mesh_bytes()
        return hand

    def _check_mesh_bytes(self) -> None:
        """Refuses mesh bytes that are not those the core reduced (a file changed while loading,
        or a record altered)."""
        for m in self.core.meshes:
            data = self.mesh_bytes.get(m["filename"])
            if data is None or hashlib.sha256(data).hexdigest() != m["sha256"]:
                raise ValueError(
                    f"hand {self.name}: the bytes of mesh {m['filename']!r} are not those it was built from"
                )

    @classmethod
    def resolve(
        cls,
        hand: str | Path | Hand | None = None,
        actuation: str | Path | None = None,
        *,
        package_dirs: Sequence[str | Path] = (),
    ) -> Hand:
        """The hand a user names: None (the default), a shipped hand's name, a URDF path (with its
        actuation file, its package:// meshes found also in `package_dirs`), or a Hand."""
        if isinstance(hand, Hand):
            return hand
        if hand is None or str(hand) == DEFAULT_HAND:
            if actuation is not None:
                raise ValueError(
                    "an actuation file goes with a URDF: give --hand my_hand.urdf --actuation my_hand.json"
                )
            return cls.default()
        if str(hand) in cls.names():
            if actuation is not None:
                raise ValueError(f"{hand} is a shipped hand; an actuation file goes with a URDF")
            return cls.shipped(str(hand))
        if str(hand).endswith(".urdf") or Path(hand).is_file():
            return cls.load(hand, actuation, package_dirs=package_dirs)
        raise ValueError(f"unknown hand {hand!r}: give a shipped hand ({', '.join(cls.names())}) or a URDF file")

    # --- identity ------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """The hand's name, from its actuation file."""
        return self.core.name

    @property
    def sha256(self) -> str:
        """Digest of the description: the URDF and actuation texts and, for a hand with meshes,
        each mesh's bytes and the settings of its reduction to convex pieces (its cache key).
        What datasets and models record."""
        h = hashlib.sha256()
        for text in (self.core.urdf_text, self.core.actuation_text):
            h.update(text.encode())
            h.update(b"\0")
        for m in self.core.meshes:  # none for box, cylinder and sphere hands: their digest is the texts'
            h.update(f"{m['filename']}\0{m['key']}\0".encode())
        return h.hexdigest()

    def record(self) -> dict:
        """The hand as datasets and models record it: name, digest, both texts and, for a hand
        with meshes, their bytes (base64) and decomposition settings: enough to rebuild it."""
        out: dict = {
            "name": self.name,
            "sha256": self.sha256,
            "urdf": self.core.urdf_text,
            "actuation": self.core.actuation_text,
        }
        if self.core.meshes:
            self._check_mesh_bytes()
            out["meshes"] = {name: base64.b64encode(data).decode() for name, data in sorted(self.mesh_bytes.items())}
            out["decomposition"] = self.decomposition
        return out

    @classmethod
    def from_record(cls, record: dict | None) -> Hand:
        """The hand of a dataset's or model's record (None: the default, recorded before hands
        were)."""
        if not record:
            return cls.default()
        missing = [k for k in ("urdf", "actuation") if k not in record]
        if missing:
            raise ValueError(f"the hand record {record.get('name')!r} lacks {' and '.join(missing)}")
        meshes = {name: base64.b64decode(data) for name, data in record.get("meshes", {}).items()}
        decomposition = record.get("decomposition")
        core = _core.Hand.from_text(record["urdf"], record["actuation"], mesh_bytes=meshes, decomposition=decomposition)
        hand = cls(core, meshes, decomposition)
        hand._check_mesh_bytes()
        if hand.sha256 != record.get("sha256", hand.sha256):
            raise ValueError(f"the recorded hand {record.get('name')!r} does not match its digest")
        return hand

    def same_as(self, other: Hand) -> bool:
        """Whether two hands have the same description."""
        return self.sha256 == other.sha256

    @property
    def is_default(self) -> bool:
        """Whether this is the shipped default hand (the paper's)."""
        return self.same_as(Hand.default())

    # --- description -------------------------------------------------------------------------
    @property
    def command_max(self) -> float:
        """The fully closed command (255 for the shipped hands)."""
        return self.core.command_max

    @property
    def num_fingers(self) -> int:
        return len(self.core.finger_names)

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
        """For each finger, the indices of its joints (from the palm outward) in a joint vector."""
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
    def unobstructed_angles(self, command: float, finger: int = 0) -> np.ndarray:
        """Joint positions (rad, or m for a prismatic joint) of `finger` closing in free space at
        `command`, from the palm outward (the RobotiQ's theta1, theta2, theta3)."""
        return np.asarray(self.core.unobstructed_angles(float(command), int(finger)))

    def joint_angles(self, command=0.0, posture: float | None = None, *, scissor: float | None = None) -> np.ndarray:
        """Joint vector of the unobstructed hand at `command` (scalar, or one per finger), with the
        posture joints (the RobotiQ's scissor, the Barrett's spread) at `posture` (default the
        hand's; `scissor` is its deprecated former name)."""
        posture = renamed(posture, scissor, "posture", "scissor")
        return self.core.joint_angles(
            finger_commands(command, self.num_fingers), None if posture is None else float(posture)
        )

    def state(self, name: str) -> np.ndarray:
        """A named configuration: "open" (g = 0) or "closed" (g = command_max, unobstructed)."""
        states = {"open": 0.0, "closed": self.command_max}
        if name not in states:
            raise ValueError(f"unknown hand state {name!r}; known: {sorted(states)}")
        return self.joint_angles(states[name])

    def boxes(self, q=None, pose=None):
        """Collision shapes at joint angles `q` (default open): (poses (k,4,4), half extents (k,3)
        of each box, or of the box bounding a cylinder or sphere (`core.shape_kinds`), link index
        (k,)). Poses are in the hand frame, or in the frame of `pose` if given."""
        q = self.state("open") if q is None else np.ascontiguousarray(q, dtype=np.float64)
        poses, half, links = self.core.boxes(q)
        if pose is not None:
            if np.shape(pose) != (4, 4):
                raise ValueError(f"pose must be one (4, 4) transform, got shape {np.shape(pose)}")
            poses = as_rigid_poses(pose, "pose")[0] @ poses
        return poses, half, links

    def mesh(self, pose=None, q=None, command=None, *, g=None):
        """The hand's collision shapes as one trimesh.Trimesh (for pictures), at joint angles `q`
        or finger `command` (default open; `g` is its deprecated former name), placed at `pose`
        (default identity). Palm grey, fingers blue."""
        import trimesh  # cost: see the module's imports

        command = renamed(command, g, "command", "g")
        if q is None:
            q = self.joint_angles(0.0 if command is None else command)
        poses, half, links = self.boxes(q, pose)
        parts = []
        for T, h, link, kind, hull in zip(
            poses, half, links, self.core.shape_kinds, self.core.shape_hulls, strict=True
        ):
            b = shape_mesh(kind, h, T, hull)
            color = (70, 110, 200, 255) if link in self._phalanges else (150, 150, 150, 255)
            b.visual.face_colors = np.tile(color, (len(b.faces), 1))
            parts.append(b)
        return trimesh.util.concatenate(parts)

    @property
    def _phalanges(self) -> set[int]:
        """Link indices that a finger moves."""
        children = self.core.finger_links
        return {link for links in children for link in links}

    def __repr__(self) -> str:
        return f"Hand({self.name!r}, fingers={self.finger_names}, joints={len(self.joint_names)})"


def shape_mesh(kind: tuple[str, float, float], half, pose, hull=None):
    """A trimesh.Trimesh of one collision shape (a `core.shape_kinds` entry with the half extents
    of its box) placed at `pose`: a box, or a cylinder along the shape frame's y, or a sphere, or
    a mesh's convex piece (its `core.shape_hulls` entry; its bounding box when not given)."""
    import trimesh  # cost: see the module's imports

    name, radius, half_length = kind
    if name == "convex" and hull is not None:
        m = trimesh.Trimesh(np.asarray(hull[0], dtype=np.float64), np.asarray(hull[1]), process=False)
        m.apply_transform(pose)
        return m
    if name == "cylinder":
        turn_y = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])  # trimesh's z onto y
        return trimesh.creation.cylinder(radius, 2 * half_length, sections=24, transform=pose @ turn_y)
    if name == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=radius)
        m.apply_transform(pose)
        return m
    return trimesh.creation.box(extents=2 * np.asarray(half), transform=pose)


def core_hand(hand) -> _core.Hand:
    """The `_core.Hand` of a grasp6d.Hand (or the core hand itself): the one coercion of a hand
    argument."""
    if isinstance(hand, Hand):
        return hand.core
    if isinstance(hand, _core.Hand):
        return hand
    raise TypeError(f"hand must be a grasp6d.Hand or a grasp6d._core.Hand, got {type(hand).__name__}")
