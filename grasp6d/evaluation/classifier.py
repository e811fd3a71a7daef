"""The classifier beside the paper's Table I (IV.A): the 2x2 accuracy on seen objects (image
split train/test x grasp split train/test) and the accuracy on unseen objects, with precision and
recall of the robust class, ROC AUC, expected calibration error and a calibration figure. How a
part is measured: `grasp6d.model.measure`.

The splits are the ones training recorded (``RUN/splits.json``), so unseen objects are truly
unseen. A model evaluated on data other than its training data (another manifest hash) has seen
none of its objects: then every eligible object counts as unseen and the seen cells are empty.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from .._internal.io import relative_to
from ..dataset.reader import DatasetFolder
from ..dataset.splits import PARTS, Splits, all_unseen, make_splits, part_pairs
from ..model.measure import binary_metrics, image_reliance, per_object, predict_part
from ..model.network import MixinCNN
from ..training.loop import SPLITS
from ..viz.figures import pyplot, save_figure
from .paper import TABLE_I


def classifier_splits(model_path: str | Path | None, model: MixinCNN, data: DatasetFolder) -> tuple[Splits, str]:
    """(Splits, mode) for evaluating `model` on `data`: the run's recorded splits when the data is the
    training data ("training splits"; read from the run folder of `model_path`, else recomputed
    from the split seed), else every eligible object unseen ("all objects unseen")."""
    model.config.check_hand(data.hand(), f"the data {data.root.name}")
    prov = model.config.provenance or {}
    min_robust = int(prov.get("min_robust", 10))
    if not data.check_holds(prov, "the model"):
        return all_unseen(data, min_robust), "all objects unseen (the model was trained on other data)"
    if model_path is not None:
        p = Path(model_path)
        recorded = (p if p.is_dir() else p.parent) / SPLITS
        if recorded.is_file():
            return Splits.from_json(recorded.read_text()), "training splits"
    splits = make_splits(data, seed=int(prov.get("split_seed", 0)), min_robust=min_robust)
    return splits, "training splits (recomputed from the split seed)"


def evaluate_classifier(
    model: MixinCNN,
    data: DatasetFolder,
    splits: Splits,
    images: int = 500,
    grasps_per_image: int = 0,
    batch: int = 64,
    seed: int = 0,
    device: str = "cpu",
    progress: bool = False,
    image_swap: bool = False,
) -> dict:
    """Table I and the unseen-object accuracy for `model` on `data` with `splits`: {part: metrics};
    with `image_swap`, the unseen part's `image_reliance` too."""
    bar = None
    if progress:
        total = sum(min(len(part_pairs(data, splits, p)[0]), images or 10**18) for p in PARTS)
        bar = tqdm(total=total, unit="img", desc="evaluate", dynamic_ncols=True)
    out = {}
    try:
        for part in PARTS:
            r = predict_part(
                model, data, splits, part, images, grasps_per_image, batch, seed, device, bar.update if bar else None
            )
            m = binary_metrics(r["p"], r["y"], r["group"], r["object"], seed=seed)
            m["images"] = r["images"]
            if part == "unseen" and m["n"]:
                m["by_object"] = per_object(r["p"], r["y"], r["object"], [data.key(i) for i in range(len(data))])
            if part == "unseen" and m["n"] and image_swap:
                m["image_swap"] = image_reliance(model, data, splits, part, images, batch, seed, device)
            m["paper_accuracy"] = TABLE_I[part] / 100
            out[part] = m
    finally:
        if bar is not None:
            bar.close()
    return out


#: how many of the unseen objects `table_i_text` names, the poorest first
HARDEST = 5


def _pct(m: dict) -> str:
    return f"{100 * m['accuracy']:5.1f}" if m.get("n") else "  n/a"


