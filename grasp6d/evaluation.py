"""Evaluation beside the paper's numbers.

Classifier (paper IV.A, Table I): `grasp6d evaluate classifier --model RUN --data DIR [--json PATH]`
prints the 2x2 accuracy on seen objects (image split train/test x grasp split train/test) and the
accuracy on unseen objects next to the paper's 88.9 / 88.7 / 88.1 / 88.1 % and 83.3 %, with
precision and recall of the robust class, ROC AUC, expected calibration error, and writes a
calibration figure (PNG).

How a part is measured: a part is every (image, grasp) pair of its objects (balanced robust vs
failed grasps, as in training). `--images` images are drawn at random from the part's images (all
if fewer) and each is paired with its object's grasps of the part (at most `--grasps-per-image`,
drawn at random): every pair of the part then has the same chance to be counted, so the figures
estimate the part's accuracy without bias, and each image's convolutional features are computed
once (as the planner does). 95 % intervals: a bootstrap over the part's objects (the spread from
object to object, shown for parts with >= 5 objects) and over the drawn images (the sampling noise
of the evaluation itself).

The splits are the ones training recorded (``RUN/splits.json``), so unseen objects are truly
unseen. A model evaluated on data other than its training data (another manifest hash) has seen
none of its objects: then every eligible object counts as unseen and the seen cells are empty.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import torch

# ---------------------------------------------------------------------------------------------
# Classifier evaluation (Table I)

#: The paper's Table I and unseen-object accuracy (%).
PAPER_CLASSIFIER = {
    "train": 88.9,  # image train / grasp train
    "image_train/grasp_test": 88.7,
    "image_test/grasp_train": 88.1,
    "image_test/grasp_test": 88.1,
    "unseen": 83.3,
}
CLASSIFIER_PARTS = tuple(PAPER_CLASSIFIER)


def roc_auc(p: np.ndarray, y: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney U with tied scores counted half); NaN with one class."""
    from scipy.stats import rankdata

    y = np.asarray(y).astype(bool)
    n1, n0 = int(y.sum()), int((~y).sum())
    if n1 == 0 or n0 == 0:
        return float("nan")
    r = rankdata(np.asarray(p, dtype=np.float64))
    return float((r[y].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def calibration_bins(p: np.ndarray, y: np.ndarray, bins: int = 10) -> dict:
    """Reliability table over equal-width bins of P(robust): counts, mean prediction, observed rate,
    and the expected calibration error (count-weighted |observed - predicted|)."""
    p, y = np.asarray(p, dtype=np.float64), np.asarray(y).astype(np.float64)
    k = np.clip((p * bins).astype(int), 0, bins - 1)
    count = np.bincount(k, minlength=bins)
    mean_p = np.bincount(k, weights=p, minlength=bins) / np.maximum(count, 1)
    rate = np.bincount(k, weights=y, minlength=bins) / np.maximum(count, 1)
    ece = float((count * np.abs(rate - mean_p)).sum() / max(count.sum(), 1))
    return {
        "edges": np.linspace(0, 1, bins + 1).tolist(),
        "count": count.tolist(),
        "mean_predicted": mean_p.tolist(),
        "observed": rate.tolist(),
        "ece": ece,
    }


def _bootstrap_ci(correct: np.ndarray, groups: np.ndarray, seed: int, boot: int) -> list[float]:
    g = np.unique(groups, return_inverse=True)[1]
    per_c, per_n = np.bincount(g, weights=correct), np.bincount(g).astype(np.float64)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xB007]))
    draws = rng.integers(0, len(per_n), size=(boot, len(per_n)))
    return [float(x) for x in np.quantile(per_c[draws].sum(1) / per_n[draws].sum(1), [0.025, 0.975])]


