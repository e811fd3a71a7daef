"""`grasp6d plan`: plans a grasp for one object from its (rendered or given) depth image by
optimising the learned score plus the collision barrier (paper IV.B)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .._internal.io import write_json
from ..geometry.depth import Camera, random_rotations, render_depth
from ..geometry.sampling import sample_qualified
from ..model.files import default_model_path, load_model
from ..objects.mesh import Object
from ..planning import METHODS, SCORES, VERIFY_SHAKES, PlanConfig, Planner, verify
from ..poses import encode
from ..simulation import robust_after_shakes
from ..viz.figures import plan_figure
from .options import fail, parser


def add_objective_options(ap: argparse.ArgumentParser) -> None:
    """The objective's and optimiser's options. --method: the optimiser; --alpha and --eps: the
    planner's collision barrier alpha / (eps + d); --margin-translation
    and --margin-rotation: the score that prefers margins; --score: which output of the network."""
    ap.add_argument(
        "--method",
        choices=METHODS,
        default=PlanConfig.method,
        help="the optimiser: the project's BFGS, scipy's BFGS or L-BFGS-B, or the paper's gradient ascent "
        "(default %(default)s)",
    )
    ap.add_argument("--alpha", type=float, default=PlanConfig.alpha, help="barrier height (default %(default)s m)")
    ap.add_argument(
        "--eps",
        type=float,
        default=PlanConfig.eps,
        help="barrier offset (default %(default)s m; alpha/eps is the penalty at contact)",
    )
    ap.add_argument(
        "--margin-translation",
        type=float,
        default=PlanConfig.margin_translation,
        help="score the mean logit of each pose and its neighbours this far (m) along x, y, z (default %(default)s: off)",
    )
    ap.add_argument(
        "--margin-rotation",
        type=float,
        default=PlanConfig.margin_rotation,
        help="... and this far (rad) in roll, pitch, yaw (default %(default)s: off)",
    )
    ap.add_argument(
        "--score",
        choices=SCORES,
        default=PlanConfig.score,
        help="the objective's score: the robust logit x1 (the paper), the log-odds x1 - x0, or log p(robust) "
        "(default %(default)s)",
    )


def plan_config(a: argparse.Namespace, **kw) -> PlanConfig:
    """The PlanConfig of the objective's options (and `kw`)."""
    margins = {"margin_translation": a.margin_translation, "margin_rotation": a.margin_rotation}
    return PlanConfig(method=a.method, alpha=a.alpha, eps=a.eps, score=a.score, **margins, **kw)


def build_parser() -> argparse.ArgumentParser:
    ap = parser("plan", __doc__)
    ap.add_argument(
        "--object", required=True, type=Path, help="mesh file (the distance barrier needs the object's model)"
    )
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--model", type=Path, help="model file or training run (default: the shipped pretrained model)")
    ap.add_argument("--start", type=Path, help="JSON with 'pose_object', 'pose_camera' or 'g'")
    ap.add_argument(
        "--starts", type=int, default=8, help="without --start: plan from N qualified grasps, keep the best predicted"
    )
    ap.add_argument("--depth", type=Path, help="a (H, W) depth image .npy (with --camera); default: render it")
    ap.add_argument("--camera", type=Path, help="camera JSON (Camera.to_dict()) for --depth")
    ap.add_argument(
        "--orientation-seed",
        type=int,
        help="render the object in a random orientation from this seed (default: as in the file)",
    )
    ap.add_argument("--no-barrier", action="store_true")
    add_objective_options(ap)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True, help="result JSON")
    ap.add_argument("--picture", type=Path, help="PNG of the hand before and after, and the score")
    ap.add_argument(
        "--simulate", action="store_true", help="simulate the planned grasp (label after 1 and after 10 shakes)"
    )
    add_verify_options(ap, None, "verified planning: simulate the K best distinct plans and return the best that held")
    return ap


