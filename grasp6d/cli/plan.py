"""`grasp6d plan`: plans a grasp by optimising the learned score plus the collision barrier
(paper IV.B), from one of two inputs (exactly one):

  --object MESH   an object's mesh: its top-down depth image rendered (or given with --depth and
                  --camera), the barrier on the mesh, the plan in the object frame.
  --frame DEPTH   one depth frame of a camera and no mesh, as a robot sees a tabletop: the support
                  plane and the object are segmented, the object's observed solid built and seen
                  from the model's camera, the barrier on the solid and the table, and the plan
                  returned in the camera frame (and the world's with --camera-pose). DEPTH is a
                  .npy of float metres, or a 16-bit .png (or integer .npy) of sensor units times
                  --depth-scale; 0 and NaN are holes. It needs the depth stream's --intrinsics:
                  a JSON file {"fx": .., "fy": .., "cx": .., "cy": ..} (pixels; "width" and
                  "height", if there, must match the image) or the four numbers FX FY CX CY.

Example: grasp6d plan --frame depth.png --intrinsics 615 615 319.5 239.5 --out plan.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from PIL import Image

from .._internal.io import write_json
from ..geometry.depth import Camera, random_rotations, render_depth
from ..geometry.sampling import sample_qualified
from ..model.files import default_model_path, load_model
from ..objects.mesh import Object
from ..observation.completion import ESTIMATES
from ..observation.frame import Intrinsics, load_depth
from ..planning import METHODS, SCORES, VERIFY_SHAKES, PlanConfig, Planner, verify
from ..planning.frame import FramePlan, plan_from_frame
from ..poses import encode
from ..simulation import robust_after_shakes
from ..viz.figures import frame_plan_figure, plan_figure
from ..viz.view3d import plan_view_record
from .options import default_of, fail, parser

#: Options of one input only: (flag, dest) of --object's, and of --frame's.
MESH_ONLY = [
    ("--scale", "scale"),
    ("--start", "start"),
    ("--depth", "depth"),
    ("--camera", "camera"),
    ("--orientation-seed", "orientation_seed"),
    ("--simulate", "simulate"),
    ("--verify-shakes", "verify_shakes"),
    ("--view", "view"),
]
FRAME_ONLY = [
    ("--intrinsics", "intrinsics"),
    ("--depth-scale", "depth_scale"),
    ("--mask", "mask"),
    ("--camera-pose", "camera_pose"),
    ("--estimate", "estimate"),
]
#: How the summary names each estimate verified planning simulates on.
ESTIMATE_NAMES = {"solid": "observed solid", "symmetric": "symmetric completion"}
#: --starts with --object when not given (with --frame: plan_from_frame's default).
MESH_STARTS = 8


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
    source = ap.add_mutually_exclusive_group(required=True)
    source.add_argument("--object", type=Path, help="mesh file of the object to grasp")
    source.add_argument("--frame", type=Path, help="a depth frame (.npy metres or 16-bit .png) to grasp from")
    ap.add_argument("--model", type=Path, help="model file or training run (default: the shipped pretrained model)")
    ap.add_argument(
        "--starts",
        type=int,
        help=f"without --start: plan from N qualified grasps, keep the best predicted (default {MESH_STARTS} "
        f"with --object, {default_of(plan_from_frame, 'starts')} with --frame)",
    )
    ap.add_argument("--no-barrier", action="store_true", help="plan on the learned score alone")
    add_objective_options(ap)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True, help="result JSON")
    ap.add_argument("--picture", type=Path, help="PNG of the plan (with --object: the hand before and after)")
    add_verify_options(
        ap,
        None,
        "verified planning: simulate the K best distinct plans and return the best that held (with --frame: "
        f"on --estimate; default {default_of(plan_from_frame, 'verify_k')}, 0 for none)",
    )
    mesh = ap.add_argument_group("with --object")
    mesh.add_argument("--scale", type=float, default=1.0, help="scale the mesh by this (default %(default)s)")
    mesh.add_argument("--start", type=Path, help="JSON with 'pose_object', 'pose_camera' or 'g'")
    mesh.add_argument("--depth", type=Path, help="a (H, W) depth image .npy (with --camera); default: render it")
    mesh.add_argument("--camera", type=Path, help="camera JSON (Camera.to_dict()) for --depth")
    mesh.add_argument(
        "--orientation-seed",
        type=int,
        help="render the object in a random orientation from this seed (default: as in the file)",
    )
    mesh.add_argument(
        "--simulate", action="store_true", help="simulate the planned grasp (label after 1 and after 10 shakes)"
    )
    mesh.add_argument(
        "--view", action="store_true", help="then serve the plan in the browser, as `grasp6d view OUT` (grasp6d[view])"
    )
    frame = ap.add_argument_group("with --frame")
    add_frame_options(frame)
    add_estimate_option(frame)
    return ap


def add_estimate_option(group) -> None:
    """--estimate: the object verified planning simulates on, estimated from the frame."""
    group.add_argument(
        "--estimate",
        choices=ESTIMATES,
        help="verify on the observed solid (conservative: it holds the object's shadow) or on its symmetric "
        f"completion (default {default_of(plan_from_frame, 'estimate')})",
    )


def add_frame_options(group) -> None:
    """--intrinsics, --depth-scale, --mask and --camera-pose: the frame's camera and what is known of it."""
    group.add_argument(
        "--intrinsics",
        nargs="+",
        metavar="INTRINSICS",
        help="the depth stream's pinhole intrinsics in pixels: a JSON file with fx, fy, cx, cy, or the four "
        "numbers FX FY CX CY",
    )
    group.add_argument(
        "--depth-scale",
        type=float,
        default=default_of(load_depth, "depth_scale"),
        help="metres per unit of a 16-bit PNG or integer .npy (default %(default)s: millimetres; float .npy: "
        "metres, unscaled)",
    )
    group.add_argument(
        "--mask", type=Path, help="the object's pixels: a PNG or .npy of the frame's size, nonzero = object"
    )
    group.add_argument(
        "--camera-pose",
        type=Path,
        help="the camera in the world: a JSON with a 4x4 'camera_pose', or a .npy 4x4; adds pose_world",
    )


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


