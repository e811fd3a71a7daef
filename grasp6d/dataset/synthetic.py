"""A small synthetic dataset in the format of `grasp6d generate` (`schema`), labelled by a
geometric rule instead of simulation: data for tests and benchmarks in seconds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from .._internal import seeds
from ..geometry.depth import Camera, random_rotations, render_depth
from ..labels import FAILED, LABEL_NAMES, LOOSE, ROBUST
from ..objects.mesh import Object
from .schema import SHARDS, config_hash, read_shard_summary, shard_attrs, shard_name, write_manifest, write_shard


def _box_unit(rng: np.random.Generator, unit: int, grasps: int, images: int, camera: Camera):
    """One box, its grasps with their rule labels, and its images."""
    half = np.sort(rng.uniform([0.06, 0.02, 0.015], [0.1, 0.045, 0.03]))[::-1]
    obj = Object.from_trimesh(trimesh.creation.box(2 * half), name=f"box{unit}")
    poses = np.zeros((grasps, 4, 4))
    poses[:, 3, 3] = 1
    poses[:, :3, :3] = random_rotations(grasps, seed=int(rng.integers(2**62)))
    d = rng.normal(size=(grasps, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    poses[:, :3, 3] = d * 0.12 * rng.random((grasps, 1)) ** (1 / 3)
    near = np.linalg.norm(poses[:, :3, 3], axis=1) < half[0]
    cosang = np.abs(poses[:, 0, 2])  # approach axis (hand z) . box long axis (object x)
    label = np.full(grasps, FAILED, np.int8)
    label[near & (cosang < 0.7)] = ROBUST
    label[near & (cosang >= 0.7) & (cosang < 0.8)] = LOOSE
    rotations = random_rotations(images, seed=int(rng.integers(2**62)))
    depth = render_depth(obj, rotations, camera=camera, threads=1)
    return obj, poses, label, rotations, depth


def write_synthetic_dataset(
    out: str | Path,
    objects: int = 10,
    grasps_per_object: int = 120,
    images_per_object: int = 12,
    camera=None,
    seed: int = 0,
) -> Path:
    """Writes a dataset folder (manifest and one shard per object) whose labels follow a
    geometric rule instead of simulation.

    Objects: boxes with random half-extents (a >= b >= c). Grasps: random positions within 0.12 m
    of the centre of mass, random orientations. A grasp is robust when its palm lies within a of
    the centre and its approach axis is not within 45 degrees of the box's long axis
    (|cos| < 0.7), loose when near with 0.7 <= |cos| < 0.8, failed otherwise. Both the pose (its
    distance from the centre, which sits at a fixed place in the camera frame) and the image (the
    box's size and long axis) carry the label, so a classifier beats chance only by learning."""
    out = Path(out)
    (out / SHARDS).mkdir(parents=True, exist_ok=True)
    cam = camera if isinstance(camera, Camera) else Camera(**(camera or {}))
    config = {
        "objects": f"synthetic-boxes:{objects}",
        "grasps_per_object": grasps_per_object,
        "images_per_object": images_per_object,
        "seed": seed,
        "camera": cam.to_dict(),
        "labels": "geometric rule (grasp6d.dataset.synthetic)",
    }
    chash = config_hash(config)
    summaries = []
    for u in range(objects):
        rng = seeds.rng(seed, "synthetic", u)
        obj, poses, label, rotations, depth = _box_unit(rng, u, grasps_per_object, images_per_object, cam)
        path = out / SHARDS / shard_name(u, obj.name)
        attrs = shard_attrs(chash, u, {"name": obj.name, "kind": "synthetic"}, LABEL_NAMES, cam.to_dict(), {})
        write_shard(path, attrs, obj, poses, {"label": label}, rotations, depth)
        summary = read_shard_summary(path, chash)
        assert summary is not None, f"shard {path} did not read back"
        summaries.append(summary)
    write_manifest(
        out, config, objects, summaries, [], [{"source": "synthetic", "objects": objects, "kinds": ["synthetic"]}]
    )
    return out