def binary_metrics(
    p: np.ndarray,
    y: np.ndarray,
    groups: np.ndarray | None = None,
    objects: np.ndarray | None = None,
    seed: int = 0,
    boot: int = 500,
) -> dict:
    """Accuracy (threshold 0.5), precision and recall of the robust class, ROC AUC, calibration, and
    95 % bootstrap intervals of the accuracy over `groups` (images: the sampling noise of this
    evaluation) and over `objects` (the spread from object to object; with >= 2 objects)."""
    p, y = np.asarray(p, dtype=np.float64), np.asarray(y).astype(int)
    n = len(y)
    if n == 0:
        return {"n": 0}
    pred = (p >= 0.5).astype(int)
    tp, fp = int(((pred == 1) & (y == 1)).sum()), int(((pred == 1) & (y == 0)).sum())
    fn, tn = int(((pred == 0) & (y == 1)).sum()), int(((pred == 0) & (y == 0)).sum())
    correct = (pred == y).astype(np.float64)
    groups = np.arange(n) if groups is None else np.asarray(groups)
    n_obj = 0 if objects is None else len(np.unique(objects))
    cal = calibration_bins(p, y)
    return {
        "n": n,
        "groups": len(np.unique(groups)),
        "objects": n_obj,
        "robust_fraction": float(y.mean()),
        "accuracy": float(correct.mean()),
        "accuracy_ci95": _bootstrap_ci(correct, groups, seed, boot),
        "accuracy_ci95_objects": _bootstrap_ci(correct, np.asarray(objects), seed, boot) if n_obj >= 2 else None,
        "precision": tp / (tp + fp) if tp + fp else float("nan"),
        "recall": tp / (tp + fn) if tp + fn else float("nan"),
        "roc_auc": roc_auc(p, y),
        "ece": cal["ece"],
        "mean_predicted": float(p.mean()),
        "confusion": {"tp": tp, "fp": fp, "fn": fn, "tn": tn},
        "calibration": cal,
    }


def classifier_splits(model_path: str | Path | None, model, data) -> tuple[object, str]:
    """(Splits, mode) for evaluating `model` on `data`: the run's recorded splits when the data is the
    training data ("training splits"; read from the run folder of `model_path`, else recomputed
    from the split seed), else every eligible object unseen ("all objects unseen")."""
    from .dataset import FAILED, ROBUST, Splits, make_splits

    prov = model.config.provenance or {}
    folder = None
    if model_path is not None:
        p = Path(model_path)
        folder = p if p.is_dir() else p.parent
    min_robust = int(prov.get("min_robust", 10))
    if prov.get("data_hash") == data.manifest["config_hash"]:
        if folder is not None and (folder / "splits.json").is_file():
            return Splits.from_json((folder / "splits.json").read_text()), "training splits"
        return make_splits(
            data, seed=int(prov.get("split_seed", 0)), min_robust=min_robust
        ), "training splits (recomputed from the split seed)"
    from .dataset import balance

    robust, failed = data.label_code(ROBUST), data.label_code(FAILED)
    out = Splits(seed=0, min_robust=min_robust, seen=[], unseen=[])
    for i in range(len(data)):
        labels = data.labels(i)
        if int((labels == robust).sum()) < min_robust:
            continue
        rng = np.random.default_rng(np.random.SeedSequence([0, 2, i]))
        out.unseen.append(i)
        out.grasp_unseen[i] = balance(rng, labels, np.arange(len(labels)), robust, failed)
    return out, "all objects unseen (the model was trained on other data)"


def part_pairs(data, splits, part: str) -> tuple[list[tuple[int, int]], dict[int, np.ndarray]]:
    """The part's images [(object, image)] and grasps {object: grasp indices}."""
    from .dataset import PARTS

    objs, images, grasps = PARTS[part]
    pairs, gr = [], {}
    for i in getattr(splits, objs):
        g = np.asarray(getattr(splits, grasps).get(i, []), dtype=np.int64)
        if len(g) == 0:
            continue
        ims = getattr(splits, images)[i] if images else range(len(data.rotations(i)))
        pairs += [(i, int(j)) for j in ims]
        gr[i] = g
    return pairs, gr


def predict_part(
    model,
    data,
    splits,
    part: str,
    images: int = 500,
    grasps_per_image: int = 200,
    batch: int = 64,
    seed: int = 0,
    device: str | torch.device = "cpu",
    progress=None,
) -> dict:
    """P(robust), labels and image ids of the drawn pairs of one part (see the module docstring)."""
    import torch

    from .dataset import ROBUST
    from .poses import encode

    pairs, gr = part_pairs(data, splits, part)
    rng = np.random.default_rng(np.random.SeedSequence([seed, CLASSIFIER_PARTS.index(part), 0xC1A5]))
    if images and len(pairs) > images:
        pairs = [pairs[k] for k in np.sort(rng.choice(len(pairs), size=images, replace=False))]
    robust, enc = data.label_code(ROBUST), model.config.encoding
    probs, labels, groups, objects = [], [], [], []
    model.eval()
    with torch.no_grad():
        for b0 in range(0, len(pairs), batch):
            chunk = pairs[b0 : b0 + batch]
            depth = torch.from_numpy(np.stack([data.depth(i, j) for i, j in chunk]))[:, None].to(device)
            feats = model.features(depth)
            for k, (i, j) in enumerate(chunk):
                g = gr[i]
                if grasps_per_image and len(g) > grasps_per_image:
                    g = np.sort(rng.choice(g, size=grasps_per_image, replace=False))
                T = data.object_in_camera(i)[j] @ data.poses(i)[g]  # the grasps in image j's camera frame
                pose = torch.from_numpy(encode(T, enc).astype(np.float32)).to(device)
                p = torch.softmax(model.head(feats[k : k + 1], pose), 1)[:, 1]
                probs.append(p.float().cpu().numpy())
                labels.append((data.labels(i)[g] == robust).astype(np.int64))
                groups.append(np.full(len(g), b0 + k))
                objects.append(np.full(len(g), i))
            if progress is not None:
                progress(len(chunk))

    def cat(xs, dt):
        return np.concatenate(xs) if xs else np.zeros(0, dt)

    return {
        "p": cat(probs, np.float32),
        "y": cat(labels, np.int64),
        "group": cat(groups, np.int64),
        "object": cat(objects, np.int64),
        "images": len(pairs),
    }


