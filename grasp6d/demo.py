"""`grasp6d demo`: the project's main job on a fresh machine.

For now (planning lands with the learned model): load fixture objects, sample qualified grasps,
simulate them when the simulator is built, and write pictures of the hand at a few of them beside
the object's top-down depth image.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from .data import fixture_object_paths
from .hand import Hand
from .objects import Object
from .sampling import sample_qualified_with_stats
from .viz import grasps_figure


def pick_diverse(poses: np.ndarray, k: int) -> np.ndarray:
    """Indices of k poses spread apart (farthest-point order on approach directions)."""
    if len(poses) <= k:
        return np.arange(len(poses))
    z = poses[:, :3, 2]
    chosen = [0]
    d = np.full(len(poses), np.inf)
    for _ in range(k - 1):
        d = np.minimum(d, np.linalg.norm(z - z[chosen[-1]], axis=1))
        chosen.append(int(np.argmax(d)))
    return np.array(chosen)


def run(out: Path, objects: list[Path], grasps: int = 200, pictures: int = 5, seed: int = 0) -> list[dict]:
    """Runs the demo on `objects`, writing `<out>/<object>.png`; returns one summary per object."""
    hand = Hand.default()
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for path in objects:
        obj = Object.load(path)
        t0 = time.perf_counter()
        poses, stats = sample_qualified_with_stats(hand, obj, grasps, seed=seed)
        t_sample = time.perf_counter() - t0
        depth, background = None, None
        try:
            from .images import Camera, render_depth

            cam = Camera()
            depth = render_depth(obj, np.eye(3)[None], camera=cam)[0]
            background = cam.far
        except ImportError:
            pass
        idx = pick_diverse(poses, pictures)
        titles = [f"qualified grasp {i}" for i in idx]
        png = grasps_figure(hand, obj, poses[idx], out / f"{obj.name}.png", depth=depth, background=background, titles=titles)
        rows.append(
            {
                "object": obj.name,
                "faces": int(len(obj.faces)),
                "qualified": int(len(poses)),
                "lines": int(stats.lines),
                "qualified_per_line": round(stats.qualified_per_line, 2),
                "sample_seconds": round(t_sample, 4),
                "picture": str(png),
            }
        )
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d demo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("grasp6d-demo"), help="folder for the pictures (default: %(default)s)")
    ap.add_argument("--objects", type=Path, nargs="*", help="mesh files (default: the fixture objects)")
    ap.add_argument("--grasps", type=int, default=200, help="qualified grasps sampled per object (default: %(default)s)")
    ap.add_argument("--pictures", type=int, default=5, help="grasps drawn per object (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="also write the summary as JSON here")
    a = ap.parse_args(argv)
    objects = a.objects or fixture_object_paths()
    rows = run(a.out, objects, a.grasps, a.pictures, a.seed)
    cols = ["object", "faces", "qualified", "lines", "qualified_per_line", "sample_seconds"]
    widths = [max(len(c), *(len(str(r[c])) for r in rows)) for c in cols]
    print("  ".join(c.ljust(w) for c, w in zip(cols, widths)))
    for r in rows:
        print("  ".join(str(r[c]).ljust(w) for c, w in zip(cols, widths)))
    print(f"pictures written to {a.out.resolve()}/")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2))
    return 0
