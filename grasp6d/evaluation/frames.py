"""What each difference between a depth frame and a training image costs the classifier, one at a
time (`grasp6d evaluate frames`).

Training images show the whole object, noiseless, from straight above, centred on its centre of
mass. A frame (`grasp6d.observation.synthetic.table_frame`) is seen from a tilt, so its observed
solid re-rendered from above carries the occlusion's shadow; only the solid's centre of mass is
known, not the object's; the plane and the mask are found, not given; and the sensor is noisy.
The same grasps (simulated on the true mesh; robust against failed, loose ones left out as in
Table I; only those whose open hand is above the table in the frame's scene; balanced per frame)
are scored on five images of each frame, each differing from the one before by one effect:

    paper         the true mesh resting as in the frame, centred on its true centre of mass
    occlusion     the observed solid (noiseless frame, true mask and plane) in the true object frame
    centre        the same solid in its own object frame, centred on its own centre of mass
    segmentation  the plane and the mask found by `segment` on the noiseless frame
    noise         the same on the noisy frame: `plan_from_frame`'s pipeline

The resting orientation is the true object frame's rotation in the true table's plane frame (z up,
x the camera's x projected on the table: `observed.plane_frame`, the axes of every observation's
object frame), so that `occlusion` differs from `paper` by the solid alone and `centre` from
`occlusion` by the centre alone.

A frame whose segmentation or solid fails is left out of every condition, and named, so that
every condition scores the same pairs.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from .. import _core
from .._internal import seeds
from ..dataset.splits import balance
from ..geometry.depth import Camera, object_in_camera, render_depth
from ..geometry.hand import core_hand
from ..geometry.sampling import sample_qualified
from ..labels import FAILED, LABEL_NAMES, ROBUST, ROBUST_CLASS
from ..model.measure import _bootstrap_ci, binary_metrics, per_object
from ..model.network import MixinCNN
from ..observation.frame import Frame
from ..observation.observed import Observation, observe, plane_frame
from ..observation.segment import Plane, segment
from ..observation.synthetic import SensorModel, SyntheticFrame, table_frame
from ..poses import encode
from ..simulation import robust_after_shakes

CONDITIONS = ("paper", "occlusion", "centre", "segmentation", "noise")
#: what each condition adds to the one before it
ADDS = {
    "paper": "the training protocol: the true mesh, complete, from above, on its centre of mass",
    "occlusion": "the tilt's occlusion: the observed solid (true mask and plane, no noise), on the true centre",
    "centre": "the estimated centre: the solid seen from above its estimated centre of mass, in its own frame",
    "segmentation": "the found plane and mask (segment) instead of the true ones",
    "noise": "the sensor's noise: the full pipeline of plan_from_frame",
}
#: the conditions whose object frame is an observation's (a centre-of-mass estimate)
ESTIMATED = ("centre", "segmentation", "noise")
#: bootstrap draws of the intervals
BOOT = 1000
#: qualified grasps sampled per object at most, as a multiple of the grasps simulated
MAX_CANDIDATES = 64


@dataclass
class FrameViews:
    """The five images (H, W) float32 of one frame; for each, the true object frame in that
    image's camera frame (a grasp P of the object frame is ``object_in_image[c] @ P`` there);
    for the estimated frames, the solid's centre of mass and the visible centroid minus the true
    centre of mass, in the table frame (m); the camera's tilt from straight down (degrees)."""

    images: dict[str, np.ndarray]
    object_in_image: dict[str, np.ndarray]
    com_error: dict[str, np.ndarray]
    centroid_error: dict[str, np.ndarray]
    tilt_deg: float


def true_plane(sf: SyntheticFrame) -> Plane:
    """The table of a synthetic frame as a `Plane` in its camera frame (normal toward the camera)."""
    n, origin = sf.table_in_camera[:3, 2], sf.table_in_camera[:3, 3]
    return Plane(n / np.linalg.norm(n), float(-n @ origin))


def observation(frame: Frame, seed: int, mask: np.ndarray | None = None, plane: Plane | None = None) -> Observation:
    """The observed solid of a frame: with the given mask and plane, or with those `segment` finds."""
    if mask is not None:
        frame = dataclasses.replace(frame, mask=mask)
    return observe(frame, segment(frame, seed=seed, plane=plane))


