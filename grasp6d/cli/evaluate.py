"""`grasp6d evaluate classifier`, `grasp6d evaluate planner`, `grasp6d evaluate ceiling` and
`grasp6d evaluate frames`: the paper's Table I and its planning study, beside its numbers, the
ceiling of the labels, and what planning from a depth frame costs the classifier."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

from .._internal.io import write_json
from ..dataset.reader import DatasetFolder
from ..evaluation import ceiling as ceiling_study
from ..evaluation import classifier as table_i
from ..evaluation import frames as frame_study
from ..evaluation.ceiling import CEILING_REPEATS, ceiling_text, label_ceiling, majority_text, table_i_against_majority
from ..evaluation.observed_study import evaluate_observed, observed_text
from ..evaluation.planner_study import evaluate_planner, table_text
from ..model.files import default_model_path, load_model, model_path
from ..model.measure import label_mix
from ..objects.sources import discover, load_objects
from ..observation.synthetic import SensorModel
from ..planning import VERIFY_K
from .options import add_repeat_options, default_of, fail, parser, repeats_of
from .plan import add_estimate_option, add_objective_options, add_verify_options, plan_config

CLASSIFIER = """`grasp6d evaluate classifier --model RUN --data DIR`: the paper's Table I (IV.A).

Prints the 2x2 accuracy on seen objects (image split train/test x grasp split train/test) and the
accuracy on unseen objects beside the paper's, with precision and recall of the robust class, ROC
AUC and expected calibration error, and writes a calibration figure (PNG).

A part is every (image, grasp) pair of its objects (balanced robust against failed grasps, as in
training). `--images` images are drawn at random from the part's images and each is paired with
every grasp of its object in the part, so the figures estimate the part's accuracy without bias
(`--grasps-per-image N` caps the grasps, drawn at random: cheaper, but it weighs down the objects
with more than N grasps in the part). 95 % intervals: a bootstrap over the part's objects
and over the drawn images. The splits are the ones training recorded (RUN/splits.json); on data
other than its training data every eligible object counts as unseen.
"""

PLANNER = """`grasp6d evaluate planner --objects SRC`: the paper's planning study (IV.B).

