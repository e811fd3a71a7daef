"""Objects: meshes validated and centred at their centre of mass (`mesh`), a deterministic family
of procedural shapes (`procedural`), and the sources a dataset draws them from (`sources`)."""

from .mesh import MESH_SUFFIXES, Object, core_object
from .sources import ObjectRef, discover, fixture_object, fixture_object_paths

__all__ = ["MESH_SUFFIXES", "Object", "ObjectRef", "core_object", "discover", "fixture_object", "fixture_object_paths"]
