"""The dataset format, defined once: the writer (`generate`), the synthetic test data
(`synthetic`) and the reader (`reader`) all go through these functions.

A dataset folder holds ``manifest.json`` and ``shards/<unit>-<name>.h5``, one shard per object:
  attrs: complete, format, config_hash, unit, code_version, the object reference (name, kind,
    location, scale, category), label_names, camera, seconds, and what the writer adds
  object/vertices (V,3) f8, object/faces (F,3) i8 -- the object frame (centre of mass at 0)
  grasps/poses (N,4,4) f8 -- hand frame in the object frame
  grasps/<name> (N, ...) -- per-grasp arrays: the label first, then the rest (sampling line,
    every simulation output)
  images/rotations (K,3,3) f8 -- object orientation of each image; images/depth (K,H,W) f4
A shard is written as ``<shard>.partial``, flushed to disk and renamed: one that exists is whole.
The manifest is rebuilt from the shards, which are the source of truth.

A dataset is named by `config_hash`, a digest of its configuration with each folder of its
object source by its name only: the same command makes the same dataset, with the same name, on
any machine and wherever the sources lie. The manifest's ``former_hashes`` lists names the same
data had under an earlier definition (`path_config_hash`), so that what was made with them (a
model's provenance, a run's checkpoint, soft labels) still knows it.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from .._internal.io import fsync_dir, write_atomic
from ..objects.sources import portable_source

FORMAT = 1
MANIFEST = "manifest.json"
SHARDS = "shards"
#: Per-grasp simulation outputs that are not deterministic (timings): kept out of the shards,
#: which must be identical from run to run.
NONDETERMINISTIC = ("cpu_seconds",)


def digest(record) -> str:
    """16 hex digits of the SHA-256 of a JSON-able record (keys sorted)."""
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:16]


#: Simulation parameters renamed since the format was defined, by their names then: a dataset's
#: name is a digest of its content, so renaming a parameter must not rename the datasets.
HASHED_SIMULATION_NAMES = {"posture": "scissor"}


def config_hash(config: dict) -> str:
    """The name of a dataset's content: a digest of its full configuration, the object source
    with its folders by name (`portable_source`), never by path, and each simulation parameter by
    its name when the format was made (`HASHED_SIMULATION_NAMES`)."""
    if "objects" in config:
        config = {**config, "objects": portable_source(config["objects"])}
    return path_config_hash(config)


def path_config_hash(config: dict) -> str:
    """The name grasp6d 0.1.0 gave a dataset: the digest with the source's paths as given (the
    same as `config_hash` for procedural and fixture sources). `generate` renames such a dataset
    when it resumes it."""
    if isinstance(config.get("simulation"), dict):
        sim = {HASHED_SIMULATION_NAMES.get(k, k): v for k, v in config["simulation"].items()}
        config = {**config, "simulation": sim}
    return digest(config)


def shard_name(unit: int, name: str) -> str:
    """The shard file of a work unit: its index and the object's name made safe for a file name."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:60]
    return f"{unit:06d}-{safe}.h5"


def write_shard(
    path: Path,
    attrs: dict,
    obj,
    poses: np.ndarray,
    grasps: dict[str, np.ndarray],
    rotations: np.ndarray,
    depth: np.ndarray,
    compression: str | None = None,
) -> None:
    """Writes one shard atomically: `attrs` after the format's own, the object `obj` (a
    grasp6d.Object), the grasp poses and per-grasp arrays, the image orientations and images
    (`compression` for the poses and the images)."""
    partial = path.with_name(path.name + ".partial")
    comp = {"compression": compression} if compression else {}
    with h5py.File(partial, "w", track_order=True) as f:
        f.attrs["format"] = FORMAT
        for k, v in attrs.items():
            f.attrs[k] = v
        f.create_dataset("object/vertices", data=obj.vertices, track_times=False)
        f.create_dataset("object/faces", data=obj.faces, track_times=False)
        f["object"].attrs["input_center"] = obj.input_center
        f["object"].attrs["volume"] = obj.volume
        f.create_dataset("grasps/poses", data=poses, track_times=False, **comp)
        for k, v in grasps.items():
            f.create_dataset(f"grasps/{k}", data=v, track_times=False)
        f.create_dataset("images/rotations", data=rotations, track_times=False)
        chunks = (1, *depth.shape[1:]) if len(depth) else None
        f.create_dataset("images/depth", data=depth, chunks=chunks, track_times=False, **comp)
        f.attrs["complete"] = 1
        f.flush()
    with open(partial, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(partial, path)
    fsync_dir(path.parent)


def shard_attrs(config_hash: str, unit: int, object_ref: dict, label_names, camera: dict, seconds: dict) -> dict:
    """The attributes every shard has after its format (`object_ref`: name, kind and, for a real
    object, location, scale and category)."""
    return {
        "config_hash": config_hash,
        "unit": unit,
        "code_version": __version__,
        **object_ref,
        "label_names": json.dumps(list(label_names)),
        "camera": json.dumps(camera),
        "seconds": json.dumps({k: round(v, 4) for k, v in seconds.items()}),
    }


def read_shard_summary(path: Path, config_hash: str) -> dict | None:
    """The summary of a whole shard made with `config_hash`, or None if it is partial, corrupt or
    from another configuration."""
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("complete") != 1 or f.attrs.get("config_hash") != config_hash:
                return None
            n = f["grasps/poses"].shape[0]
            k = f["images/depth"].shape[0]
            labels = f["grasps/label"][()] if "grasps/label" in f else np.zeros(0, np.int8)
            names = json.loads(f.attrs["label_names"]) if "label_names" in f.attrs else []
            if len(labels) != n or f["images/rotations"].shape[0] != k:
                return None
            counts = {nm: int((labels == i).sum()) for i, nm in enumerate(names)}
            return {
                "unit": int(f.attrs["unit"]),
                "name": str(f.attrs["name"]),
                "shard": f"{SHARDS}/{path.name}",
                "grasps": int(n),
                "images": int(k),
                "labels": counts,
                "seconds": json.loads(f.attrs["seconds"]),
            }
    except (OSError, KeyError, ValueError):
        return None


def write_manifest(
    out: Path,
    config: dict,
    units: int,
    objects: list[dict],
    skipped: list[dict],
    sources: list[dict],
    former_hashes: list[str] | None = None,
) -> dict:
    """Writes the manifest of the shards summarised in `objects` (and the skip records) atomically;
    `sources` is the mix of object sources (`source`, `objects`, `kinds` of each), `former_hashes`
    the data's earlier names (see the module)."""
    totals: dict[str, int] = {}
    for s in objects:
        for k, v in s["labels"].items():
            totals[k] = totals.get(k, 0) + v
    manifest = {
        "format": FORMAT,
        "code_version": __version__,
        "config": config,
        "config_hash": config_hash(config),
        **({"former_hashes": list(former_hashes)} if former_hashes else {}),
        "units": units,
        "sources": sources,
        "done": len(objects) + len(skipped),
        "objects": objects,
        "skipped": skipped,
        "labels": totals,
        "grasps": sum(o["grasps"] for o in objects),
        "images": sum(o["images"] for o in objects),
    }
    write_atomic(out / MANIFEST, json.dumps(manifest, indent=1))
    return manifest
