"""The project's main job on a fresh machine (`grasp6d demo`): the whole pipeline on a few objects.

With a model: on each object, render its top-down depth image, plan grasps from qualified starts
by optimising the learned score (BFGS), simulate the start and the planned grasp, and draw them
(`run_planning`); then plan from a synthetic depth frame of one object on a table, with no mesh,
as a robot would (`run_frame`). Without one: sample qualified grasps and draw them beside the
depth image, the geometry half of the pipeline (`run`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .._internal.io import write_json
from ..geometry.depth import Camera, render_depth
from ..geometry.hand import Hand
from ..geometry.sampling import sample_qualified_with_stats
from ..model.files import load_model
from ..objects.mesh import Object
from ..observation import synthetic
from ..planning import Planner
from ..planning.frame import plan_from_frame
from ..poses import encode
from ..simulation import robust_after_shakes
from ..viz.figures import frame_plan_figure, grasps_figure, plan_figure

#: Verified planning's plans in the demo's frame example: a few, to keep the demo quick.
FRAME_VERIFY_K = 4


def pick_diverse(poses: np.ndarray, k: int) -> np.ndarray:
    """Indices of k distinct poses spread apart (farthest-point order on approach directions and
    positions, 5 cm counting as much as a unit of direction: poses of one sampling line share
    their direction)."""
    if len(poses) <= k:
        return np.arange(len(poses))
    x = np.hstack([poses[:, :3, 2], poses[:, :3, 3] / 0.05])
    chosen = [0]
    d = np.full(len(poses), np.inf)
    for _ in range(k - 1):
        d = np.minimum(d, np.linalg.norm(x - x[chosen[-1]], axis=1))
        d[chosen] = -1.0
        chosen.append(int(np.argmax(d)))
    return np.array(chosen)


def run(
    out: Path, objects: list[Path], grasps: int = 200, pictures: int = 5, seed: int = 0, hand: Hand | None = None
) -> list[dict]:
    """Runs the demo on `objects` with `hand` (default: the paper's), writing `<out>/<object>.png`;
    returns one summary per object."""
    hand = hand or Hand.default()
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for path in objects:
        obj = Object.load(path)
        t0 = time.perf_counter()
        poses, stats = sample_qualified_with_stats(hand, obj, grasps, seed=seed)
        t_sample = time.perf_counter() - t0
        cam = Camera()
        depth = render_depth(obj, np.eye(3)[None], camera=cam)[0]
        idx = pick_diverse(poses, pictures)
        titles = [f"qualified grasp {i}" for i in idx]
        png = grasps_figure(
            hand, obj, poses[idx], out / f"{obj.name}.png", depth=depth, background=cam.far, titles=titles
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
    out: Path,
    objects: list[Path],
    model_path,
    starts: int = 8,
    seed: int = 0,
    simulate: bool = True,
    hand: Hand | None = None,
) -> list[dict]:
    """Plans, simulates and draws one grasp per object with the learned model (and its hand)."""
    model = load_model(model_path)
    if hand is not None:
        model.config.check_hand(hand, "the demo")
    hand = model.config.the_hand()
    assert model.config.camera is not None  # set by ModelConfig.__post_init__
    camera = Camera.from_dict(model.config.camera)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for path in objects:
        obj = Object.load(path)
        depth = render_depth(obj, np.eye(3)[None], camera=camera)[0]
        planner = Planner(model, hand, obj, depth, camera)
        poses, _ = sample_qualified_with_stats(hand, obj, starts, seed=seed)
        results = planner.plan_many(encode(planner.object_in_camera @ poses))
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


def run_frame(out: Path, path: Path, model_path, starts: int = 8, seed: int = 0) -> dict:
    """Plans from synthetic frame 0 of the object at `path` resting on a table (no mesh enters the
    planning), writing `<out>/frame-<object>.png` and `.json`; returns its summary."""
    obj = Object.load(path)
    sf = synthetic.table_frame(obj, seed, 0)
    frame = sf.frame
    fp = plan_from_frame(
        frame.depth, frame.intrinsics, load_model(model_path), starts=starts, verify_k=FRAME_VERIFY_K, seed=seed
    )
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / f"frame-{obj.name}.json", fp.to_dict(), indent=1)
    return {
        "object": obj.name,
        "probability": round(fp.probability, 3),
        "verified_labels": [] if fp.verified is None else list(fp.verified.labels),
        "seconds": round(fp.seconds["total"], 2),
        "picture": str(frame_plan_figure(fp, out / f"frame-{obj.name}.png")),
    }
