"""`grasp6d bench train`: training throughput of the mix-in CNN (samples per second) on the CPU and,
where present, the GPU, side by side with a plain PyTorch loop of the same network (nn.Sequential,
NCHW, Adam, cross-entropy) on the same batches, grasp6d's loop on batches of 16 grasps per image
(`grasp6d train --grasps-per-image 16`: the conv stage runs once per image), and the rate of the
training data loader.

The two loops alternate step by step on identical batches, so a change in machine load hits both
alike. grasp6d's loop is the one `grasp6d train` runs (`grasp6d.training.train_step`: the model's
input normalisation, channels-last convolutions, AdamW).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from grasp6d._internal.io import write_json
from grasp6d.dataset import DatasetFolder, make_splits, write_synthetic_dataset
from grasp6d.geometry.depth import Camera
from grasp6d.model import MixinCNN
from grasp6d.training import EpochSampler, PairDataset, make_optimizer, train_step
from grasp6d.training.samples import worker_init


def plain_network(pose_dim: int = 6) -> tuple[nn.Module, nn.Module]:
    """The paper's network written out in plain PyTorch (conv stage, FC stage), no normalisation."""
    conv = nn.Sequential(
        nn.Conv2d(1, 50, 5),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.Conv2d(50, 50, 5),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.Conv2d(50, 50, 4),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.Conv2d(50, 50, 2),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.Flatten(),
    )
    fc = nn.Sequential(nn.Linear(1800 + pose_dim, 1000), nn.ReLU(), nn.Linear(1000, 100), nn.ReLU(), nn.Linear(100, 2))
    return conv, fc


