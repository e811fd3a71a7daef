"""The paper's planning study (IV.B), beside its numbers.

Problems: robust grasps on unseen objects, the hand pulled back along its approach axis and its
orientation perturbed, kept only if still qualified; the object seen in a random orientation.
Each problem is optimised with BFGS and the result simulated: the fraction robust under one shake
and under ten. Also: the same problems without the barrier, the starts themselves, a uniform
random pose baseline, and the full pipeline from random qualified starts (many starts, the best
predicted kept), which needs no robust pose to start from. Beyond the paper, verified planning:
the K best distinct plans of that pipeline (and of the problem's own start) simulated with shakes
of their own, the best that held kept (`grasp6d.planning.verify`); it is evaluated, like every
row, with the study's shakes, which it never saw.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import binomtest
from tqdm import tqdm

from .._internal import seeds
from ..geometry.depth import Camera, random_rotations, render_depth
from ..geometry.queries import hand_intersects
from ..geometry.sampling import sample_qualified, sampling_defaults
from ..model.network import MixinCNN
from ..planning import VERIFY_K, VERIFY_SHAKES, PlanConfig, Planner, verify
from ..poses import encode
from ..simulation import robust_after_shakes
from ..viz.figures import plan_figure
from .paper import PLANNING


@dataclass
class Problem:
    """One planning problem: a robust grasp of an object, the perturbed qualified start made from
    it, and the object's orientation in the image."""

    object_index: int
    robust_pose: np.ndarray  #: (4, 4) the robust grasp it was made from (object frame)
    start: np.ndarray  #: (4, 4) the perturbed, qualified start (object frame)
    rotation: np.ndarray  #: (3, 3) the object's orientation in the image


def perturb(pose: np.ndarray, rng: np.random.Generator, pull=(0.02, 0.05), angle_deg: float = 25.0) -> np.ndarray:
    """Pulls the hand back along its approach axis by a uniform distance in `pull` (m) and
    rotates it about its grasp centre by a random axis and an angle uniform in [0, angle_deg]."""
    P = pose.copy()
    P[:3, 3] -= P[:3, 2] * rng.uniform(*pull)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    dR = Rotation.from_rotvec(axis * np.deg2rad(rng.uniform(0, angle_deg))).as_matrix()
    P[:3, :3] = dR @ P[:3, :3]
    return P


def is_qualified(hand, obj, P: np.ndarray) -> bool:
    """Whether a pose is qualified: the open hand free of the object, the closing hand touching it."""
    if hand_intersects(hand, obj, P)[0]:
        return False
    return any(hand_intersects(hand, obj, P, command=c)[0] for c in sampling_defaults(hand)["closing"])


def robust_grasps(hand, obj, n_candidates: int, seed: int) -> np.ndarray:
    """Robust grasps of an object, found by simulating qualified candidates."""
    cand = sample_qualified(hand, obj, n_candidates, seed=seed)
    return cand[robust_after_shakes(hand, obj, cand, seed=seed)["robust_all"]]


def make_problems(hand, objects, n: int, seed: int, candidates: int = 300, max_tries: int = 50) -> list[Problem]:
    """`n` problems spread over `objects` (round robin over those that have robust grasps)."""
    rng = seeds.rng(seed, "planning-problems")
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
    lo, hi = obj.bounds
    c = rng.uniform(lo - 0.05, hi + 0.05, size=(n, 3))
    R = Rotation.random(n, random_state=rng).as_matrix()
    P = np.tile(np.eye(4), (n, 1, 1))
    P[:, :3, :3] = R
    P[:, :3, 3] = c - R @ hand.grasp_center()
    return P


def _plan_problems(
    model: MixinCNN,
    hand,
    objects,
    problems: list[Problem],
    seed: int,
    random_starts: int,
    figures,
    progress: bool,
    config: PlanConfig,
    verify_k: int,
    verify_shakes: int,
):
    """The poses each method ends at, problem by problem, the seconds of each BFGS run and of
    each verification."""
    assert model.config.camera is not None  # set by ModelConfig.__post_init__
    camera = Camera.from_dict(model.config.camera)
    rows: dict[str, list[np.ndarray]] = {"start": [], "bfgs": [], "bfgs_no_barrier": [], "pipeline": []}
    if verify_k:
        rows["verified"] = []
    seconds, verify_seconds = [], []
    for j, pr in enumerate(tqdm(problems, desc="planning", disable=not progress)):
        obj = objects[pr.object_index]
        depth = render_depth(obj, pr.rotation[None], camera=camera)[0]
        pl = Planner(model, hand, obj, depth, camera, rotation=pr.rotation, config=config)
        g0 = encode(pl.object_in_camera @ pr.start)
        r = pl.plan(g0)
        seconds.append(r.seconds)
        no_barrier = dataclasses.replace(config, barrier=False)
        r_nb = Planner(model, hand, obj, depth, camera, rotation=pr.rotation, config=no_barrier).plan(g0)
        starts = sample_qualified(hand, obj, random_starts, seed=seed + 1000 + j)
        many = pl.plan_many(encode(pl.object_in_camera @ starts))
        best = pl.best(many)
        if verify_k:
            vseed = seeds.item_seed(seed, "verify-problems", j)
            checked = verify(pl, [r, *many], k=verify_k, shakes=verify_shakes, seed=vseed)
            rows["verified"].append(checked.result.pose_object)
            verify_seconds.append(checked.seconds)
        rows["start"].append(pr.start)
        rows["bfgs"].append(r.pose_object)
        rows["bfgs_no_barrier"].append(r_nb.pose_object)
        rows["pipeline"].append(best.pose_object)
        if figures is not None and j < 6:
            plan_figure(pl, r, Path(figures) / f"problem-{j:03d}.png")
    return rows, seconds, verify_seconds