def frame_views(
    obj, clean: SyntheticFrame, noisy: SyntheticFrame, camera: Camera, seed: int = 0, threads=None
) -> FrameViews:
    """The five images of a scene seen noiselessly (`clean`) and noisily (`noisy`; the same scene).
    Raises FrameError when a segmentation or a solid fails."""
    C = clean.object_in_camera
    table_R = np.linalg.inv(clean.table_in_camera)[:3, :3]  # camera-frame vectors into the table frame
    plane = true_plane(clean)
    rest = np.eye(4)
    rest[:3, :3] = plane_frame(plane).T @ C[:3, :3]  # the resting orientation, z up, the observations' yaw
    on_true = object_in_camera(rest[None], camera)[0]
    truth = observation(clean.frame, seed, clean.true_mask, plane)
    placed = rest @ np.linalg.inv(C) @ truth.object_in_camera  # the solid in the true object frame, resting
    images = {
        "paper": render_depth(obj, rest[None], camera, threads)[0],
        "occlusion": render_depth(truth.obj, placed[None], camera, threads)[0],
    }
    where = {"paper": on_true, "occlusion": on_true}
    estimated = {
        "centre": truth,
        "segmentation": observation(clean.frame, seed),
        "noise": observation(noisy.frame, seed),
    }
    com, centroid = {}, {}
    for c, obs in estimated.items():
        # Observation.model_view: the solid seen from above its estimated centre of mass
        images[c] = render_depth(obs.obj, obs.view_pose[None], camera, threads)[0]
        where[c] = object_in_camera(obs.view_pose[None], camera)[0] @ np.linalg.inv(obs.object_in_camera) @ C
        centre = obs.object_in_camera[:3, :3] @ obs.centre + obs.object_in_camera[:3, 3]
        com[c] = table_R @ (centre - C[:3, 3])
        centroid[c] = table_R @ (obs.segmentation.centroid - C[:3, 3])
    tilt = float(np.degrees(np.arccos(np.clip(-clean.table_in_camera[2, 2], -1.0, 1.0))))
    return FrameViews(images, where, com, centroid, tilt)


def image_difference(a: np.ndarray, b: np.ndarray, background: float) -> dict:
    """How two of the model's images differ: the mean |a - b| (mm) over the pixels the object
    covers in either (a pixel covered in one only counts its distance to the background) and in
    both, and the overlap (intersection over union) of the covered pixels."""
    ca, cb = a < background, b < background
    either, both = ca | cb, ca & cb
    d = np.abs(a.astype(np.float64) - b)
    return {
        "mean_mm": 1000 * float(d[either].mean()) if either.any() else 0.0,
        "mean_both_mm": 1000 * float(d[both].mean()) if both.any() else None,
        "iou": float(both.sum() / either.sum()) if either.any() else 1.0,
    }


def robust_probability(model: MixinCNN, image: np.ndarray, T: np.ndarray) -> np.ndarray:
    """P(robust) (float32) of hand poses T (n, 4, 4) in the camera frame of one image (H, W)."""
    with torch.no_grad():
        feats = model.features(torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32))[None, None])
        pose = torch.from_numpy(encode(T, model.config.encoding).astype(np.float32))
        return torch.softmax(model.head(feats, pose), 1)[:, ROBUST_CLASS].float().numpy()