def evaluate_classifier(
    model,
    data,
    splits,
    images: int = 500,
    grasps_per_image: int = 200,
    batch: int = 64,
    seed: int = 0,
    device: str = "cpu",
    progress: bool = False,
) -> dict:
    """Table I and the unseen-object accuracy for `model` on `data` with `splits`: {part: metrics}."""
    bar = None
    if progress:
        from tqdm import tqdm

        total = sum(min(len(part_pairs(data, splits, p)[0]), images or 10**18) for p in CLASSIFIER_PARTS)
        bar = tqdm(total=total, unit="img", desc="evaluate", dynamic_ncols=True)
    out = {}
    try:
        for part in CLASSIFIER_PARTS:
            r = predict_part(
                model, data, splits, part, images, grasps_per_image, batch, seed, device, bar.update if bar else None
            )
            m = binary_metrics(r["p"], r["y"], r["group"], r["object"], seed=seed)
            m["images"] = r["images"]
            m["paper_accuracy"] = PAPER_CLASSIFIER[part] / 100
            out[part] = m
    finally:
        if bar is not None:
            bar.close()
    return out


def _pct(m: dict) -> str:
    return f"{100 * m['accuracy']:5.1f}" if m.get("n") else "  n/a"


def table_i_text(parts: dict, mode: str = "") -> str:
    """The 2x2 table and the unseen line, this model beside the paper (the paper in brackets)."""
    P = PAPER_CLASSIFIER
    lines = [
        f"Table I: correct predictions on seen objects, % (paper in brackets){'  [' + mode + ']' if mode else ''}",
        f"{'':<24}{'grasp train':>18}{'grasp test':>18}",
        f"{'image train':<24}{_pct(parts['train']):>11} ({P['train']}){_pct(parts['image_train/grasp_test']):>11} ({P['image_train/grasp_test']})",
        f"{'image test':<24}{_pct(parts['image_test/grasp_train']):>11} ({P['image_test/grasp_train']}){_pct(parts['image_test/grasp_test']):>11} ({P['image_test/grasp_test']})",
        f"unseen objects: {_pct(parts['unseen']).strip()} % (paper {P['unseen']} %)",
        "",
        f"{'part':<24}{'pairs':>8}{'images':>7}{'objects':>8}{'accuracy (95% CI)':>22}{'precision':>10}{'recall':>8}{'AUC':>7}{'ECE':>7}",
    ]
    for part in CLASSIFIER_PARTS:
        m = parts[part]
        if not m.get("n"):
            lines.append(f"{part:<24}{0:>8}{'':>7}{'n/a':>22}")
            continue
        obj = m["accuracy_ci95_objects"] is not None and m["objects"] >= 5
        lo, hi = m["accuracy_ci95_objects"] if obj else m["accuracy_ci95"]
        lines.append(
            f"{part:<24}{m['n']:>8}{m['images']:>7}{m['objects']:>8}{100 * m['accuracy']:>9.1f} ({100 * lo:.1f}-{100 * hi:.1f}){'o' if obj else 'i'}"
            f"{100 * m['precision']:>9.1f}{100 * m['recall']:>8.1f}{m['roc_auc']:>7.3f}{m['ece']:>7.3f}"
        )
    lines.append("95 % intervals: bootstrap over objects (o, parts with >= 5 objects) or over the drawn images (i)")
    return "\n".join(lines)


