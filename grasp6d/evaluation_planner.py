"""The paper's planning evaluation (IV.B), beside its numbers.

Problems: robust grasps on unseen objects, the hand pulled back along its approach axis and its
orientation perturbed, kept only if still qualified; the object seen in a random orientation.
Each problem is optimised with BFGS and the result simulated: the fraction robust under one shake
and under ten (paper: 93 % and 81 %). Also: the same problems without the barrier, the starts
themselves, a uniform random pose baseline (paper: 2 %), and the full pipeline from random
qualified starts (many starts, the best predicted kept), which needs no robust pose to start from.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PAPER = {"bfgs_robust_1": 0.93, "bfgs_robust_10": 0.81, "uniform_random": 0.02}


@dataclass
class Problem:
    object_index: int
    robust_pose: np.ndarray  #: (4, 4) the robust grasp it was made from (object frame)
    start: np.ndarray  #: (4, 4) the perturbed, qualified start (object frame)
    rotation: np.ndarray  #: (3, 3) the object's orientation in the image


def perturb(pose: np.ndarray, rng: np.random.Generator, pull=(0.02, 0.05), angle_deg: float = 25.0) -> np.ndarray:
    """Pulls the hand back along its approach axis by a uniform distance in `pull` (m) and
    rotates it about its grasp centre by a random axis and an angle uniform in [0, angle_deg]."""
    from scipy.spatial.transform import Rotation

    P = pose.copy()
    P[:3, 3] -= P[:3, 2] * rng.uniform(*pull)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    dR = Rotation.from_rotvec(axis * np.deg2rad(rng.uniform(0, angle_deg))).as_matrix()
    P[:3, :3] = dR @ P[:3, :3]
    return P


def is_qualified(hand, obj, P: np.ndarray) -> bool:
    from .geometry import hand_intersects
    from .sampling import DEFAULT_CLOSING

    if hand_intersects(hand, obj, P)[0]:
        return False
    return any(hand_intersects(hand, obj, P, g=g)[0] for g in DEFAULT_CLOSING)


def robust_grasps(hand, obj, n_candidates: int, seed: int) -> np.ndarray:
    """Robust grasps of an object, found by simulating qualified candidates."""
    from .planning import robust_after_shakes
    from .sampling import sample_qualified

    cand = sample_qualified(hand, obj, n_candidates, seed=seed)
    return cand[robust_after_shakes(hand, obj, cand, seed=seed)["robust_all"]]


def make_problems(hand, objects, n: int, seed: int, candidates: int = 300, max_tries: int = 50) -> list[Problem]:
    """`n` problems spread over `objects` (round robin over those that have robust grasps)."""
    from .images import random_rotations

    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x9B]))
    robust = [robust_grasps(hand, o, candidates, seed + i) for i, o in enumerate(objects)]
    usable = [i for i, r in enumerate(robust) if len(r)]
    if not usable:
        raise ValueError("no robust grasp found on any object: nothing to make problems from")
    problems: list[Problem] = []
    k = 0
    while len(problems) < n and k < n * max_tries:
        i = usable[k % len(usable)]
        k += 1
        P = robust[i][rng.integers(len(robust[i]))]
        start = perturb(P, rng)
        if is_qualified(hand, objects[i], start):
            problems.append(Problem(i, P, start, random_rotations(1, seed=int(rng.integers(2**31)))[0]))
    return problems


def uniform_random_poses(obj, n: int, rng: np.random.Generator, hand) -> np.ndarray:
    """Poses with uniform orientation and the grasp centre uniform in the object's bounding box
    grown by 5 cm: the paper's naive baseline."""
    from scipy.spatial.transform import Rotation

    lo, hi = obj.bounds
    c = rng.uniform(lo - 0.05, hi + 0.05, size=(n, 3))
    R = Rotation.random(n, random_state=rng).as_matrix()
    P = np.tile(np.eye(4), (n, 1, 1))
    P[:, :3, :3] = R
    P[:, :3, 3] = c - R @ hand.grasp_center()
    return P