def make_batches(
    n: int, batch: int, seed: int = 0, camera=None
) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """n synthetic batches shaped like training batches: depth in the camera's range, poses near the
    object, balanced labels (the throughput does not depend on the values)."""
    cam = camera or Camera()
    g = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(n):
        depth = cam.distance - 0.1 + 0.2 * torch.rand(batch, 1, cam.height, cam.width, generator=g)
        depth[:, :, :16] = cam.far
        pose = torch.rand(batch, 6, generator=g)
        pose[:, :3] = 0.3 * (pose[:, :3] - 0.5) + torch.tensor([0.0, 0.0, cam.distance])
        pose[:, 3:] *= 2 * np.pi
        out.append((depth, pose, torch.randint(0, 2, (batch,), generator=g)))
    return out


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def compare(batch: int, device: torch.device, steps: int = 3, warmup: int = 1, seed: int = 0, group: int = 16) -> dict:
    """Samples/s of grasp6d's training step and of the plain loop, alternating on the same batches,
    and of grasp6d's step on batches of `group` grasps per image (`--grasps-per-image`: batch / group
    images through the conv stage)."""
    torch.manual_seed(seed)
    model = MixinCNN().use_channels_last().to(device).train()
    opt = make_optimizer(model)
    conv, fc = plain_network()
    conv, fc = conv.to(device), fc.to(device)
    popt = torch.optim.Adam(list(conv.parameters()) + list(fc.parameters()), lr=1e-3)

    def plain_step(depth, pose, label):
        loss = nn.functional.cross_entropy(fc(torch.cat([conv(depth), pose], 1)), label)
        popt.zero_grad()
        loss.backward()
        popt.step()
        return float(loss.detach())

    batches = [tuple(t.to(device) for t in b) for b in make_batches(steps + warmup, batch, seed)]
    times: dict[str, list[float]] = {"grasp6d": [], "plain": [], "grasp6d_grouped": []}
    image = torch.arange(batch, device=device) // group
    for k, (d, p, y) in enumerate(batches):
        for name in ("grasp6d", "plain", "grasp6d_grouped") if k % 2 == 0 else ("grasp6d_grouped", "plain", "grasp6d"):
            _sync(device)
            t0 = time.perf_counter()
            if name == "grasp6d":
                train_step(model, opt, d, p, y)
            elif name == "grasp6d_grouped":
                train_step(model, opt, d[: (batch + group - 1) // group], p, y, image=image)
            else:
                plain_step(d, p, y)
            _sync(device)
            if k >= warmup:
                times[name].append(time.perf_counter() - t0)
    res: dict[str, Any] = {"batch": batch, "device": str(device), "steps": steps}
    for name, ts in times.items():
        res[name] = {"samples_per_second": batch * len(ts) / sum(ts), "median_step_seconds": statistics.median(ts)}
    res["speedup"] = res["grasp6d"]["samples_per_second"] / res["plain"]["samples_per_second"]
    res["group"] = group
    return res


def loader_rate(root: Path, workers: int, batch: int = 64, seconds: float = 5.0) -> dict:
    """Samples/s of the training DataLoader (PairDataset + grasp6d's epoch sampler)."""
    data = DatasetFolder(root)
    ds = PairDataset(data, make_splits(data, min_robust=1), "train")
    if len(ds) == 0:
        return {"workers": workers, "samples_per_second": 0.0, "note": "no training samples"}
    sampler = EpochSampler(ds, seed=0, epoch=0, length=10**6)
    dl = torch.utils.data.DataLoader(
        ds,
        batch_size=batch,
        sampler=sampler,
        num_workers=workers,
        worker_init_fn=worker_init if workers else None,
        generator=torch.Generator(),
    )
    n, t0 = 0, None
    for k, (_d, _p, y) in enumerate(dl):
        if k == 2:  # skip the start-up (worker processes, file opening)
            t0, n = time.perf_counter(), 0
        n += len(y)
        if t0 is not None and time.perf_counter() - t0 > seconds:
            break
    dt = time.perf_counter() - (t0 or time.perf_counter())
    return {"workers": workers, "batch": batch, "samples_per_second": n / dt if dt > 0 else 0.0}


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="grasp6d bench train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--batches", type=_ints, default=[64, 128, 256], help="batch sizes (default 64,128,256)")
    ap.add_argument("--steps", type=int, default=3, help="timed steps per batch size and loop on the CPU (GPU: 10x)")
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--threads", type=_ints, help="torch thread counts to measure on the CPU (default: all cores)")
    ap.add_argument(
        "--device", choices=("auto", "cpu", "cuda"), default="auto", help="auto: the CPU, and the GPU when present"
    )
    ap.add_argument("--data", type=Path, help="dataset for the loader rate (default: a small synthetic one, 128x128)")
    ap.add_argument("--loader-workers", type=_ints, default=[0, 1, 2])
    ap.add_argument("--loader-seconds", type=float, default=5.0)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if min(a.batches) < 1 or a.steps < 1:
        print("grasp6d bench train: batches and steps must be positive", file=sys.stderr)
        return 2
    if a.device == "cuda" and not torch.cuda.is_available():
        print("grasp6d bench train: --device cuda, but torch sees no CUDA GPU", file=sys.stderr)
        return 2
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    res: dict[str, Any] = {"cores": cores, "torch": torch.__version__, "training": [], "loader": []}
    devices = [] if a.device == "cuda" else [("cpu", t) for t in (a.threads or [cores])]
    if a.device in ("auto", "cuda") and torch.cuda.is_available():
        devices.append(("cuda", None))
        res["gpu"] = torch.cuda.get_device_name(0)
    default_threads = torch.get_num_threads()
    print(
        f"training samples/s, grasp6d's loop vs a plain PyTorch loop of the same network on the same batches ({cores} cores)"
    )
    print(f"{'device':<14}{'batch':>6}{'grasp6d':>10}{'plain':>10}{'ratio':>7}{'16 grasps/image':>17}")
    for dev, threads in devices:
        if threads:
            torch.set_num_threads(threads)
        for b in a.batches:
            steps = a.steps * (10 if dev == "cuda" else 1)
            r = compare(b, torch.device(dev), steps, a.warmup)
            r["threads"] = threads
            res["training"].append(r)
            label = f"cpu x{threads}" if dev == "cpu" else "cuda"
            print(
                f"{label:<14}{b:>6}{r['grasp6d']['samples_per_second']:>10.1f}{r['plain']['samples_per_second']:>10.1f}{r['speedup']:>7.2f}"
                f"{r['grasp6d_grouped']['samples_per_second']:>17.1f}",
                flush=True,
            )
    torch.set_num_threads(default_threads)
    with tempfile.TemporaryDirectory() as tmp:
        root = a.data
        if root is None:
            root = write_synthetic_dataset(
                Path(tmp) / "syn", objects=4, grasps_per_object=200, images_per_object=16, seed=0
            )
        print(f"data loader ({'synthetic 128x128' if a.data is None else root}), samples/s:")
        for w in a.loader_workers:
            r = loader_rate(root, w, seconds=a.loader_seconds)
            res["loader"].append(r)
            print(f"  workers {w}: {r['samples_per_second']:.0f}", flush=True)
    if a.json:
        write_json(a.json, res, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