def calibration_figure(parts: dict, path: str | Path, title: str = "") -> Path:
    """Reliability diagram (observed robust fraction against predicted P(robust), bins of >= 10
    pairs) per part, with the distribution of predictions below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax, hx) = plt.subplots(2, 1, figsize=(6, 7), gridspec_kw={"height_ratios": [3, 1]}, sharex=True)
    ax.plot([0, 1], [0, 1], color="0.6", ls="--", lw=1, label="perfectly calibrated")
    for part, m in parts.items():
        if not m.get("n"):
            continue
        c = m["calibration"]
        cnt = np.array(c["count"])
        ok = cnt >= 10  # bins with at least 10 pairs
        centers = (np.array(c["edges"][:-1]) + np.array(c["edges"][1:])) / 2
        ax.plot(
            np.array(c["mean_predicted"])[ok],
            np.array(c["observed"])[ok],
            marker="o",
            ms=4,
            label=f"{part} (ECE {c['ece']:.3f})",
        )
        hx.plot(centers, cnt / cnt.sum(), drawstyle="steps-mid")
    ax.set_ylabel("observed fraction robust")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title or "mix-in CNN calibration")
    hx.set_xlabel("predicted P(robust)")
    hx.set_ylabel("fraction of pairs")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def classifier_main(argv=None) -> int:
    """`grasp6d evaluate classifier`."""
    ap = argparse.ArgumentParser(
        prog="grasp6d evaluate classifier", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--model", required=True, type=Path, help="a run folder of `grasp6d train` or a .safetensors model")
    ap.add_argument("--data", required=True, type=Path, help="dataset folder")
    ap.add_argument("--json", type=Path, help="write the results as JSON")
    ap.add_argument("--figure", type=Path, help="calibration PNG (default: beside --json, or ./calibration.png)")
    ap.add_argument("--images", type=int, default=500, help="images drawn per part (0: all; default %(default)s)")
    ap.add_argument("--grasps-per-image", type=int, default=200, help="grasps paired with each image at most (0: all)")
    ap.add_argument("--batch", type=int, default=64, help="images per forward pass")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--threads", type=int, help="torch threads (default: all cores)")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    import torch

    from .dataset import GraspData
    from .model import load_model, model_path

    torch.set_num_threads(a.threads or torch.get_num_threads())
    try:
        if a.device.startswith("cuda") and not torch.cuda.is_available():
            raise RuntimeError(f"--device {a.device} asked for, but torch sees no CUDA GPU")
        path = model_path(a.model)
        model = load_model(path, device=a.device)
        data = GraspData(a.data)
        if len(data) == 0:
            raise ValueError(f"dataset {a.data} has no objects")
        if (data.camera.height, data.camera.width) != (model.config.image_height, model.config.image_width):
            raise ValueError(
                f"the model takes {model.config.image_height}x{model.config.image_width} images; {a.data} has "
                f"{data.camera.height}x{data.camera.width}"
            )
        if model.config.camera and model.config.camera != data.camera.to_dict():
            print(f"warning: {a.data} was rendered with another camera than the model's training data", file=sys.stderr)
        splits, mode = classifier_splits(a.model, model, data)
        parts = evaluate_classifier(
            model, data, splits, a.images, a.grasps_per_image, a.batch, a.seed, a.device, progress=not a.no_progress
        )
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"grasp6d evaluate classifier: {e}", file=sys.stderr)
        return 2
    if not any(m.get("n") for m in parts.values()):
        print(f"grasp6d evaluate classifier: no balanced robust/failed pairs to evaluate in {a.data}", file=sys.stderr)
        return 2
    print(table_i_text(parts, mode))
    fig = a.figure or (a.json.with_suffix(".calibration.png") if a.json else Path("calibration.png"))
    calibration_figure(parts, fig, title=f"{path.parent.name}/{path.name} on {a.data.name}")
    print(f"calibration figure -> {fig}")
    if a.json:
        # no path of this machine: the model as "<folder>/<file>" and the dataset by its folder's
        # name (as the figure's title names them), the figure relative to the JSON's folder
        res = {
            "model": f"{path.resolve().parent.name}/{path.name}",
            "data": a.data.resolve().name,
            "data_hash": data.manifest["config_hash"],
            "mode": mode,
            "images_per_part": a.images,
            "grasps_per_image": a.grasps_per_image,
            "seed": a.seed,
            "paper": PAPER_CLASSIFIER,
            "parts": parts,
            "figure": _relative_to(fig, a.json.parent),
        }
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(res, indent=1))
    return 0


def _relative_to(path: Path, folder: Path) -> str:
    """`path` relative to `folder` (POSIX separators), or its bare name where there is no relative path
    (another drive)."""
    try:
        return Path(os.path.relpath(Path(path).resolve(), Path(folder).resolve())).as_posix()
    except ValueError:
        return Path(path).name


def main(argv=None) -> int:
    """`grasp6d evaluate {classifier}` (the planner evaluation joins here later)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cmds = {"classifier": classifier_main}
    if not argv or argv[0] not in cmds:
        print("usage: grasp6d evaluate {" + ",".join(cmds) + "} [options]", file=sys.stderr)
        return 2
    return cmds[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main())