def table_i_text(parts: dict, mode: str = "") -> str:
    """The 2x2 table and the unseen line, this model beside the paper (the paper in brackets)."""
    P = TABLE_I
    lines = [
        f"Table I: correct predictions on seen objects, % (paper in brackets){'  [' + mode + ']' if mode else ''}",
        f"{'':<24}{'grasp train':>18}{'grasp test':>18}",
        f"{'image train':<24}{_pct(parts['train']):>11} ({P['train']}){_pct(parts['image_train/grasp_test']):>11} ({P['image_train/grasp_test']})",
        f"{'image test':<24}{_pct(parts['image_test/grasp_train']):>11} ({P['image_test/grasp_train']}){_pct(parts['image_test/grasp_test']):>11} ({P['image_test/grasp_test']})",
        f"unseen objects: {_pct(parts['unseen']).strip()} % (paper {P['unseen']} %)",
        "",
        f"{'part':<24}{'pairs':>8}{'images':>7}{'objects':>8}{'accuracy (95% CI)':>22}{'precision':>10}{'recall':>8}{'AUC':>7}{'ECE':>7}",
    ]
    for part in PARTS:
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
    swap = parts["unseen"].get("image_swap") or {}
    if swap.get("pairs"):
        lines.append(
            f"unseen, each image swapped for another object's: {100 * swap['accuracy_swapped']:.1f} % "
            f"(own images {100 * swap['accuracy']:.1f} %; mean |dP| {swap['mean_abs_dp']:.3f}): what the network reads "
            "from the image"
        )
    by = parts["unseen"].get("by_object")
    if by:
        worst = sorted(by.items(), key=lambda kv: kv[1]["accuracy"])[:HARDEST]
        lines.append(
            f"hardest unseen objects (of {len(by)}): "
            + ", ".join(f"{n} {100 * m['accuracy']:.1f} % ({m['pairs']} pairs)" for n, m in worst)
        )
    return "\n".join(lines)


def label_mix_text(mix: dict) -> str:
    """`grasp6d.model.measure.label_mix` as a few lines."""
    if not mix.get("pairs"):
        return "every grasp of the unseen objects: none"
    lines = [
        f"every robust, loose and failed grasp of {mix['objects']} unseen objects, {mix['images_per_object']} images "
        "each (Table I leaves loose ones out):",
        f"{'label':<10}{'pairs':>8}{'called robust':>15}{'mean P':>8}",
    ]
    for n, m in mix["labels"].items():
        if m["pairs"]:
            lines.append(f"{n:<10}{m['pairs']:>8}{100 * m['called_robust']:>13.1f} %{m['mean_p']:>8.3f}")
    tops = " / ".join(f"{100 * float(t):g}" for t in mix["top"])
    shares = "; ".join(f"{n} " + " / ".join(f"{100 * mix['top'][t][n]:.1f}" for t in mix["top"]) for n in mix["labels"])
    lines.append(f"the top {tops} % of these pairs by score, %: {shares}")
    return "\n".join(lines)


def calibration_figure(parts: dict, path: str | Path, title: str = "") -> Path:
    """Reliability diagram (observed robust fraction against predicted P(robust), bins of >= 10
    pairs) per part, with the distribution of predictions below."""
    fig, (ax, hx) = pyplot().subplots(2, 1, figsize=(6, 7), gridspec_kw={"height_ratios": [3, 1]}, sharex=True)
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
    return save_figure(fig, path, dpi=120)


def evaluation_record(
    parts: dict,
    mode: str,
    model_file: Path,
    data: DatasetFolder,
    data_dir: Path,
    figure: Path,
    json_path: Path,
    **settings,
) -> dict:
    """The JSON of an evaluation, with no path of this machine: the model as "<folder>/<file>",
    the dataset by its folder's name, the figure relative to the JSON's folder."""
    return {
        "model": f"{model_file.resolve().parent.name}/{model_file.name}",
        "data": data_dir.resolve().name,
        "data_hash": data.manifest["config_hash"],
        "mode": mode,
        **settings,
        "paper": TABLE_I,
        "parts": parts,
        "figure": relative_to(figure, json_path.parent),
    }
