"""`Object`: a mesh validated and centred at its centre of mass, with its Rust shape built once.

The object frame has its origin at the centre of mass (uniform density) and the input's axes. Bad
meshes raise ValueError naming the problem; a mesh that is not watertight is accepted with a
warning (it has no inside, so containment is not detected).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import _core
from .._internal.checks import is_number

# trimesh is imported by the methods that read or build meshes: it takes about two seconds to
# import, and `import grasp6d` (arrays in, arrays out) never needs it.
if TYPE_CHECKING:
    import trimesh

#: Mesh files read (glTF scenes are flattened with their node transforms; glTF is in metres).
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")


class Object:
    """A graspable object. Share one instance: every query reuses its shapes."""

    def __init__(self, shape: _core.ObjectShape, name: str = "object", source: str | None = None, scale: float = 1.0):
        if not isinstance(shape, _core.ObjectShape):
            raise TypeError(
                f"Object wraps a _core.ObjectShape, got {type(shape).__name__}: use Object.load(path), "
                "Object.from_arrays(vertices, faces) or Object.from_trimesh(mesh)"
            )
        self.shape = shape
        self.name = name
        self.source = source
        self.scale = scale
        self._mesh: trimesh.Trimesh | None = None

    @classmethod
    def from_arrays(
        cls, vertices, faces, name: str = "object", scale: float = 1.0, source: str | None = None
    ) -> Object:
        """From vertices (n,3) in metres (before `scale`) and triangles (m,3)."""
        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces)
        if f.size and f.dtype.kind not in "iu":
            raise ValueError(f"faces must be integer indices, got dtype {f.dtype}")
        if not (is_number(scale) and np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be a positive number, got {scale!r}")
        v = np.ascontiguousarray(v.reshape(-1, 3) if v.size == 0 else v) * scale
        f = np.ascontiguousarray(f.reshape(-1, 3) if f.size == 0 else f, dtype=np.int64)
        shape = _core.ObjectShape(v, f)
        obj = cls(shape, name=name, source=source, scale=scale)
        if shape.dropped_faces:
            warnings.warn(f"{name}: dropped {shape.dropped_faces} degenerate (zero-area) faces", stacklevel=3)
        if not shape.watertight:
            warnings.warn(f"{name}: mesh is not watertight; containment tests treat it as a surface", stacklevel=3)
        elif not shape.solid:
            warnings.warn(
                f"{name}: mesh encloses no volume (flat); containment tests treat it as a surface", stacklevel=3
            )
        return obj

    @classmethod
    def from_trimesh(cls, mesh, name: str | None = None, scale: float = 1.0) -> Object:
        """From a trimesh.Trimesh (its vertices in metres before `scale`)."""
        import trimesh  # cost: see the module's imports

        if isinstance(mesh, trimesh.Scene):
            geoms = [g for g in mesh.geometry.values() if isinstance(g, trimesh.Trimesh)]
            if not geoms:
                raise ValueError(f"{name or 'scene'}: contains no triangle mesh")
            mesh = trimesh.util.concatenate(geoms)
        if not isinstance(mesh, trimesh.Trimesh):
            raise ValueError(f"expected a trimesh.Trimesh, got {type(mesh).__name__}")
        return cls.from_arrays(mesh.vertices, mesh.faces, name=name or "object", scale=scale)

    @classmethod
    def load(cls, path: str | Path, scale: float = 1.0, name: str | None = None) -> Object:
        """Reads a mesh file (`MESH_SUFFIXES`; polygons are triangulated, scenes flattened) and scales it
        (the paper scales the Princeton Shape Benchmark by 0.3)."""
        import trimesh  # cost: see the module's imports

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"mesh file not found: {path}")
        if path.suffix.lower() not in MESH_SUFFIXES:
            raise ValueError(f"{path}: unsupported mesh format {path.suffix!r}; use one of {MESH_SUFFIXES}")
        if path.stat().st_size == 0:
            raise ValueError(f"{path}: file is empty")
        try:
            mesh = trimesh.load(path, force="mesh", process=False)
        except Exception as e:  # trimesh raises many types on malformed files
            raise ValueError(f"{path}: cannot read mesh: {e}") from e
        obj = cls.from_trimesh(mesh, name=name or path.stem, scale=scale)
        obj.source = str(path)
        return obj

    # --- properties ----------------------------------------------------------------------------
    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) vertices in the object frame (centre of mass at the origin)."""
        return self.shape.vertices

    @property
    def faces(self) -> np.ndarray:
        return self.shape.faces

    @property
    def mesh(self):
        """The object as a trimesh.Trimesh in the object frame (built once, for pictures)."""
        if self._mesh is None:
            import trimesh  # cost: see the module's imports

            self._mesh = trimesh.Trimesh(self.vertices, self.faces, process=False)
        return self._mesh

    @property
    def radius(self) -> float:
        """Largest distance (m) of a vertex from the centre of mass."""
        return self.shape.radius

    @property
    def volume(self) -> float:
        """Enclosed volume (m^3); 0 for a mesh that is not watertight."""
        return self.shape.volume

    @property
    def watertight(self) -> bool:
        return self.shape.watertight

    @property
    def solid(self) -> bool:
        """Watertight and enclosing a volume: inside tests are meaningful."""
        return self.shape.solid

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds in the object frame."""
        return np.asarray(self.shape.bounds, dtype=np.float64)

    @property
    def input_center(self) -> np.ndarray:
        """Where the centre of mass was in the input's (scaled) coordinates."""
        return np.asarray(self.shape.input_center)

    def origin_in(self, other: Object) -> np.ndarray:
        """(3,) where this object's origin lies in `other`'s object frame, both built from the same
        input coordinates: a pose's translation in this frame plus it is the same pose in `other`'s."""
        return self.input_center - other.input_center

    def __repr__(self) -> str:
        ext = self.bounds[1] - self.bounds[0]
        return f"Object({self.name!r}, {len(self.faces)} faces, extent {np.round(ext, 3).tolist()} m)"


def core_object(obj) -> _core.ObjectShape:
    """The `_core.ObjectShape` of a grasp6d.Object (or the shape itself): the one coercion of an
    object argument."""
    if isinstance(obj, Object):
        return obj.shape
    if isinstance(obj, _core.ObjectShape):
        return obj
    raise TypeError(f"obj must be a grasp6d.Object or a grasp6d._core.ObjectShape, got {type(obj).__name__}")