def clear_grasps(hand, obj, table_from_object: list[np.ndarray], n: int, seed: int, threads=None) -> np.ndarray:
    """Qualified grasps (m, 4, 4) of `obj` clear of the table: for each frame (the object frame in
    its table frame), its first ceil(n / frames) grasps whose open hand is above the table. The
    candidates are sampled in growing batches, up to `MAX_CANDIDATES` times n (most grasps from the
    side and below reach under the table)."""
    quota = -(-n // len(table_from_object))
    count = 4 * n
    while True:
        cand = sample_qualified(hand, obj, count, seed=seed, threads=threads)
        clear = np.stack([above_table(hand, T @ cand, threads) for T in table_from_object])
        if (clear.sum(axis=1) >= quota).all() or count >= MAX_CANDIDATES * n or len(cand) < count:
            break
        count *= 4
    take = np.zeros(len(cand), bool)
    for row in clear:
        take[np.flatnonzero(row)[:quota]] = True
    return cand[take]


def labels_of(hand, obj, P: np.ndarray, seed: int, threads=None) -> np.ndarray:
    """The label codes (LABEL_NAMES) of grasps P (object frame) after the shakes."""
    if not len(P):
        return np.zeros(0, np.int64)
    sim = robust_after_shakes(hand, obj, P, seed=seed, threads=threads)
    return np.array([LABEL_NAMES.index(x) for x in sim["label"]], dtype=np.int64)


def above_table(hand, poses_table: np.ndarray, threads=None) -> np.ndarray:
    """(n,) bool: the hand poses (n, 4, 4) of a table frame (z up, the table z = 0) whose open
    hand is above the table."""
    if not len(poses_table):
        return np.zeros(0, bool)
    d = _core.plane_distance(core_hand(hand), np.ascontiguousarray(poses_table), (0.0, 0.0, 1.0), 0.0, threads=threads)
    return d["distance"] > 0


def table_from_object(sf: SyntheticFrame) -> np.ndarray:
    """The true object frame in the table frame of a synthetic frame (4, 4)."""
    return np.linalg.inv(sf.table_in_camera) @ sf.object_in_camera


def _frame_record(views: FrameViews, camera: Camera) -> dict:
    """A frame's image differences from `paper` and its centre errors (mm, table frame)."""
    rec: dict = {"tilt_deg": views.tilt_deg, "image": {}, "com_error_mm": {}, "centroid_error_mm": {}}
    for c in CONDITIONS[1:]:
        rec["image"][c] = image_difference(views.images["paper"], views.images[c], camera.background)
    for c in ESTIMATED:
        rec["com_error_mm"][c] = (1000 * views.com_error[c]).tolist()
        rec["centroid_error_mm"][c] = (1000 * views.centroid_error[c]).tolist()
    return rec


def _score_frame(model, views: FrameViews, P: np.ndarray) -> dict[str, np.ndarray]:
    """Each condition's P(robust) of grasps P (object frame)."""
    return {c: robust_probability(model, views.images[c], views.object_in_image[c] @ P) for c in CONDITIONS}


def evaluate_frame_effects(
    model: MixinCNN,
    objects,
    frames_per_object: int = 4,
    grasps_per_object: int = 200,
    seed: int = 0,
    progress: bool = True,
    tilt_deg=(0.0, 30.0),
    distance=(0.5, 0.9),
    threads: int | None = None,
) -> dict:
    """The study (see the module): per condition the accuracy, recall, specificity, pairs and 95 %
    intervals, the change from the condition before, the image difference from `paper` and the
    centre-of-mass error. Frame f of object i is ``table_frame(obj, seed, i * frames_per_object +
    f)``, seen from `distance` (m) and `tilt_deg`; `grasps_per_object` grasps (about: see
    `clear_grasps`) are simulated per object; its draws come from stream "frame-effects"."""
    hand = model.config.the_hand()
    assert model.config.camera is not None  # set by ModelConfig.__post_init__
    camera = Camera.from_dict(model.config.camera)
    names = _unique([o.name for o in objects])
    cols: dict = {"p": {c: [] for c in CONDITIONS}, "y": [], "frame": [], "object": []}
    frames, skipped, counts = [], [], dict.fromkeys(LABEL_NAMES, 0)
    model.eval()
    for i, obj in enumerate(tqdm(objects, desc="frame effects", unit="obj", disable=not progress)):
        seen = []
        for f in range(frames_per_object):
            index = i * frames_per_object + f
            try:  # a FrameError of the segmentation or the solid, a ValueError of the stable poses
                clean = table_frame(obj, seed, index, sensor=SensorModel.none(), distance=distance, tilt_deg=tilt_deg)
                noisy = table_frame(obj, seed, index, distance=distance, tilt_deg=tilt_deg)
                seen.append((index, clean, frame_views(obj, clean, noisy, camera, seed, threads)))
            except ValueError as e:
                skipped.append({"object": names[i], "frame": index, "reason": str(e)})
        if not seen:
            continue
        rng = seeds.rng(seed, "frame-effects", i)
        sample_seed, shake_seed = (int(x) for x in rng.integers(0, 2**62, size=2))
        P = clear_grasps(hand, obj, [table_from_object(c) for _, c, _ in seen], grasps_per_object, sample_seed, threads)
        codes = labels_of(hand, obj, P, shake_seed, threads)
        for k, n in enumerate(np.bincount(codes, minlength=len(LABEL_NAMES))):
            counts[LABEL_NAMES[k]] += int(n)
        for index, clean, views in seen:
            clear = np.flatnonzero(above_table(hand, table_from_object(clean) @ P, threads))
            keep = np.array(balance(rng, codes, clear, ROBUST, FAILED), dtype=np.int64)
            rec = {"object": names[i], "frame": index, "stable_pose": clean.stable_pose, "clear": len(clear)}
            frames.append(rec | {"pairs": len(keep)} | _frame_record(views, camera))
            if not len(keep):
                continue
            for c, p in _score_frame(model, views, P[keep]).items():
                cols["p"][c].append(p)
            cols["y"].append((codes[keep] == ROBUST).astype(np.int64))
            cols["frame"].append(np.full(len(keep), len(frames) - 1))
            cols["object"].append(np.full(len(keep), i))
    settings = {
        "objects": len(objects),
        "object_names": names,
        "frames_per_object": frames_per_object,
        "grasps_per_object": grasps_per_object,
        "seed": seed,
        "tilt_deg": [float(t) for t in tilt_deg],
        "distance": [float(d) for d in distance],
        "labels": counts,
    }
    return settings | _summary(cols, frames, skipped, names, seed)


def _unique(names: list[str]) -> list[str]:
    """The names, each repeated one suffixed with its index (`per_object` keys by name)."""
    if len(set(names)) == len(names):
        return names
    return [f"{n}#{i}" for i, n in enumerate(names)]


def _summary(cols: dict, frames: list[dict], skipped: list[dict], names: list[str], seed: int) -> dict:
    """Each condition's metrics (see `evaluate_frame_effects`) from the scored pairs and frames."""
    cat = {k: np.concatenate(cols[k]) if cols[k] else np.zeros(0, np.int64) for k in ("y", "frame", "object")}
    y, objects = cat["y"], cat["object"]
    out: dict = {"frames": len(frames), "frames_skipped": skipped, "conditions": {}, "adds": ADDS}
    previous = None
    for c in CONDITIONS:
        p = np.concatenate(cols["p"][c]) if cols["p"][c] else np.zeros(0, np.float32)
        m = _metrics(p, y, cat["frame"], objects, seed)
        correct = ((p >= 0.5) == y.astype(bool)).astype(np.float64)
        if previous is not None and len(y):
            m["change"] = float((correct - previous[0]).mean())
            m["change_ci95_objects"] = (
                _bootstrap_ci(correct - previous[0], objects, seed, BOOT) if len(np.unique(objects)) >= 2 else None
            )
            m["p_change"] = float(np.abs(p.astype(np.float64) - previous[1]).mean())
        previous = (correct, p.astype(np.float64))
        if len(y):
            m["by_object"] = per_object(p, y, objects, names)
        m |= _frame_means(frames, c)
        out["conditions"][c] = m
    out["frame_list"] = frames
    return out


def _metrics(p: np.ndarray, y: np.ndarray, frame: np.ndarray, objects: np.ndarray, seed: int) -> dict:
    """Accuracy, recall of robust, specificity and the intervals of one condition's pairs."""
    m = binary_metrics(p, y, frame, objects, seed=seed, boot=BOOT)
    if not m["n"]:
        return {"pairs": 0, "accuracy": None}
    cm = m["confusion"]
    return {
        "pairs": m["n"],
        "objects": m["objects"],
        "frames": m["groups"],
        "accuracy": m["accuracy"],
        "accuracy_ci95_objects": m["accuracy_ci95_objects"],
        "accuracy_ci95_frames": m["accuracy_ci95"],
        "recall": m["recall"],
        "specificity": cm["tn"] / (cm["tn"] + cm["fp"]) if cm["tn"] + cm["fp"] else None,
        "precision": m["precision"],
        "roc_auc": m["roc_auc"],
        "ece": m["ece"],
        "mean_predicted": m["mean_predicted"],
        "confusion": cm,
    }


def _frame_means(frames: list[dict], c: str) -> dict:
    """The condition's mean image difference from `paper` and mean centre errors over the frames."""
    if not frames:
        return {}
    out: dict = {}
    if c != "paper":
        for k in ("mean_mm", "mean_both_mm", "iou"):
            v = [f["image"][c][k] for f in frames if f["image"][c][k] is not None]
            out[f"image_{k}"] = float(np.mean(v)) if v else None
    if c in ESTIMATED:
        for key in ("com_error_mm", "centroid_error_mm"):
            e = np.array([f[key][c] for f in frames])
            out[key] = float(np.linalg.norm(e, axis=1).mean())
            out[f"{key}_horizontal"] = float(np.linalg.norm(e[:, :2], axis=1).mean())
            out[f"{key}_vertical"] = float(e[:, 2].mean())  # signed: + the estimate above the truth
    return out


def _cell(v, fmt: str, scale: float = 1.0) -> str:
    return "n/a" if v is None else format(scale * v, fmt)


def table_text(res: dict) -> str:
    """The study as a table: one line per condition, each adding one effect to the one before."""
    cond = res["conditions"]
    lines = [
        f"frame effects: {res['frames']} frames of {res['objects']} objects ({len(res['frames_skipped'])} frames left "
        f"out), {cond['paper'].get('pairs', 0)} pairs in every condition; camera {res['distance'][0]:g}-"
        f"{res['distance'][1]:g} m, tilt {res['tilt_deg'][0]:g}-{res['tilt_deg'][1]:g} deg",
        f"{'condition':<14}{'accuracy % (95% CI)':>21}{'change (95% CI)':>22}{'|dP|':>7}{'recall':>8}{'spec.':>7}"
        f"{'AUC':>7}{'image mm (both; IoU)':>23}{'COM mm (horiz/vert)':>22}",
    ]
    for c in CONDITIONS:
        m = cond[c]
        if not m.get("pairs"):
            lines.append(f"{c:<14}{'n/a':>21}")
            continue
        ci = m["accuracy_ci95_objects"] or m["accuracy_ci95_frames"]
        acc = f"{100 * m['accuracy']:.1f} ({100 * ci[0]:.1f}-{100 * ci[1]:.1f})"
        ch = dp = img = com = ""
        if "change" in m:
            cci = m["change_ci95_objects"]
            ch = f"{100 * m['change']:+.1f}" + (f" ({100 * cci[0]:+.1f}, {100 * cci[1]:+.1f})" if cci else "")
            dp = f"{m['p_change']:.3f}"
        if m.get("image_mean_mm") is not None:
            img = f"{m['image_mean_mm']:.1f} ({_cell(m['image_mean_both_mm'], '.1f')}; {m['image_iou']:.2f})"
        if "com_error_mm" in m:
            com = f"{m['com_error_mm']:.1f} ({m['com_error_mm_horizontal']:.1f}/{m['com_error_mm_vertical']:+.1f})"
        lines.append(
            f"{c:<14}{acc:>21}{ch:>22}{dp:>7}{_cell(m['recall'], '.1f', 100):>8}{_cell(m['specificity'], '.1f', 100):>7}"
            f"{_cell(m['roc_auc'], '.3f'):>7}{img:>23}{com:>22}"
        )
    lines.append("each condition adds one effect to the one above it:")
    lines += [f"  {c:<13} {res['adds'][c]}" for c in CONDITIONS]
    lines += [
        "95 % intervals: bootstrap over objects (over frames with one object); change: accuracy minus the line above",
        "on the same pairs; |dP|: mean |P(robust) - the line above's|; image: mean |difference| from paper over the",
        "pixels covered in either (in both), IoU of the covered pixels; COM: the solid's centre of mass from the true",
        "one, mm (vertical signed, + above)",
    ]
    return "\n".join(lines)
