"""The planning study from frames: the same problems as the paper's study (`planner_study`), but
the planner sees only a depth frame of the true mesh resting on a table in a stable pose, from a
camera 0.5 to 0.9 m away tilted up to 30 degrees, with the Kinect's noise
(`grasp6d.observation.synthetic`). Every outcome is simulated on the true mesh with the paper's
protocol (one shake, ten shakes).

Rows: the mesh-aware planner of today's study (the true mesh, its top-down image in the resting
orientation, no table), the same with the true table as a second obstacle, and from the frame
alone: BFGS from the problem's start with the
observed barrier (solid and plane), the same without a barrier, and verified planning on an
estimate of the object from the frame (the observed solid, or its symmetric completion:
`grasp6d.observation.completion`); and BFGS and verified planning again with the barrier on the
symmetric completion (and the plane) instead of the solid, the image and starts unchanged. Also:
how often a plan's open hand enters the table and the true object, and the precision and recall
of verification (a plan "held on the estimate" against "held on the true object").
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from .. import _core
from .._internal import seeds
from ..geometry.depth import Camera, render_depth
from ..geometry.hand import core_hand
from ..geometry.queries import hand_distance
from ..geometry.sampling import sample_qualified
from ..observation import synthetic
from ..observation.completion import DEFAULT_ESTIMATE, check_estimate, estimate_object, symmetric_completion
from ..observation.frame import FrameError
from ..observation.observed import observe
from ..observation.segment import segment
from ..planning import VERIFY_K, VERIFY_SHAKES, PlanConfig, Planner, verify
from ..planning.frame import clear_starts, observed_planner
from ..poses import encode
from ..simulation import robust_after_shakes
from .planner_study import Problem, _robust_fractions, is_qualified, perturb, robust_grasps, wilson_interval

#: Scenes drawn per problem wanted, at most.
SCENE_TRIES = 20
ROWS = (
    "start",
    "mesh_bfgs",
    "mesh_verified",
    "mesh_table_bfgs",
    "mesh_table_verified",
    "observed_bfgs",
    "observed_no_barrier",
    "observed_verified",
    "observed_bfgs_completion_barrier",
    "observed_verified_completion_barrier",
)


@dataclass
class Scene:
    """A problem's frame and where its poses are: the true object frame in the camera frame and
    in the table frame."""

    frame: synthetic.SyntheticFrame
    index: int

    @property
    def object_in_table(self) -> np.ndarray:
        return np.linalg.inv(self.frame.table_in_camera) @ self.frame.object_in_camera


def above_table(hand, poses_table: np.ndarray) -> np.ndarray:
    """Whether each open-hand pose (table frame) is clear of the table (z = 0, up)."""
    return _core.plane_distance(core_hand(hand), poses_table, (0.0, 0.0, 1.0), 0.0)["distance"] > 0


def table_problems(hand, objects, n: int, seed: int, sensor, candidates: int = 300) -> list[tuple[Problem, Scene]]:
    """`n` problems made as the paper's study makes them (a robust grasp pulled back and turned,
    still qualified: `planner_study.perturb`), each with its scene: the object resting on the
    table in a stable pose, seen from a random camera, and only grasps whose robust pose and start
    keep the open hand above the table (a table rules out grasps from below)."""
    rng = seeds.rng(seed, "planning-problems")
    robust = [robust_grasps(hand, o, candidates, seed + i) for i, o in enumerate(objects)]
    usable = [i for i, r in enumerate(robust) if len(r)]
    if not usable:
        raise ValueError("no robust grasp found on any object: nothing to make problems from")
    out: list[tuple[Problem, Scene]] = []
    for k in range(n * SCENE_TRIES):
        if len(out) == n:
            break
        i = usable[k % len(usable)]
        sc = Scene(synthetic.table_frame(objects[i], seed, k, sensor=sensor), k)
        clear = robust[i][above_table(hand, sc.object_in_table @ robust[i])]
        if not len(clear):
            continue
        P = clear[rng.integers(len(clear))]
        start = perturb(P, rng)
        if above_table(hand, sc.object_in_table @ start[None])[0] and is_qualified(hand, objects[i], start):
            out.append((Problem(i, P, start, sc.object_in_table[:3, :3]), sc))
    return out


def _mesh_aware(model, hand, obj, sc: Scene, pr: Problem, config, random_starts, verify_k, verify_shakes, vseed):
    """Today's planner on the true mesh, its image in the scene's resting orientation: without
    the table (today's study), and with the true table as a second obstacle (what separates the
    table's cost from the frame's). Returns the four plans and the seconds of today's."""
    camera = Camera.from_dict(model.config.camera)
    T = sc.object_in_table
    image = render_depth(obj, T[:3, :3][None], camera=camera)[0]
    plans, seconds = [], 0.0
    for plane in (None, np.array([*T[2, :3], T[2, 3]])):  # the table z = 0 in the object frame
        pl = Planner(model, hand, obj, image, camera, rotation=T[:3, :3], config=config, plane=plane)
        t0 = time.perf_counter()
        r = pl.plan(encode(pl.object_in_camera @ pr.start))
        S = (
            sample_qualified(hand, obj, random_starts, seed=vseed)
            if plane is None
            else clear_starts(pl, random_starts, vseed)
        )
        many = pl.plan_many(encode(pl.object_in_camera @ S))
        checked = verify(pl, [r, *many], k=verify_k, shakes=verify_shakes, seed=vseed)
        seconds = seconds or time.perf_counter() - t0
        plans += [r.pose_object, checked.result.pose_object]
    return plans, seconds


