"""`grasp6d bench datagen`: end-to-end dataset generation rates on this machine (labelled grasps
per second, images per second, the label distribution, the yield of robust grasps per simulated
grasp) and the random-read rate of the torch Dataset (target: >= 10,000 samples/s)."""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader, RandomSampler

from grasp6d._internal.io import write_json
from grasp6d.dataset import DatasetFolder, GenerateConfig, generate, make_splits
from grasp6d.evaluation.paper import LABEL_FRACTIONS
from grasp6d.training.samples import PairDataset


def read_rate(root: Path, seconds: float = 5.0, workers: int = 0, batch: int = 256) -> dict:
    """Random samples per second through a DataLoader over the training part."""
    data = DatasetFolder(root)
    ds = PairDataset(data, make_splits(data, min_robust=0), "train")
    if len(ds) == 0:
        return {"samples_per_second": 0.0, "note": "no training samples (no robust grasps?)"}
    sampler = RandomSampler(ds, replacement=True, num_samples=10**9, generator=torch.Generator().manual_seed(0))
    dl = DataLoader(ds, batch_size=batch, sampler=sampler, num_workers=workers, persistent_workers=workers > 0)
    n, t0 = 0, None
    for k, (_d, _p, y) in enumerate(dl):
        if k == 2:  # warm-up batches open files and fill the small caches
            t0, n = time.perf_counter(), 0
        n += len(y)
        if t0 is not None and time.perf_counter() - t0 > seconds:
            break
    assert t0 is not None, "the loader ended within the warm-up"
    dt = time.perf_counter() - t0
    return {"samples_per_second": n / dt, "workers": workers, "batch": batch}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d bench datagen", description=__doc__)
    ap.add_argument("--objects", default="procedural:6", help="object source (default %(default)s)")
    ap.add_argument("--grasps-per-object", type=int, default=400)
    ap.add_argument("--images-per-object", type=int, default=50)
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--read-seconds", type=float, default=5.0)
    ap.add_argument("--out", type=Path, help="keep the dataset here (default: a temporary folder)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = a.out or Path(tmp) / "ds"
        cfg = GenerateConfig(
            objects=a.objects, grasps_per_object=a.grasps_per_object, images_per_object=a.images_per_object
        )
        t0 = time.perf_counter()
        m = generate(cfg, out, workers=a.workers, progress=False)
        wall = time.perf_counter() - t0
        secs = {k: sum(o["seconds"][k] for o in m["objects"]) for k in ("load", "sample", "simulate", "render")}
        total = max(sum(m["labels"].values()), 1)
        res = {
            "objects": len(m["objects"]),
            "workers": a.workers,
            "wall_seconds": wall,
            "grasps_per_second": m["grasps"] / wall,
            "images_per_second_of_render_time": m["images"] / max(secs["render"], 1e-9),
            "worker_seconds": secs,
            "labels": m["labels"],
            "fractions": {k: v / total for k, v in m["labels"].items()},
            "robust_yield": m["labels"].get("robust", 0) / total,
            "read": {w: read_rate(out, a.read_seconds, workers=w) for w in sorted({0, a.workers})},
        }
    print(
        f"generation: {res['objects']} objects, {total} grasps, {m['images']} images in {wall:.1f} s with {a.workers} workers"
    )
    print(
        f"  {res['grasps_per_second']:.1f} labelled grasps/s end to end; worker time: "
        + ", ".join(f"{k} {v:.1f} s" for k, v in secs.items())
    )
    print(f"  {res['images_per_second_of_render_time']:.0f} images per second of rendering time")
    print(
        "  labels:  "
        + "  ".join(
            f"{k} {100 * res['fractions'].get(k, 0):.1f} % (paper {100 * v:.1f} %)" for k, v in LABEL_FRACTIONS.items()
        )
    )
    print(f"  yield: {100 * res['robust_yield']:.2f} % robust per simulated grasp")
    for w, r in res["read"].items():
        print(f"dataset reads: {r['samples_per_second']:.0f} random samples/s ({w} loader workers; target >= 10000)")
    if a.json:
        write_json(a.json, res, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
