"""The labels of the same qualified grasps as the simulation step is refined, for shipped hands
at their objects' scale (docs/results.md, Hands): whether a hand's labels are its physics or its
step's. `grasp6d bench convergence` does this, with more settings, for the default hand.

    python scripts/step-labels.py [--hands franka_hand robotiq_2f85] [--objects procedural:4:5]
        [--scale 0.35] [--grasps 50] [--json docs/results/step_labels.json]
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

import grasp6d
from grasp6d.objects.sources import discover, load_objects
from grasp6d.simulation import LABEL_NAMES

#: The steps compared, the simulation's default first (stated, since a hand may state its own)
#: and the finest last.
STEPS = {
    "1/120 s x 3": {"dt": 1 / 120, "solver_iterations": 3},
    "1/120 s x 8": {"solver_iterations": 8},
    "1/240 s x 8": {"dt": 1 / 240, "solver_iterations": 8},
    "1/480 s x 8": {"dt": 1 / 480, "solver_iterations": 8},
    "1/1920 s x 16": {"dt": 1 / 1920, "solver_iterations": 16},
}


def hand_row(name: str, objects, grasps: int) -> dict:
    """Each step's label counts for `grasps` qualified grasps of each object (sampling seed 1,
    shakes seed 0), and how often each step agrees with the finest."""
    hand = grasp6d.Hand.shipped(name)
    poses = [grasp6d.sample_qualified(hand, o, grasps, seed=1, spacing=0.02) for o in objects]
    labels, seconds = {}, {}
    for step, params in STEPS.items():
        t = time.perf_counter()
        labels[step] = np.concatenate(
            [
                grasp6d.simulate(hand, o, p, shakes=10, seed=0, **params).labels
                for o, p in zip(objects, poses, strict=True)
            ]
        )
        seconds[step] = time.perf_counter() - t
    finest = labels[list(STEPS)[-1]]
    return {
        "hand": name,
        "grasps": len(finest),
        "counts": {
            s: dict(zip(LABEL_NAMES, np.bincount(v, minlength=4).tolist(), strict=True)) for s, v in labels.items()
        },
        "agree_with_finest": {s: float((v == finest).mean()) for s, v in labels.items()},
        "seconds": seconds,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hands", nargs="+", default=["franka_hand", "robotiq_2f85"])
    ap.add_argument("--objects", default="procedural:4:5")
    ap.add_argument("--scale", type=float, default=0.35)
    ap.add_argument("--grasps", type=int, default=50, help="qualified grasps per object")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    objects, _ = load_objects(discover(a.objects, a.scale))
    rows = []
    for name in a.hands:
        row = hand_row(name, objects, a.grasps)
        rows.append(row)
        for step, counts in row["counts"].items():
            print(
                f"{name:14s} {step:14s} {counts}  agrees with the finest: {100 * row['agree_with_finest'][step]:.1f} %"
            )
    if a.json:
        out = {"objects": a.objects, "scale": a.scale, "grasps_per_object": a.grasps, "rows": rows}
        a.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
