"""`grasp6d demo`: the project's main job on a fresh machine.

With the shipped pretrained model (fixtures/model/): on each fixture object, render its top-down
depth image, plan grasps from qualified starts by optimising the learned score (BFGS), simulate the
start and the planned grasp, print a table (object, start label, planned label, score, time) and
write before/after pictures. Without a model: sample qualified grasps and draw them beside the
depth image (the geometry half of the pipeline).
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
        png = grasps_figure(
            hand, obj, poses[idx], out / f"{obj.name}.png", depth=depth, background=background, titles=titles
        )
        rows.append(
            {
                "object": obj.name,
                "faces": len(obj.faces),
                "qualified": len(poses),
                "lines": int(stats.lines),
                "qualified_per_line": round(stats.qualified_per_line, 2),
                "sample_seconds": round(t_sample, 4),
                "picture": str(png),
            }
        )
    return rows


def run_planning(
    out: Path, objects: list[Path], model_path, starts: int = 8, seed: int = 0, simulate: bool = True
) -> list[dict]:
    """Plans, simulates and draws one grasp per object with the learned model."""
    from .images import Camera, render_depth
    from .model import load_model
    from .planning import Planner, plan_figure, robust_after_shakes
    from .poses import encode

    hand = Hand.default()
    model = load_model(model_path)
    assert model.config.camera is not None  # set by ModelConfig.__post_init__
    camera = Camera.from_dict(model.config.camera)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for path in objects:
        obj = Object.load(path)
        depth = render_depth(obj, np.eye(3)[None], camera=camera)[0]
        planner = Planner(model, hand, obj, depth, camera)
        poses, _ = sample_qualified_with_stats(hand, obj, starts, seed=seed)
        results = planner.plan_many(encode(planner.C @ poses))
        best = planner.best(results)
        row = {
            "object": obj.name,
            "start_score": round(best.start_score, 2),
            "score": round(best.score, 2),
            "distance_mm": round(1000 * best.distance, 1),
            "seconds": round(sum(r.seconds for r in results), 3),
        }
        if simulate:
            sim = robust_after_shakes(
                hand, obj, np.stack([planner.pose_object(best.start), best.pose_object]), seed=seed
            )
            row["start_label"], row["planned_label"] = sim["label"]
        row["picture"] = str(plan_figure(planner, best, out / f"{obj.name}-plan.png"))
        rows.append(row)
    return rows


def _print_table(rows: list[dict], cols: list[str]) -> None:
    widths = [max(len(c), *(len(str(r.get(c, ""))) for r in rows)) for c in cols]
    print("  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True)))
    for r in rows:
        print("  ".join(str(r.get(c, "")).ljust(w) for c, w in zip(cols, widths, strict=True)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="grasp6d demo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--out", type=Path, default=Path("grasp6d-demo"), help="folder for the pictures (default: %(default)s)"
    )
    ap.add_argument("--objects", type=Path, nargs="*", help="mesh files (default: the fixture objects)")
    ap.add_argument(
        "--grasps", type=int, default=200, help="qualified grasps sampled per object (default: %(default)s)"
    )
    ap.add_argument("--pictures", type=int, default=5, help="grasps drawn per object (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="also write the summary as JSON here")
    ap.add_argument("--model", type=Path, help="model file (default: the shipped pretrained model, if any)")
    ap.add_argument("--starts", type=int, default=8, help="planning starts per object (default: %(default)s)")
    ap.add_argument(
        "--geometry-only", action="store_true", help="skip planning: qualified grasps and depth images only"
    )
    a = ap.parse_args(argv)
    objects = a.objects or fixture_object_paths()
    from .data import default_model_path

    model = a.model
    if model is None and not a.geometry_only:
        try:
            model = default_model_path()
        except FileNotFoundError as e:
            print(f"{e}\nrunning the geometry demo instead")
    if model is not None and not a.geometry_only:
        rows = run_planning(a.out, objects, model, a.starts, a.seed)
        _print_table(rows, ["object", "start_label", "planned_label", "start_score", "score", "distance_mm", "seconds"])
    else:
        rows = run(a.out, objects, a.grasps, a.pictures, a.seed)
        _print_table(rows, ["object", "faces", "qualified", "lines", "qualified_per_line", "sample_seconds"])
    print(f"pictures written to {a.out.resolve()}/")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2))
    return 0