def _observed(model, sc: Scene, pr: Problem, config, random_starts, verify_k, verify_shakes, vseed, estimate):
    """From the frame alone: BFGS with and without the barrier from the problem's start, and
    verified planning on the `estimate`. Poses come back in the true object frame, with the tried
    plans' labels on the estimate."""
    t0 = time.perf_counter()
    obs = observe(sc.frame.frame, segment(sc.frame.frame, seed=vseed))
    pl = observed_planner(model, obs, config)
    est = estimate_object(sc.frame.frame, obs, estimate)
    # the observation's object frame -> the true object frame
    to_true = np.linalg.inv(sc.frame.object_in_camera) @ obs.object_in_camera
    start = np.linalg.inv(to_true) @ pr.start
    r = pl.plan(encode(pl.object_in_camera @ start))
    many = pl.plan_many(encode(pl.object_in_camera @ clear_starts(pl, random_starts, vseed)))
    checked = verify(pl, [r, *many], k=verify_k, shakes=verify_shakes, seed=vseed, estimate=est)
    seconds = time.perf_counter() - t0
    nb = Planner(
        model, pl.hand, obs.obj, pl.depth[0, 0].numpy(), pl.camera, config=dataclasses.replace(config, barrier=False)
    )
    r_nb = nb.plan(encode(nb.object_in_camera @ start))
    # the same with the barrier on the symmetric completion (and the plane): the image, the starts
    # and the estimate verified on as above
    completion = est if estimate == "symmetric" else symmetric_completion(sc.frame.frame, obs)
    pc = observed_planner(model, obs, config, barrier=completion)
    r_c = pc.plan(encode(pc.object_in_camera @ start))
    many_c = pc.plan_many(encode(pc.object_in_camera @ clear_starts(pc, random_starts, vseed)))
    checked_c = verify(pc, [r_c, *many_c], k=verify_k, shakes=verify_shakes, seed=vseed, estimate=est)
    tried = np.stack([to_true @ t.pose_object for t in checked.tried])
    held = np.array([lab == "robust" for lab in checked.labels])
    plans = (r.pose_object, r_nb.pose_object, checked.result.pose_object, r_c.pose_object, checked_c.result.pose_object)
    return tuple(to_true @ P for P in plans), tried, held, seconds


def _enters_object(hand, objects, problems: list[Problem], poses: list[np.ndarray]) -> float:
    """The fraction of `poses` (one per problem, true object frame) whose open hand penetrates the
    true object (a barrier on an estimate smaller than the solid may let it into the hidden part)."""
    if not problems:
        return 0.0
    inside = np.zeros(len(problems), bool)
    for k, pr in enumerate(problems):
        inside[k] = hand_distance(hand, objects[pr.object_index], poses[k][None])[0][0] < 0
    return float(inside.mean())


def _verification_quality(hand, objects, found: list[tuple[int, np.ndarray, np.ndarray]], seed: int) -> dict:
    """Precision and recall of "held on the estimate" for "robust on the true object" (ten
    shakes, the paper's protocol), over every plan verified planning simulated: `found` holds
    (object index, tried plans (true object frame), held on the estimate) per problem."""
    truth, est = [], []
    for i, tried, held in found:
        truth.append(robust_after_shakes(hand, objects[i], tried, seed=seed)["robust_all"])
        est.append(held)
    t = np.concatenate(truth) if truth else np.zeros(0, bool)
    e = np.concatenate(est) if est else np.zeros(0, bool)
    tp, held_n, robust_n = int((t & e).sum()), int(e.sum()), int(t.sum())
    return {
        "plans": len(e),
        "held_on_estimate": held_n,
        "robust_on_true": robust_n,
        "precision": tp / held_n if held_n else None,
        "recall": tp / robust_n if robust_n else None,
        "precision_ci95": wilson_interval(tp, held_n),
        "recall_ci95": wilson_interval(tp, robust_n),
    }