def add_verify_options(ap: argparse.ArgumentParser, k: int | None, help_k: str) -> None:
    """--verify K (default `k`) and --verify-shakes: verified planning's plans and their shakes."""
    ap.add_argument("--verify", type=int, default=k, metavar="K", help=help_k)
    ap.add_argument(
        "--verify-shakes",
        type=int,
        default=VERIFY_SHAKES,
        help="shakes of its own each verified plan must hold through (default %(default)s)",
    )


def start_from_json(path: Path, planner: Planner) -> np.ndarray:
    """The start g of a JSON file with 'g', 'pose_camera' or 'pose_object'."""
    d = json.loads(Path(path).read_text())
    if "g" in d:
        return np.asarray(d["g"], dtype=np.float64)
    if "pose_camera" in d:
        return encode(np.asarray(d["pose_camera"], dtype=np.float64))
    if "pose_object" in d:
        return encode(planner.object_in_camera @ np.asarray(d["pose_object"], dtype=np.float64))
    raise ValueError(
        f"{path}: give 'pose_object' (4x4, hand in the object frame), 'pose_camera' (4x4) or 'g' (6 values)"
    )


def make_planner(a: argparse.Namespace) -> Planner:
    """The planner of the options: the object, the model (and its hand), and the depth image
    given or rendered."""
    obj = Object.load(a.object, scale=a.scale)
    model = load_model(a.model or default_model_path())
    hand = model.config.the_hand()
    R = np.eye(3) if a.orientation_seed is None else random_rotations(1, seed=a.orientation_seed)[0]
    if a.depth is not None:
        if a.camera is None:
            raise ValueError("--depth needs --camera")
        camera = Camera.from_dict(json.loads(a.camera.read_text()))
        depth = np.load(a.depth)
    else:
        stored = getattr(model.config, "camera", None)
        camera = Camera.from_dict(stored) if stored else Camera()
        depth = render_depth(obj, R[None], camera=camera)[0]
    config = plan_config(a, barrier=not a.no_barrier)
    return Planner(model, hand, obj, depth, camera, rotation=R, config=config)


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    try:
        planner = make_planner(a)
        hand = planner.hand
        if a.start is not None:
            results = [planner.plan(start_from_json(a.start, planner))]
        else:
            starts = sample_qualified(hand, planner.obj, a.starts, seed=a.seed)
            results = planner.plan_many(encode(planner.object_in_camera @ starts))
        checked = verify(planner, results, a.verify, a.verify_shakes, a.seed) if a.verify is not None else None
    except (ValueError, FileNotFoundError) as e:
        return fail("plan", e)
    best = checked.result if checked is not None else planner.best(results)
    out = best.to_dict()
    out["starts"] = len(results)
    out["total_seconds"] = sum(r.seconds for r in results)
    if checked is not None:
        out["verified"] = checked.to_dict()
    if a.simulate:
        sim = robust_after_shakes(hand, planner.obj, best.pose_object[None], seed=a.seed)
        out["simulated"] = {
            "label": sim["label"][0],
            "robust_after_1_shake": bool(sim["robust_1"][0]),
            "robust_after_10_shakes": bool(sim["robust_all"][0]),
        }
    write_json(a.out, out, indent=1)
    print(
        f"planned from {len(results)} start(s): {planner.config.score_name} {best.start_score:.2f} -> {best.score:.2f}, distance {1000 * best.distance:.1f} mm, {best.iterations} iterations, {1000 * best.seconds:.0f} ms"
    )
    if checked is not None:
        held = "held" if checked.held else "none held; kept the one that lasted longest"
        print(
            f"verified: {len(checked.tried)} plans simulated ({', '.join(checked.labels)}): {held}, {checked.seconds:.2f} s"
        )
    if a.simulate:
        print(f"simulated: {out['simulated']['label']}")
    if a.picture:
        print(f"picture: {plan_figure(planner, best, a.picture)}")
    print(f"result: {a.out}")
    return 0