def evaluate_planner(
    model,
    objects,
    problems: int = 100,
    seed: int = 0,
    random_starts: int = 16,
    figures: Path | None = None,
    progress: bool = True,
    config=None,
) -> dict:
    """Runs the whole study; returns the figures (fractions and timings). `config`: the PlanConfig
    of every optimisation (default: PlanConfig())."""
    import dataclasses

    from tqdm import tqdm

    from .hand import Hand
    from .images import Camera, render_depth
    from .planning import PlanConfig, Planner, plan_figure, robust_after_shakes
    from .poses import encode
    from .sampling import sample_qualified

    hand = Hand.default()
    camera = Camera.from_dict(model.config.camera)
    t0 = time.perf_counter()
    config = config or PlanConfig()
    probs = make_problems(hand, objects, problems, seed)
    rows: dict[str, list[np.ndarray]] = {"start": [], "bfgs": [], "bfgs_no_barrier": [], "pipeline": []}
    seconds = []
    for j, pr in enumerate(tqdm(probs, desc="planning", disable=not progress)):
        obj = objects[pr.object_index]
        depth = render_depth(obj, pr.rotation[None], camera=camera)[0]
        pl = Planner(model, hand, obj, depth, camera, rotation=pr.rotation, config=config)
        g0 = encode(pl.C @ pr.start)
        r = pl.plan(g0)
        seconds.append(r.seconds)
        pl_nb = Planner(
            model, hand, obj, depth, camera, rotation=pr.rotation, config=dataclasses.replace(config, barrier=False)
        )
        r_nb = pl_nb.plan(g0)
        starts = sample_qualified(hand, obj, random_starts, seed=seed + 1000 + j)
        best = pl.best(pl.plan_many(encode(pl.C @ starts)))
        rows["start"].append(pr.start)
        rows["bfgs"].append(r.pose_object)
        rows["bfgs_no_barrier"].append(r_nb.pose_object)
        rows["pipeline"].append(best.pose_object)
        if figures is not None and j < 6:
            plan_figure(pl, r, Path(figures) / f"problem-{j:03d}.png")
    res = {
        "problems": len(probs),
        "objects": len(objects),
        "seconds_per_bfgs_run": float(np.mean(seconds)) if seconds else None,
        "config": dataclasses.asdict(config),
    }
    for name, poses in rows.items():
        by_obj: dict[int, list[int]] = {}
        for k, pr in enumerate(probs):
            by_obj.setdefault(pr.object_index, []).append(k)
        r1 = np.zeros(len(probs), bool)
        r10 = np.zeros(len(probs), bool)
        for i, ks in by_obj.items():
            sim = robust_after_shakes(hand, objects[i], np.array([poses[k] for k in ks]), seed=seed)
            r1[ks], r10[ks] = sim["robust_1"], sim["robust_all"]
        res[name] = {
            "robust_1": float(r1.mean()) if len(r1) else 0.0,
            "robust_10": float(r10.mean()) if len(r10) else 0.0,
        }
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xBA5E]))
    hits = []
    for obj in objects:
        P = uniform_random_poses(obj, max(problems // max(len(objects), 1), 20), rng, hand)
        hits.append(robust_after_shakes(hand, obj, P, seed=seed)["robust_all"])
    res["uniform_random"] = float(np.concatenate(hits).mean())
    res["seconds"] = time.perf_counter() - t0
    return res


def print_table(res: dict) -> None:
    print(f"planning study: {res['problems']} problems on {res['objects']} unseen objects")
    print(f"{'':28}{'robust, 1 shake':>18}{'robust, 10 shakes':>20}")
    for name, label in [
        ("start", "start poses"),
        ("bfgs", "BFGS (ours)"),
        ("bfgs_no_barrier", "BFGS without barrier"),
        ("pipeline", "random starts, best kept"),
    ]:
        print(f"{label:<28}{100 * res[name]['robust_1']:>17.1f}%{100 * res[name]['robust_10']:>19.1f}%")
    print(f"{'BFGS (paper)':<28}{100 * PAPER['bfgs_robust_1']:>17.1f}%{100 * PAPER['bfgs_robust_10']:>19.1f}%")
    print(
        f"uniform random poses: {100 * res['uniform_random']:.1f} % robust (paper: {100 * PAPER['uniform_random']:.0f} %)"
    )
    if res.get("seconds_per_bfgs_run") is not None:
        print(f"one BFGS run: {1000 * res['seconds_per_bfgs_run']:.0f} ms on average")


def main(argv=None) -> int:
    from .data import default_model_path
    from .model import load_model
    from .planning import PlanConfig
    from .sources import discover

    ap = argparse.ArgumentParser(
        prog="grasp6d evaluate planner", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--model", type=Path, help="model file or run (default: the shipped model)")
    ap.add_argument("--objects", required=True, help="object source of UNSEEN objects (see grasp6d generate --objects)")
    ap.add_argument("--problems", type=int, default=100)
    ap.add_argument("--random-starts", type=int, default=16, help="starts of the full pipeline per problem")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figures", type=Path, help="folder for before/after pictures (Fig. 8)")
    ap.add_argument("--alpha", type=float, default=PlanConfig.alpha, help="barrier height (default %(default)s m)")
    ap.add_argument(
        "--eps",
        type=float,
        default=PlanConfig.eps,
        help="barrier offset (default %(default)s m; alpha/eps is the penalty at contact)",
    )
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    try:
        model = load_model(a.model or default_model_path())
        objects = [r.load() for r in discover(a.objects)]
        res = evaluate_planner(
            model,
            objects,
            a.problems,
            a.seed,
            a.random_starts,
            a.figures,
            progress=not a.no_progress,
            config=PlanConfig(alpha=a.alpha, eps=a.eps),
        )
    except (ValueError, FileNotFoundError) as e:
        print(f"grasp6d evaluate planner: {e}", file=sys.stderr)
        return 2
    print_table(res)
    if a.json:
        a.json.write_text(json.dumps(res, indent=2))
    return 0