Problems: robust grasps on unseen objects, the hand pulled back along its approach axis and its
orientation perturbed, kept only if still qualified; the object seen in a random orientation.
Each problem is optimised with BFGS and the result simulated: the fraction robust under one shake
and under ten. Also: the same problems without the barrier, the starts themselves, uniform random
poses, and the full pipeline from random qualified starts (the best predicted kept). An object
that cannot be loaded (a broken mesh, a size in the wrong units) is left out and named, on stderr
and in the JSON's `skipped_objects`.
"""


def _classifier_parser() -> argparse.ArgumentParser:
    ap = parser("evaluate classifier", CLASSIFIER)
    ap.add_argument("--model", required=True, type=Path, help="a run folder of `grasp6d train` or a .safetensors model")
    ap.add_argument("--data", required=True, type=Path, help="dataset folder")
    ap.add_argument("--json", type=Path, help="write the results as JSON")
    ap.add_argument("--figure", type=Path, help="calibration PNG (default: beside --json, or ./calibration.png)")
    defaults = {k: default_of(table_i.evaluate_classifier, k) for k in ("images", "grasps_per_image", "batch")}
    ap.add_argument(
        "--images", type=int, default=defaults["images"], help="images drawn per part (0: all; default %(default)s)"
    )
    ap.add_argument(
        "--grasps-per-image",
        type=int,
        default=defaults["grasps_per_image"],
        help="grasps paired with each image at most (default 0: all, which counts every pair alike)",
    )
    ap.add_argument("--batch", type=int, default=defaults["batch"], help="images per forward pass")
    ap.add_argument(
        "--mix-images",
        type=int,
        default=default_of(label_mix, "images"),
        help=f"images of each unseen object (at most {default_of(label_mix, 'max_objects')} objects, drawn) "
        "paired with its every robust, loose and failed grasp, for the labels' mix at the top of the score (0: off; default %(default)s)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--threads", type=int, help="torch threads (default: all cores)")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def _open(model: Path, data_dir: Path, device: str = "cpu"):
    """The model file, the model and the dataset, checked against each other."""
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(f"--device {device} asked for, but torch sees no CUDA GPU")
    path = model_path(model)
    the_model = load_model(path, device=device)
    data = DatasetFolder(data_dir)
    if len(data) == 0:
        raise ValueError(f"dataset {data_dir} has no objects")
    c = the_model.config
    if (data.camera.height, data.camera.width) != (c.image_height, c.image_width):
        raise ValueError(
            f"the model takes {c.image_height}x{c.image_width} images; {data_dir} has "
            f"{data.camera.height}x{data.camera.width}"
        )
    if c.camera and c.camera != data.camera.to_dict():
        print(f"warning: {data_dir} was rendered with another camera than the model's training data", file=sys.stderr)
    return path, the_model, data


def classifier(argv=None) -> int:
    a = _classifier_parser().parse_args(argv)
    torch.set_num_threads(a.threads or torch.get_num_threads())
    try:
        path, model, data = _open(a.model, a.data, a.device)
        splits, mode = table_i.classifier_splits(a.model, model, data)
        parts = table_i.evaluate_classifier(
            model,
            data,
            splits,
            a.images,
            a.grasps_per_image,
            a.batch,
            a.seed,
            a.device,
            progress=not a.no_progress,
            image_swap=True,
        )
        mix = label_mix(model, data, splits.unseen, a.mix_images, a.seed, a.device) if a.mix_images > 0 else None
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        return fail("evaluate classifier", e)
    if not any(m.get("n") for m in parts.values()):
        return fail("evaluate classifier", ValueError(f"no balanced robust/failed pairs to evaluate in {a.data}"))
    print(table_i.table_i_text(parts, mode))
    if mix is not None:
        print(table_i.label_mix_text(mix))
    fig = a.figure or (a.json.with_suffix(".calibration.png") if a.json else Path("calibration.png"))
    table_i.calibration_figure(parts, fig, title=f"{path.parent.name}/{path.name} on {a.data.name}")
    print(f"calibration figure -> {fig}")
    if a.json:
        settings = {"images_per_part": a.images, "grasps_per_image": a.grasps_per_image, "seed": a.seed}
        res = table_i.evaluation_record(parts, mode, path, data, a.data, fig, a.json, **settings)
        if mix is not None:
            res["label_mix"] = mix
        write_json(a.json, res, indent=1)
    return 0


def planner(argv=None) -> int:
    ap = parser("evaluate planner", PLANNER)
    ap.add_argument("--model", type=Path, help="model file or run (default: the shipped model)")
    ap.add_argument("--objects", required=True, help="object source of UNSEEN objects (see grasp6d generate --objects)")
    ap.add_argument("--scale", type=float, help="object scale (as grasp6d generate --scale)")
    ap.add_argument("--problems", type=int, default=default_of(evaluate_planner, "problems"))
    ap.add_argument(
        "--random-starts",
        type=int,
        default=default_of(evaluate_planner, "random_starts"),
        help="starts of the full pipeline per problem",
    )
    add_verify_options(
        ap,
        default_of(evaluate_planner, "verify_k"),
        "verified planning's plans simulated per problem (default %(default)s; 0: no verified row)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figures", type=Path, help="folder for before/after pictures (Fig. 8)")
    add_objective_options(ap)
    ap.add_argument(
        "--observed",
        action="store_true",
        help="plan from synthetic depth frames of each object on a table (no mesh), beside the mesh-aware planner",
    )
    ap.add_argument("--noiseless", action="store_true", help="with --observed: frames without sensor noise")
    add_estimate_option(ap.add_argument_group("with --observed"))
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if not a.observed and a.estimate is not None:
        return fail("evaluate planner", ValueError("--estimate is an option of --observed only"))
    if a.observed and a.verify is not None and a.verify < 1:
        return fail(
            "evaluate planner", ValueError(f"--observed reports verified plans: give --verify K >= 1, not {a.verify}")
        )
    try:
        model = load_model(a.model or default_model_path())
        objects, skipped = load_objects(discover(a.objects, a.scale))
        for name, reason in skipped.items():
            print(f"evaluate planner: left out {name}: {reason}", file=sys.stderr)
        if a.observed:
            return _observed_study(a, model, objects, skipped)
        config = plan_config(a)
        res = evaluate_planner(
            model,
            objects,
            a.problems,
            a.seed,
            a.random_starts,
            a.figures,
            progress=not a.no_progress,
            config=config,
            verify_k=a.verify,
            verify_shakes=a.verify_shakes,
        )
    except (ValueError, FileNotFoundError) as e:
        return fail("evaluate planner", e)
    res["skipped_objects"] = skipped
    print(table_text(res))
    if a.json:
        write_json(a.json, res, indent=2)
    return 0


def _observed_study(a: argparse.Namespace, model, objects, skipped: dict) -> int:
    """`evaluate planner --observed`: the study from frames (`evaluation.observed_study`)."""
    verify_k = VERIFY_K if a.verify is None else a.verify  # refused below 1 by `main`
    sensor = SensorModel.none() if a.noiseless else SensorModel()
    res = evaluate_observed(
        model,
        objects,
        a.problems,
        a.seed,
        a.random_starts,
        progress=not a.no_progress,
        config=plan_config(a),
        verify_k=verify_k,
        verify_shakes=a.verify_shakes,
        sensor=sensor,
        estimate=a.estimate or default_of(evaluate_observed, "estimate"),
    )
    res["skipped_objects"] = skipped
    print(observed_text(res))
    if a.json:
        write_json(a.json, res, indent=2)
    return 0


def ceiling(argv=None) -> int:
    ap = parser("evaluate ceiling", ceiling_study.__doc__)
    ap.add_argument("--data", required=True, type=Path, help="dataset folder")
    ap.add_argument("--grasps", type=int, default=default_of(label_ceiling, "grasps"), help="grasps re-simulated")
    add_repeat_options(ap, CEILING_REPEATS)
    ap.add_argument(
        "--model",
        type=Path,
        help="also score this model (file or run) on Table I's parts against single-run and majority labels; "
        "then --grasps counts per part",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    try:
        if a.grasps < 1:
            raise ValueError("--grasps must be >= 1")
        repeats = repeats_of(a)
        if a.model is not None:
            path, model, data = _open(a.model, a.data)
            splits, mode = table_i.classifier_splits(a.model, model, data)
            res = table_i_against_majority(model, data, splits, a.grasps, repeats, a.seed, not a.no_progress) | {
                "mode": mode,
                "model": f"{path.resolve().parent.name}/{path.name}",
                "data": a.data.resolve().name,
            }
            text = majority_text(res)
        else:
            res = label_ceiling(DatasetFolder(a.data), a.grasps, repeats, a.seed, not a.no_progress)
            text = ceiling_text(res)
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        return fail("evaluate ceiling", e)
    print(text)
    if a.json:
        write_json(a.json, res, indent=None)
    return 0


def frames(argv=None) -> int:
    ap = parser("evaluate frames", frame_study.__doc__)
    ev = frame_study.evaluate_frame_effects
    ap.add_argument("--model", type=Path, help="model file or run (default: the shipped model)")
    ap.add_argument("--objects", required=True, help="object source (see grasp6d generate --objects)")
    ap.add_argument("--scale", type=float, help="object scale (as grasp6d generate --scale)")
    ap.add_argument(
        "--frames",
        type=int,
        default=default_of(ev, "frames_per_object"),
        help="frames per object (default %(default)s)",
    )
    ap.add_argument(
        "--grasps",
        type=int,
        default=default_of(ev, "grasps_per_object"),
        help="grasps simulated per object, shared out between its frames (default %(default)s)",
    )
    ap.add_argument(
        "--tilt",
        type=float,
        nargs=2,
        default=default_of(ev, "tilt_deg"),
        metavar=("LOW", "HIGH"),
        help="the camera's tilt from straight down, degrees (default %(default)s)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, help="threads of torch and the core (default: all cores)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if a.threads:
        torch.set_num_threads(a.threads)
    t0 = time.perf_counter()
    try:
        if a.frames < 1 or a.grasps < 1:
            raise ValueError("--frames and --grasps must be >= 1")
        path = model_path(a.model) if a.model else default_model_path()
        model = load_model(path)
        objects, skipped = load_objects(discover(a.objects, a.scale))
        for name, reason in skipped.items():
            print(f"evaluate frames: left out {name}: {reason}", file=sys.stderr)
        res = ev(
            model,
            objects,
            a.frames,
            a.grasps,
            a.seed,
            progress=not a.no_progress,
            tilt_deg=tuple(a.tilt),
            threads=a.threads,
        )
    except (ValueError, FileNotFoundError) as e:
        return fail("evaluate frames", e)
    res["model"] = f"{path.resolve().parent.name}/{path.name}"
    res["objects_source"] = a.objects
    res["skipped_objects"] = skipped
    res["seconds"] = time.perf_counter() - t0
    print(frame_study.table_text(res))
    if a.json:
        write_json(a.json, res, indent=1)
    return 0