def mixed_options(ap: argparse.ArgumentParser, a: argparse.Namespace) -> str | None:
    """What is wrong with options of the other input given (None when nothing is)."""
    other, needs, used = (
        (MESH_ONLY, "--object", "--frame") if a.frame is not None else (FRAME_ONLY, "--frame", "--object")
    )
    given = [flag for flag, dest in other if getattr(a, dest) != ap.get_default(dest)]
    if given:
        return f"options of {needs} only, not of {used}: {', '.join(given)}"
    if a.frame is not None and a.intrinsics is None:
        return (
            "--frame needs the depth stream's --intrinsics: a JSON file with fx, fy, cx, cy (pixels) or the "
            "four numbers FX FY CX CY"
        )
    return None


def main(argv=None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    wrong = mixed_options(ap, a)
    if wrong:
        return fail("plan", ValueError(wrong))
    return plan_frame(a) if a.frame is not None else plan_mesh(a)


def plan_mesh(a: argparse.Namespace) -> int:
    """`grasp6d plan --object MESH`: plans on the mesh's depth image, writes and prints the result."""
    try:
        planner = make_planner(a)
        hand = planner.hand
        if a.start is not None:
            results = [planner.plan(start_from_json(a.start, planner))]
        else:
            starts = sample_qualified(hand, planner.obj, MESH_STARTS if a.starts is None else a.starts, seed=a.seed)
            results = planner.plan_many(encode(planner.object_in_camera @ starts))
        checked = verify(planner, results, a.verify, a.verify_shakes, a.seed) if a.verify is not None else None
    except (ValueError, FileNotFoundError) as e:
        return fail("plan", e)
    best = checked.result if checked is not None else planner.best(results)
    out = best.to_dict()
    out.update(plan_view_record(planner, a.object, a.scale, a.out, a.seed))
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
    if a.view:
        from .view import main as view  # cost: viser and the 3-D scene, only with --view

        return view([str(a.out)])
    return 0


def frame_intrinsics(values: list[str], shape: tuple[int, int]) -> Intrinsics:
    """The Intrinsics of --intrinsics (a JSON file, or FX FY CX CY) for an (H, W) image."""
    H, W = shape
    if len(values) == 4:
        try:
            fx, fy, cx, cy = (float(v) for v in values)
        except ValueError:
            raise ValueError(f"--intrinsics FX FY CX CY takes four numbers (pixels), got {' '.join(values)}") from None
        return Intrinsics(fx, fy, cx, cy, W, H)
    if len(values) != 1:
        raise ValueError(f"--intrinsics takes a JSON file or four numbers FX FY CX CY, got {len(values)} values")
    path = Path(values[0])
    if not path.is_file():
        raise FileNotFoundError(f"no intrinsics file at {path} (--intrinsics takes a JSON file or FX FY CX CY)")
    d = json.loads(path.read_text())
    keys, optional = {"fx", "fy", "cx", "cy"}, {"width", "height"}
    if not isinstance(d, dict) or keys - set(d) or set(d) - keys - optional:
        raise ValueError(f"{path}: intrinsics JSON needs the keys fx, fy, cx, cy (and optionally width, height)")
    if d.get("width", W) != W or d.get("height", H) != H:
        raise ValueError(
            f"{path}: the intrinsics are for {d.get('width')} x {d.get('height')} pixels but the depth frame is "
            f"{W} x {H}: pass the intrinsics of the depth stream, at its resolution"
        )
    return Intrinsics(d["fx"], d["fy"], d["cx"], d["cy"], W, H)


def load_mask(path: Path) -> np.ndarray:
    """The object's pixels (H, W) bool of a PNG or .npy (nonzero = object)."""
    path = Path(path)
    if path.suffix.lower() == ".npy":
        m = np.load(path, allow_pickle=False)
    elif path.suffix.lower() == ".png":
        with Image.open(path) as im:
            m = np.array(im if im.mode in ("1", "L", "I", "F") or im.mode.startswith("I;16") else im.convert("L"))
    else:
        raise ValueError(f"{path}: a mask must be a .png or .npy (nonzero = object)")
    if m.ndim != 2 or m.dtype.kind not in "biuf":
        raise ValueError(f"{path}: a mask must be one (H, W) image of numbers, got dtype {m.dtype}, shape {m.shape}")
    return m != 0


def load_camera_pose(path: Path) -> np.ndarray:
    """The camera's pose in the world (4, 4) of a JSON with 'camera_pose' or a .npy."""
    path = Path(path)
    if path.suffix.lower() == ".npy":
        return np.load(path, allow_pickle=False)
    d = json.loads(path.read_text())
    if not isinstance(d, dict) or "camera_pose" not in d:
        raise ValueError(f"{path}: a camera pose JSON needs 'camera_pose', the camera's 4x4 pose in the world")
    return np.asarray(d["camera_pose"], dtype=np.float64)


def plan_frame(a: argparse.Namespace) -> int:
    """`grasp6d plan --frame DEPTH`: plans from the depth frame alone, writes and prints the result."""
    try:
        depth = load_depth(a.frame, a.depth_scale)
        intrinsics = frame_intrinsics(a.intrinsics, depth.shape)
        mask = None if a.mask is None else load_mask(a.mask)
        camera_pose = None if a.camera_pose is None else load_camera_pose(a.camera_pose)
        model = load_model(a.model or default_model_path())
        fp = plan_from_frame(
            depth,
            intrinsics,
            model,
            mask=mask,
            camera_pose=camera_pose,
            starts=default_of(plan_from_frame, "starts") if a.starts is None else a.starts,
            verify_k=default_of(plan_from_frame, "verify_k") if a.verify is None else a.verify,
            seed=a.seed,
            config=plan_config(a, barrier=not a.no_barrier),
            estimate=a.estimate or default_of(plan_from_frame, "estimate"),
        )
    except (ValueError, OSError) as e:
        return fail("plan", e)
    write_json(a.out, {**fp.to_dict(), "intrinsics": intrinsics.to_dict()}, indent=1)
    print_frame_plan(fp)
    if a.picture:
        print(f"picture: {frame_plan_figure(fp, a.picture)}")
    print(f"result: {a.out}")
    return 0


def print_frame_plan(fp: FramePlan) -> None:
    """The frame plan's summary: P(robust), where the hand is, the timings, the verification."""
    seg = fp.observation.segmentation
    x, y, z = 1000 * fp.pose_camera[:3, 3]
    print(
        f"planned from the frame (the object's {seg.pixels:,} pixels): P(robust) {fp.probability:.3f}, "
        f"the hand at ({x:.1f}, {y:.1f}, {z:.1f}) mm in the camera frame"
    )
    if fp.pose_world is not None:
        x, y, z = 1000 * fp.pose_world[:3, 3]
        print(f"  and at ({x:.1f}, {y:.1f}, {z:.1f}) mm in the world")
    print("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in fp.seconds.items()))
    if fp.verified is not None:
        v = fp.verified
        held = "held" if v.held else "none held; kept the one that lasted longest"
        print(
            f"verified on the {ESTIMATE_NAMES[fp.estimate]}: {len(v.tried)} plans simulated ({', '.join(v.labels)}): {held}"
        )
