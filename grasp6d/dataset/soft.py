"""Soft labels: each robust or failed grasp of a dataset simulated again, each time moved and
turned a little and shaken with shakes of its own (`grasp6d.simulation.Repeats`, as the label
ceiling does); its soft label is the robust fraction of the repeats. A training target that
knows which grasps are marginal (`grasp6d train --target soft`).

Stored beside the shards, never inside them: ``DIR/soft/<shard>.npy`` (float32 per grasp, NaN for
loose and invalid grasps, which training never uses), each written whole or not at all, and
``DIR/soft/config.json`` (the settings and the dataset's hash). Resumable: objects already done
are skipped; a run with other settings is refused.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .._internal import seeds
from .._internal.io import write_atomic
from ..labels import FAILED, LABEL_NAMES, ROBUST
from ..simulation import Repeats, repeated_labels
from .reader import DatasetFolder

SOFT_DIR = "soft"
SOFT_REPEATS = Repeats(count=4)  #: the default: each grasp simulated again 4 times
CONFIG = "config.json"


def soft_settings(data: DatasetFolder, repeats: Repeats, seed: int) -> dict:
    """The record that names a set of soft labels (checked on resume and on training)."""
    return {"data_hash": data.manifest["config_hash"], "seed": int(seed)} | repeats.validate().record()


def soft_label_file(data: DatasetFolder, i: int) -> Path:
    """The file of object i's soft labels, beside the shards."""
    return data.root / SOFT_DIR / (data.key(i) + ".npy")


def make_soft_labels(
    data: DatasetFolder, repeats: Repeats = SOFT_REPEATS, seed: int = 0, progress: bool = True
) -> dict:
    """Writes the soft labels of every object of `data` not yet done (see the module); returns
    {"settings", "objects", "done_now", "grasps_now"}."""
    settings = soft_settings(data, repeats, seed)
    folder = data.root / SOFT_DIR
    folder.mkdir(exist_ok=True)
    cfg = folder / CONFIG
    if cfg.is_file():
        old = json.loads(cfg.read_text())
        if not data.is_named(old.get("data_hash")) or {**old, "data_hash": settings["data_hash"]} != settings:
            raise ValueError(f"{folder} holds soft labels of other settings {old}; remove it or rerun with those")
    else:
        write_atomic(cfg, json.dumps(settings, indent=1))
    hand = data.hand()
    robust, failed = data.label_code(LABEL_NAMES[ROBUST]), data.label_code(LABEL_NAMES[FAILED])
    shake_seeds = [seeds.item_seed(seed, "soft-shakes", r) for r in range(repeats.count)]
    todo = [i for i in range(len(data)) if not soft_label_file(data, i).is_file()]
    grasps = 0
    for i in tqdm(todo, desc="soft labels", unit="obj", disable=not progress):
        labels = data.labels(i)
        ks = np.flatnonzero((labels == robust) | (labels == failed))
        soft = np.full(len(labels), np.nan, np.float32)
        if len(ks):
            rng = seeds.rng(seed, "soft-moves", i)
            again = repeated_labels(hand, data.mesh(i), data.poses(i)[ks], rng, shake_seeds, repeats)
            soft[ks] = (again == ROBUST).mean(axis=1)
        buf = io.BytesIO()
        np.save(buf, soft)
        write_atomic(soft_label_file(data, i), buf.getvalue())
        grasps += len(ks)
    return {"settings": settings, "objects": len(data), "done_now": len(todo), "grasps_now": grasps}


def load_soft_labels(data: DatasetFolder, i: int) -> np.ndarray:
    """Object i's soft labels (float32 per grasp, NaN where none), with a clear error if missing."""
    path = soft_label_file(data, i)
    if not path.is_file():
        raise FileNotFoundError(
            f"{data.root} has no soft labels for object {i}; make them with `grasp6d dataset relabel`"
        )
    return np.load(path)


def soft_label_settings(data: DatasetFolder) -> dict | None:
    """The settings of the dataset's soft labels, checked against the data (None if there are none)."""
    path = data.root / SOFT_DIR / CONFIG
    if not path.is_file():
        return None
    settings = json.loads(path.read_text())
    if not data.is_named(settings.get("data_hash")):
        raise ValueError(f"{path} belongs to other data ({settings.get('data_hash')})")
    return settings