def evaluate_observed(
    model,
    objects,
    problems: int = 100,
    seed: int = 0,
    random_starts: int = 16,
    progress: bool = True,
    config: PlanConfig | None = None,
    verify_k: int = VERIFY_K,
    verify_shakes: int = VERIFY_SHAKES,
    sensor: synthetic.SensorModel | None = None,
    estimate: str = DEFAULT_ESTIMATE,
) -> dict:
    """Runs the study (see the module); returns its figures. `sensor`: the frames' noise
    (default: the Kinect model; `SensorModel.none()` for noiseless frames); `estimate`: the
    object verified planning simulates on (`completion.ESTIMATES`)."""
    check_estimate(estimate)
    hand = model.config.the_hand()
    config = config or PlanConfig()
    sensor = sensor or synthetic.SensorModel()
    t0 = time.perf_counter()
    probs = table_problems(hand, objects, problems, seed, sensor)
    kept: list[Problem] = []
    rows: dict[str, list[np.ndarray]] = {name: [] for name in ROWS}
    table: dict[str, list[np.ndarray]] = {name: [] for name in ROWS}
    found: list[tuple[int, np.ndarray, np.ndarray]] = []
    seconds: dict[str, list[float]] = {"mesh": [], "observed": []}
    failures: list[dict] = []
    for j, (pr, sc) in enumerate(tqdm(probs, desc="planning from frames", disable=not progress)):
        obj = objects[pr.object_index]
        vseed = seeds.item_seed(seed, "verify-problems", j)
        try:
            observed, tried, held, s_obs = _observed(
                model, sc, pr, config, random_starts, verify_k, verify_shakes, vseed, estimate
            )
        except FrameError as e:
            failures.append({"problem": j, "reason": str(e)})
            continue
        mesh_plans, s_mesh = _mesh_aware(
            model, hand, obj, sc, pr, config, random_starts, verify_k, verify_shakes, vseed
        )
        kept.append(pr)
        found.append((pr.object_index, tried, held))
        seconds["mesh"].append(s_mesh)
        seconds["observed"].append(s_obs)
        for name, P in zip(ROWS, (pr.start, *mesh_plans, *observed), strict=True):
            rows[name].append(P)
            table[name].append(sc.object_in_table @ P)
    res: dict = {
        "problems": len(kept),
        "problems_made": len(probs),
        "scenes_drawn": max((sc.index for _, sc in probs), default=-1) + 1,
        "objects": len(objects),
        "left_out": failures,
        "verify_k": verify_k,
        "verify_shakes": verify_shakes,
        "estimate": estimate,
        "sensor": dataclasses.asdict(sensor),
        "config": dataclasses.asdict(config),
        "seconds_per_problem_mesh": float(np.mean(seconds["mesh"])) if kept else None,
        "seconds_per_problem_observed": float(np.mean(seconds["observed"])) if kept else None,
    }
    for name in ROWS:
        res[name] = _robust_fractions(hand, objects, kept, rows[name], seed)
        res[name]["enters_table"] = float(np.mean(~above_table(hand, np.stack(table[name])))) if kept else 0.0
        res[name]["enters_object"] = _enters_object(hand, objects, kept, rows[name])
    res["verification"] = _verification_quality(hand, objects, found, seed)
    res["seconds"] = time.perf_counter() - t0
    return res


LABELS = {
    "start": "start poses",
    "mesh_bfgs": "mesh-aware BFGS",
    "mesh_verified": "mesh-aware verified",
    "mesh_table_bfgs": "mesh and table BFGS",
    "mesh_table_verified": "mesh and table verified",
    "observed_bfgs": "observed BFGS",
    "observed_no_barrier": "observed BFGS, no barrier",
    "observed_verified": "observed verified",
    "observed_bfgs_completion_barrier": "observed BFGS, completion",
    "observed_verified_completion_barrier": "observed verified, completion",
}


def observed_text(res: dict) -> str:
    """The study's table."""
    lines = [
        f"planning from frames: {res['problems']} problems on {res['objects']} objects "
        f"({res['problems_made'] - res['problems']} left out)",
        f"{'':31}{'robust, 1 shake':>18}{'robust, 10 shakes':>20}{'enters table':>15}{'enters object':>16}",
    ]
    for name in ROWS:
        row = res[name]
        cells = [f"{100 * row[k]:.1f}%" for k in ("robust_1", "robust_10")]
        inside = f"{100 * row['enters_object']:.1f}%" if "enters_object" in row else "n/a"
        lines.append(f"{LABELS[name]:<31}{cells[0]:>18}{cells[1]:>20}{100 * row['enters_table']:>14.1f}%{inside:>16}")
    v = res["verification"]
    pct = lambda x: "n/a" if x is None else f"{100 * x:.0f} %"  # noqa: E731
    lines.append(
        f"verification on the estimate ({res.get('estimate', 'solid')}): precision {pct(v['precision'])}, recall {pct(v['recall'])} "
        f"over {v['plans']} simulated plans"
    )
    if res["seconds_per_problem_mesh"] is not None:
        lines.append(
            f"seconds per problem (planning and verification): mesh-aware {res['seconds_per_problem_mesh']:.2f}, "
            f"observed {res['seconds_per_problem_observed']:.2f} (segmentation and solid included)"
        )
    return "\n".join(lines)
