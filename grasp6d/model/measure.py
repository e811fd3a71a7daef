"""Measuring the classifier on a part of a dataset (training after each epoch, and evaluation):
its predictions on drawn (image, grasp) pairs and the metrics of binary classification.

How a part is measured: a part is every (image, grasp) pair of its objects (balanced robust vs
failed grasps, as in training). `images` images are drawn at random from the part's images (all if
fewer) and each is paired with every grasp of its object in the part: every pair of the part then
has the same chance to be counted, so the figures estimate the part's accuracy without bias, and
each image's convolutional features are computed once. A cap (`grasps_per_image`, grasps drawn at
random) is cheaper but weighs down the objects with more grasps than it (training's per-epoch
figures use one).
95 % intervals: a bootstrap over the part's objects (the spread from object to object) and over the
drawn images (the sampling noise of the evaluation itself).

`image_reliance` swaps each drawn image for another object's: what the network reads from the
image, rather than from the grasp's pose in the camera alone.

Beyond the parts, `label_mix` scores every robust, loose and failed grasp of some objects (Table
I leaves loose grasps out): how often each label is called robust, and which labels the top of
the score holds, where a planner that climbs the score ends.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from scipy.stats import rankdata

from .._internal import seeds
from ..dataset.reader import DatasetFolder
from ..dataset.splits import PARTS, Splits, part_pairs
from ..labels import FAILED, LABEL_NAMES, LOOSE, ROBUST, ROBUST_CLASS
from ..poses import encode
from .network import MixinCNN


def _drawn_pairs(data: DatasetFolder, splits: Splits, part: str, images: int, seed: int, stream: str):
    """A part's (object, image) pairs, `images` of them drawn at random from `stream` (all if
    fewer, or with 0), each object's grasps of the part, and the generator for further draws."""
    pairs, gr = part_pairs(data, splits, part)
    rng = seeds.rng(seed, stream, list(PARTS).index(part))
    if images and len(pairs) > images:
        pairs = [pairs[k] for k in np.sort(rng.choice(len(pairs), size=images, replace=False))]
    return pairs, gr, rng


def predict_part(
    model: MixinCNN,
    data: DatasetFolder,
    splits: Splits,
    part: str,
    images: int = 500,
    grasps_per_image: int = 0,
    batch: int = 64,
    seed: int = 0,
    device: str | torch.device = "cpu",
    progress: Callable[[int], object] | None = None,
) -> dict:
    """P(robust), labels, image ids and objects of the drawn pairs of one part (see the module
    docstring)."""
    pairs, gr, rng = _drawn_pairs(data, splits, part, images, seed, "part-draws")
    robust = data.label_code(LABEL_NAMES[ROBUST])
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
                probs.append(robust_probability(model, data, i, j, g, feats[k : k + 1]))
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


def robust_probability(model: MixinCNN, data: DatasetFolder, i: int, j: int, g: np.ndarray, feats: torch.Tensor):
    """P(robust) (float32) of object i's grasps g seen in its image j, whose features are `feats`."""
    T = data.object_in_camera(i)[j] @ data.poses(i)[g]  # the grasps in image j's camera frame
    pose = torch.from_numpy(encode(T, model.config.encoding).astype(np.float32)).to(feats.device)
    return torch.softmax(model.head(feats, pose), 1)[:, ROBUST_CLASS].float().cpu().numpy()