def _robust_fractions(hand, objects, problems: list[Problem], poses: list[np.ndarray], seed: int) -> dict:
    """The fractions of `poses` (one per problem) robust after one shake and after ten."""
    by_obj: dict[int, list[int]] = {}
    for k, pr in enumerate(problems):
        by_obj.setdefault(pr.object_index, []).append(k)
    r1 = np.zeros(len(problems), bool)
    r10 = np.zeros(len(problems), bool)
    for i, ks in by_obj.items():
        sim = robust_after_shakes(hand, objects[i], np.array([poses[k] for k in ks]), seed=seed)
        r1[ks], r10[ks] = sim["robust_1"], sim["robust_all"]
    return {
        "robust_1": float(r1.mean()) if len(r1) else 0.0,
        "robust_10": float(r10.mean()) if len(r10) else 0.0,
        "robust_1_ci95": wilson_interval(int(r1.sum()), len(r1)),
        "robust_10_ci95": wilson_interval(int(r10.sum()), len(r10)),
        # per problem, so that two planners can be compared on the same problems
        "robust_1_each": r1.astype(int).tolist(),
        "robust_10_each": r10.astype(int).tolist(),
    }


def wilson_interval(k: int, n: int) -> list[float] | None:
    """The 95 % Wilson score interval of a fraction k / n (None for n = 0): how far a study of n
    problems pins its figure down."""
    if n == 0:
        return None
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return [float(ci.low), float(ci.high)]


def evaluate_planner(
    model: MixinCNN,
    objects,
    problems: int = 100,
    seed: int = 0,
    random_starts: int = 16,
    figures: Path | None = None,
    progress: bool = True,
    config: PlanConfig | None = None,
    verify_k: int = VERIFY_K,
    verify_shakes: int = VERIFY_SHAKES,
) -> dict:
    """Runs the whole study; returns the figures (fractions and timings). `config`: the PlanConfig
    of every optimisation (default: PlanConfig()); `verify_k`: the plans verified planning
    simulates per problem (0: no verified row), each through `verify_shakes` shakes. The hand is
    the model's."""
    hand = model.config.the_hand()
    t0 = time.perf_counter()
    config = config or PlanConfig()
    probs = make_problems(hand, objects, problems, seed)
    rows, seconds, verify_seconds = _plan_problems(
        model, hand, objects, probs, seed, random_starts, figures, progress, config, verify_k, verify_shakes
    )
    res: dict = {
        "problems": len(probs),
        "objects": len(objects),
        "seconds_per_bfgs_run": float(np.mean(seconds)) if seconds else None,
        "verify_k": verify_k,
        "verify_shakes": verify_shakes,
        "seconds_per_verification": float(np.mean(verify_seconds)) if verify_seconds else None,
        "config": dataclasses.asdict(config),
    }
    for name, poses in rows.items():
        res[name] = _robust_fractions(hand, objects, probs, poses, seed)
    rng = seeds.rng(seed, "planning-uniform")
    hits = []
    for obj in objects:
        P = uniform_random_poses(obj, max(problems // max(len(objects), 1), 20), rng, hand)
        hits.append(robust_after_shakes(hand, obj, P, seed=seed)["robust_all"])
    res["uniform_random"] = float(np.concatenate(hits).mean())
    res["seconds"] = time.perf_counter() - t0
    return res


def _interval(ci) -> str:
    return f" ({100 * ci[0]:.0f}-{100 * ci[1]:.0f})" if ci else ""


def table_text(res: dict) -> str:
    """The study's table, the paper's BFGS row and uniform baseline beside it."""
    lines = [
        f"planning study: {res['problems']} problems on {res['objects']} unseen objects",
        f"{'':28}{'robust, 1 shake':>18}{'robust, 10 shakes':>20}",
    ]
    for name, label in [
        ("start", "start poses"),
        ("bfgs", "BFGS (ours)"),
        ("bfgs_no_barrier", "BFGS without barrier"),
        ("pipeline", "random starts, best kept"),
        ("verified", f"verified, {res.get('verify_k')} simulated"),
    ]:
        if name not in res:
            continue
        row = res[name]
        cells = [f"{100 * row[k]:.1f}%" + _interval(row.get(f"{k}_ci95")) for k in ("robust_1", "robust_10")]
        lines.append(f"{label:<28}{cells[0]:>18}{cells[1]:>20}")
    lines.append(
        f"{'BFGS (paper)':<28}{100 * PLANNING['bfgs_robust_1']:>17.1f}%{100 * PLANNING['bfgs_robust_10']:>19.1f}%"
    )
    lines.append(
        f"uniform random poses: {100 * res['uniform_random']:.1f} % robust (paper: {100 * PLANNING['uniform_random']:.0f} %)"
    )
    if any(f"{k}_ci95" in res.get("bfgs", {}) for k in ("robust_1", "robust_10")):
        lines.append("in brackets: the 95 % intervals of a study of this many problems (Wilson)")
    if res.get("seconds_per_bfgs_run") is not None:
        lines.append(f"one BFGS run: {1000 * res['seconds_per_bfgs_run']:.0f} ms on average")
    if res.get("seconds_per_verification") is not None:
        lines.append(
            f"verification: {1000 * res['seconds_per_verification']:.0f} ms per problem on average "
            f"({res['verify_k']} simulations of {res.get('verify_shakes')} shakes, after the random starts' planning)"
        )
    return "\n".join(lines)
