"""Procedural objects: a deterministic, diverse family of graspable shapes (3 to 25 cm).

`make_object(seed, index)` always builds the same mesh for the same (seed, index), whatever the
process or machine: each object has its own numpy generator derived from both. Kinds: boxes,
cylinders, spheres, capsules, cones, tori, superquadrics, random convex hulls, and unions of
primitives (handles, L and T shapes, mugs), made watertight by manifold3d booleans.
"""

from __future__ import annotations

import numpy as np
import trimesh

from .._internal import seeds
from .mesh import Object

#: Every kind, in the order `make_object` cycles through them.
KINDS = ("box", "cylinder", "sphere", "capsule", "cone", "torus", "superquadric", "hull", "handle", "ell", "tee", "mug")

#: Size range (m) of an object's largest extent.
MIN_SIZE, MAX_SIZE = 0.03, 0.25


def _union(parts):
    return trimesh.boolean.union(parts, engine="manifold")


def _superquadric(rng, a, b, c, e1, e2, n=32):
    """Closed superellipsoid |x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1) = 1, via a UV sphere."""
    s = trimesh.creation.uv_sphere(radius=1.0, count=[n, n])
    v = s.vertices / np.linalg.norm(s.vertices, axis=1, keepdims=True)
    eta = np.arcsin(np.clip(v[:, 2], -1, 1))
    omega = np.arctan2(v[:, 1], v[:, 0])
    f = lambda w, e: np.sign(w) * np.abs(w) ** e  # noqa: E731
    x = a * f(np.cos(eta), e1) * f(np.cos(omega), e2)
    y = b * f(np.cos(eta), e1) * f(np.sin(omega), e2)
    z = c * f(np.sin(eta), e1)
    return trimesh.Trimesh(np.c_[x, y, z], s.faces, process=True)


def _shape(kind: str, rng: np.random.Generator) -> trimesh.Trimesh:
    u = lambda lo, hi: float(rng.uniform(lo, hi))  # noqa: E731
    if kind == "box":
        return trimesh.creation.box(extents=[u(0.03, 0.2), u(0.03, 0.15), u(0.03, 0.12)])
    if kind == "cylinder":
        return trimesh.creation.cylinder(radius=u(0.015, 0.06), height=u(0.04, 0.22), sections=40)
    if kind == "sphere":
        return trimesh.creation.icosphere(subdivisions=3, radius=u(0.02, 0.07))
    if kind == "capsule":
        return trimesh.creation.capsule(height=u(0.02, 0.15), radius=u(0.015, 0.045), count=[24, 24])
    if kind == "cone":
        return trimesh.creation.cone(radius=u(0.02, 0.07), height=u(0.04, 0.18), sections=40)
    if kind == "torus":
        r = u(0.008, 0.025)
        return trimesh.creation.torus(
            major_radius=u(r + 0.015, 0.08), minor_radius=r, major_sections=40, minor_sections=16
        )
    if kind == "superquadric":
        return _superquadric(rng, u(0.02, 0.08), u(0.02, 0.07), u(0.02, 0.09), u(0.2, 1.8), u(0.2, 1.8))
    if kind == "hull":
        pts = rng.normal(size=(int(rng.integers(8, 40)), 3)) * [u(0.02, 0.07), u(0.02, 0.06), u(0.02, 0.06)]
        return trimesh.convex.convex_hull(pts)
    if kind == "handle":  # a bar with a loop handle on it
        L = u(0.08, 0.2)
        bar = trimesh.creation.cylinder(radius=u(0.01, 0.025), height=L, sections=32)
        loop = trimesh.creation.torus(
            major_radius=u(0.025, 0.05), minor_radius=u(0.005, 0.01), major_sections=32, minor_sections=12
        )
        loop.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
        loop.apply_translation([loop.bounds[1][0] * 0.6, 0, u(-L / 4, L / 4)])
        return _union([bar, loop])
    if kind in ("ell", "tee"):
        w, t = u(0.08, 0.2), u(0.015, 0.04)
        h = u(0.06, 0.18)
        a = trimesh.creation.box(extents=[w, t, t])
        b = trimesh.creation.box(extents=[t, t, h])
        x = -w / 2 + t / 2 if kind == "ell" else 0.0
        b.apply_translation([x, 0, h / 2 - t / 2])
        return _union([a, b])
    if kind == "mug":
        r, h = u(0.025, 0.05), u(0.06, 0.13)
        wall = u(0.004, 0.008)
        body = trimesh.creation.cylinder(radius=r, height=h, sections=40)
        hole = trimesh.creation.cylinder(radius=r - wall, height=h, sections=40)
        hole.apply_translation([0, 0, wall])
        cup = trimesh.boolean.difference([body, hole], engine="manifold")
        handle = trimesh.creation.torus(
            major_radius=h * 0.3, minor_radius=u(0.005, 0.009), major_sections=32, minor_sections=12
        )
        handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
        handle.apply_translation([r + h * 0.15, 0, 0])
        return _union([cup, handle])
    raise ValueError(f"unknown procedural kind {kind!r}; known: {KINDS}")


def make_mesh(seed: int, index: int, kind: str | None = None) -> tuple[str, trimesh.Trimesh]:
    """The (kind, mesh) of procedural object `index` under `seed`: watertight, in metres, its
    largest extent within [MIN_SIZE, MAX_SIZE], in a random orientation."""
    rng = seeds.rng(seed, "procedural", index)
    kind = kind or KINDS[index % len(KINDS)]
    mesh = _shape(kind, rng)
    ext = float(mesh.extents.max())
    if not MIN_SIZE <= ext <= MAX_SIZE:
        mesh.apply_scale(float(np.clip(ext, MIN_SIZE, MAX_SIZE)) / ext)
    R = trimesh.transformations.random_rotation_matrix(rng.random(3))
    mesh.apply_transform(R)
    mesh.apply_translation(-mesh.center_mass)
    return kind, mesh


def make_object(seed: int, index: int, kind: str | None = None) -> Object:
    """Procedural object `index` under `seed`, as a grasp6d.Object named `<kind>-<index>`."""
    kind, mesh = make_mesh(seed, index, kind)
    return Object.from_trimesh(mesh, name=f"{kind}-{index:05d}")