def image_reliance(
    model: MixinCNN,
    data: DatasetFolder,
    splits: Splits,
    part: str = "unseen",
    images: int = 200,
    batch: int = 64,
    seed: int = 0,
    device: str | torch.device = "cpu",
) -> dict:
    """How much the network reads the image: its accuracy on a part's drawn pairs with each image,
    then with that image swapped for an image of another object (same grasps, same poses in the
    camera), and the mean |change in P(robust)|. A network that scores from the pose alone loses
    nothing to the swap; one that reads the object's shape does."""
    pairs, gr, _ = _drawn_pairs(data, splits, part, images, seed, "image-reliance")
    n_obj = len({i for i, _ in pairs})
    if n_obj < 2:
        return {"pairs": 0, "objects": n_obj}
    # another object's image for each pair: the pair half the (object-sorted) list away, or the
    # next pair of another object after it
    others = []
    for k, (i, _) in enumerate(pairs):
        o = (k + len(pairs) // 2) % len(pairs)
        while pairs[o][0] == i:
            o = (o + 1) % len(pairs)
        others.append(pairs[o])
    robust = data.label_code(LABEL_NAMES[ROBUST])
    p_own, p_swap, labels = [], [], []
    model.eval()
    with torch.no_grad():
        for b0 in range(0, len(pairs), batch):
            chunk, swap = pairs[b0 : b0 + batch], others[b0 : b0 + batch]
            depth = torch.from_numpy(np.stack([data.depth(i, j) for i, j in chunk + swap]))[:, None].to(device)
            feats = model.features(depth)
            for k, (i, j) in enumerate(chunk):
                g = gr[i]
                p_own.append(robust_probability(model, data, i, j, g, feats[k : k + 1]))
                p_swap.append(robust_probability(model, data, i, j, g, feats[len(chunk) + k : len(chunk) + k + 1]))
                labels.append((data.labels(i)[g] == robust).astype(np.int64))
    p, q, y = np.concatenate(p_own), np.concatenate(p_swap), np.concatenate(labels)
    return {
        "part": part,
        "pairs": len(y),
        "images": len(pairs),
        "objects": n_obj,
        "accuracy": float(((p >= 0.5) == (y == 1)).mean()),
        "accuracy_swapped": float(((q >= 0.5) == (y == 1)).mean()),
        "mean_abs_dp": float(np.abs(p - q).mean()),
    }


#: `label_mix`'s top shares of the pairs by score
TOP_SHARES = (0.01, 0.05, 0.2)


def label_mix(
    model: MixinCNN,
    data: DatasetFolder,
    objects: list[int],
    images: int = 5,
    seed: int = 0,
    device: str | torch.device = "cpu",
    max_objects: int = 40,
) -> dict:
    """Every robust, loose and failed grasp of `objects` (at most `max_objects` of them, drawn at
    random), each paired with `images` random images of its object: per label the pairs, the share
    called robust (P > 0.5) and the mean P(robust); and for the top 1, 5 and 20 % of the pairs by
    P, each label's share of them."""
    names = [LABEL_NAMES[c] for c in (ROBUST, LOOSE, FAILED)]
    codes = [data.label_code(n) for n in names]
    rng = seeds.rng(seed, "label-mix")
    if len(objects) > max_objects:
        objects = sorted(int(i) for i in rng.choice(objects, size=max_objects, replace=False))
    probs, labels = [], []
    model.eval()
    with torch.no_grad():
        for i in objects:
            g = np.flatnonzero(np.isin(data.labels(i), codes))
            if len(g) == 0:
                continue
            n_img = len(data.rotations(i))
            ims = np.sort(rng.choice(n_img, size=min(images, n_img), replace=False))
            feats = model.features(torch.from_numpy(data.depths(i, ims)[:, None]).to(device))
            for k, j in enumerate(ims):
                probs.append(robust_probability(model, data, i, int(j), g, feats[k : k + 1]))
            labels += [data.labels(i)[g]] * len(ims)
    if not probs:
        return {"pairs": 0}
    p, y = np.concatenate(probs), np.concatenate(labels)
    order = np.argsort(-p, kind="stable")
    return {
        "pairs": len(p),
        "objects": len(objects),
        "images_per_object": images,
        "labels": {n: _label_scores(p[y == c]) for n, c in zip(names, codes, strict=True)},
        "top": {
            f"{t:g}": {
                n: float((y[order[: max(1, round(t * len(p)))]] == c).mean()) for n, c in zip(names, codes, strict=True)
            }
            for t in TOP_SHARES
        },
    }


def _label_scores(p: np.ndarray) -> dict:
    """The pairs of one label, the share of them called robust and their mean P(robust)."""
    if len(p) == 0:
        return {"pairs": 0, "called_robust": None, "mean_p": None}
    return {"pairs": len(p), "called_robust": float((p > 0.5).mean()), "mean_p": float(p.mean())}


def roc_auc(p: np.ndarray, y: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney U with tied scores counted half); NaN with one class."""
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


def per_object(p: np.ndarray, y: np.ndarray, objects: np.ndarray, names: list[str]) -> dict[str, dict]:
    """Each object's pairs (threshold 0.5), by its name in `names` (unique): how many, the accuracy, and the share of its
    robust pairs called robust (recall) and of its failed ones called failed (specificity), so
    that a poor object shows which way the model errs on it."""
    p, y, objects = np.asarray(p), np.asarray(y).astype(bool), np.asarray(objects)
    out = {}
    for i in np.unique(objects):
        s = objects == i
        pred, yi = p[s] >= 0.5, y[s]
        out[names[int(i)]] = {
            "pairs": int(s.sum()),
            "accuracy": float((pred == yi).mean()),
            "recall": float(pred[yi].mean()) if yi.any() else None,
            "specificity": float((~pred[~yi]).mean()) if (~yi).any() else None,
        }
    return out


def _bootstrap_ci(correct: np.ndarray, groups: np.ndarray, seed: int, boot: int) -> list[float]:
    g = np.unique(groups, return_inverse=True)[1]
    per_c, per_n = np.bincount(g, weights=correct), np.bincount(g).astype(np.float64)
    rng = seeds.rng(seed, "bootstrap")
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
