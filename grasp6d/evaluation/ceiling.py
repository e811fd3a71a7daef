"""The label ceiling: how far a dataset's single-run labels are from what the physics says.

Marginal grasps are chaotic: the same grasp moved by a fraction of a millimetre, or shaken by
other draws, can change label. A sample of a dataset's grasps is simulated again
(`grasp6d.simulation.Repeats`: each time moved within 0.5 mm, turned within 0.5 deg and shaken with
shakes of its own). Reported: how often a label flips against the dataset's, the grasps whose
repeats disagree among themselves, and the accuracy of an oracle that knows each grasp's majority label,
scored against the single-run labels (robust against not robust, and on the robust-or-failed
grasps that Table I is made of): no classifier of the single-run labels can be expected to beat
it. The robust fraction over the repeats is the grasp's soft label.

With a model, the same repeats score Table I twice on the same pairs (`table_i_against_majority`):
against the single-run labels, as the paper scores it, and against the majority labels.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from tqdm import tqdm

from .._internal import seeds
from ..dataset.reader import DatasetFolder
from ..dataset.splits import PARTS, Splits, part_pairs
from ..labels import FAILED, INVALID, LABEL_NAMES, ROBUST
from ..model.measure import robust_probability, roc_auc
from ..simulation import Repeats, repeated_labels

CEILING_REPEATS = Repeats()  #: the default: each grasp simulated again 8 times
#: Table I against majority labels also draws every valid grasp of the unseen objects, whatever its
#: label: Table I's pairs are drawn balanced on the single-run label, which favours it (README)
UNSEEN_ALL = "unseen, all grasps"


def sample_grasps(data: DatasetFolder, n: int, seed: int) -> dict[int, np.ndarray]:
    """Up to `n` valid grasps (the valid ones among 2n drawn) uniformly from the whole dataset:
    grasp indices by object."""
    counts = np.array([len(data.labels(i)) for i in range(len(data))])
    rng = seeds.rng(seed, "ceiling")
    flat = rng.choice(int(counts.sum()), size=min(n * 2, int(counts.sum())), replace=False)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    by_object: dict[int, list[int]] = {}
    taken = 0
    for f in flat:
        i = int(np.searchsorted(starts, f, side="right") - 1)
        k = int(f - starts[i])
        if data.labels(i)[k] != INVALID and taken < n:
            by_object.setdefault(i, []).append(k)
            taken += 1
    return {i: np.array(sorted(ks)) for i, ks in sorted(by_object.items())}


def label_ceiling(
    data: DatasetFolder, grasps: int = 500, repeats: Repeats = CEILING_REPEATS, seed: int = 0, progress: bool = True
) -> dict:
    """Re-simulates `grasps` of `data` `repeats` times each (see the module); returns the figures
    and every grasp's stored label and repeated labels."""
    hand = data.hand()
    t0 = time.perf_counter()
    chosen = sample_grasps(data, grasps, seed)
    stored, again, shake_seeds = [], [], _shake_seeds(seed, repeats.validate().count)
    for i, ks in tqdm(chosen.items(), desc="ceiling", disable=not progress):
        rng = seeds.rng(seed, "ceiling-moves", i)
        again.append(repeated_labels(hand, data.mesh(i), data.poses(i)[ks], rng, shake_seeds, repeats))
        stored.append(data.labels(i)[ks])
    head = {"grasps": int(sum(len(k) for k in chosen.values())), "seed": seed} | repeats.record()
    return head | ceiling_figures(np.concatenate(stored), np.concatenate(again), time.perf_counter() - t0)


def _shake_seeds(seed: int, repeats: int) -> list[int]:
    return [seeds.item_seed(seed, "ceiling-shakes", r) for r in range(repeats)]


def ceiling_figures(stored: np.ndarray, again: np.ndarray, seconds: float) -> dict:
    """The figures of stored (n,) labels against their repeats (n, K)."""
    robust = again == ROBUST
    soft = robust.mean(axis=1)  # the soft label
    majority = soft > 0.5
    ties = soft == 0.5
    s_robust = stored == ROBUST
    table_i = (stored == ROBUST) | (stored == FAILED)
    oracle = np.where(ties, s_robust, majority) == s_robust  # a tie: the oracle may as well agree
    return {
        "flip_rate": float(np.mean(again != stored[:, None])),
        "robust_flip_rate": float(np.mean(robust != s_robust[:, None])),
        "marginal_fraction": float(np.mean((soft > 0) & (soft < 1))),
        "oracle_accuracy": float(oracle.mean()),
        "oracle_accuracy_robust_or_failed": float(oracle[table_i].mean()) if table_i.any() else None,
        # Table I's pairs are balanced: the mean of the oracle's accuracy on each class
        "oracle_balanced": _balanced(oracle, stored),
        "robust_fraction_stored": float(s_robust.mean()),
        "robust_fraction_repeats": float(robust.mean()),
        "seconds": seconds,
        "stored": stored.tolist(),
        "repeats_labels": again.tolist(),
    }


def _balanced(oracle: np.ndarray, stored: np.ndarray) -> float | None:
    parts = [oracle[stored == c].mean() for c in (ROBUST, FAILED) if (stored == c).any()]
    return float(np.mean(parts)) if len(parts) == 2 else None


def table_i_against_majority(
    model,
    data: DatasetFolder,
    splits: Splits,
    grasps: int = 200,
    repeats: Repeats = CEILING_REPEATS,
    seed: int = 0,
    progress: bool = True,
) -> dict:
    """Each part of Table I on `grasps` of its (balanced) grasps drawn uniformly, each seen in one
    of the part's images of its object drawn at random and re-simulated `repeats` times: {part:
    figures}. Accuracy against the single-run labels, against the majority labels (grasps whose
    repeats tie are left out of it), and the expected agreement with one fresh simulation (the soft
    label's view); the majority oracle's accuracy on the same grasps bounds the first."""
    hand, out, robust = data.hand(), {}, data.label_code(LABEL_NAMES[ROBUST])
    shake_seeds = _shake_seeds(seed, repeats.validate().count)
    model.eval()
    invalid = data.label_code(LABEL_NAMES[INVALID])
    for n_part, part in enumerate([*PARTS, UNSEEN_ALL]):
        pairs, gr = part_pairs(data, splits, "unseen" if part == UNSEEN_ALL else part)
        if part == UNSEEN_ALL:  # every valid grasp of the unseen objects, drawn without regard to its label
            gr = {i: np.flatnonzero(data.labels(i) != invalid) for i in gr}
        flat = [(i, int(k)) for i, g in gr.items() for k in g]
        if not flat:
            out[part] = {"n": 0}
            continue
        rng = seeds.rng(seed, "majority", n_part)
        chosen = sorted(flat[c] for c in rng.choice(len(flat), size=min(grasps, len(flat)), replace=False))
        images: dict[int, list[int]] = {}
        for i, j in pairs:
            images.setdefault(i, []).append(j)
        p, y, soft = [], [], []
        for i in tqdm(sorted({i for i, _ in chosen}), desc=f"majority {part}", disable=not progress):
            ks = np.array([k for o, k in chosen if o == i])
            again = repeated_labels(hand, data.mesh(i), data.poses(i)[ks], rng, shake_seeds, repeats)
            soft.append((again == ROBUST).mean(axis=1))
            y.append(data.labels(i)[ks] == robust)
            seen_in = rng.choice(images[i], size=len(ks))  # one image of the part per grasp
            p_i = np.empty(len(ks), np.float32)
            with torch.no_grad():
                for j in np.unique(seen_in):
                    sel = seen_in == j
                    feats = model.features(torch.from_numpy(data.depth(i, int(j)))[None, None])
                    p_i[sel] = robust_probability(model, data, i, int(j), ks[sel], feats)
            p.append(p_i)
        p_all, y_all, soft_all = np.concatenate(p), np.concatenate(y), np.concatenate(soft)
        out[part] = majority_figures(p_all, y_all, soft_all) | {
            # every grasp: its predicted P(robust), single-run label and soft label
            "each": {"p": p_all.round(4).tolist(), "stored": y_all.astype(int).tolist(), "soft": soft_all.tolist()}
        }
    return {"grasps_per_part": grasps, "seed": seed} | repeats.record() | {"parts": out}


def majority_figures(p: np.ndarray, stored: np.ndarray, soft: np.ndarray) -> dict:
    """Predicted P(robust) scored against stored single-run labels and soft labels."""
    decided, majority, pred = soft != 0.5, soft > 0.5, p >= 0.5
    return {
        "n": len(pred),
        "roc_auc_single_run": roc_auc(p, stored),
        "roc_auc_majority": roc_auc(p[decided], majority[decided]),
        "accuracy_single_run": float((pred == stored).mean()),
        "accuracy_majority": float((pred == majority)[decided].mean()),
        "ties": int((~decided).sum()),
        "agreement_fresh_simulation": float(np.where(pred, soft, 1 - soft).mean()),
        "oracle_single_run": float((majority == stored)[decided].mean()),
        "robust_fraction_single_run": float(stored.mean()),
        "robust_fraction_majority": float(majority[decided].mean()),
        "marginal_fraction": float(((soft > 0) & (soft < 1)).mean()),
    }


def majority_text(res: dict) -> str:
    """Table I against single-run and majority labels, side by side."""
    lines = [
        f"Table I against the physics' majority: {res['grasps_per_part']} grasps per part, each simulated "
        f"again {res['repeats']} times; accuracy %",
        f"{'part':<24}{'grasps':>7}{'single-run':>12}{'majority':>10}{'fresh sim':>11}{'oracle':>8}{'marginal':>10}"
        f"{'AUC single':>12}{'AUC majority':>14}",
    ]
    for part, m in res["parts"].items():
        if not m.get("n"):
            lines.append(f"{part:<24}{0:>7}")
            continue
        lines.append(
            f"{part:<24}{m['n']:>7}{100 * m['accuracy_single_run']:>12.1f}{100 * m['accuracy_majority']:>10.1f}"
            f"{100 * m['agreement_fresh_simulation']:>11.1f}{100 * m['oracle_single_run']:>8.1f}{100 * m['marginal_fraction']:>10.1f}"
            f"{m['roc_auc_single_run']:>12.3f}{m['roc_auc_majority']:>14.3f}"
        )
    lines.append("single-run: the paper's labels; majority: of the repeats (ties left out); fresh sim: the chance that")
    lines.append("one more simulation agrees; oracle: the majority label scored against the single-run labels")
    return "\n".join(lines)


def ceiling_text(res: dict) -> str:
    """The ceiling's figures in words."""
    return "\n".join(
        [
            f"label ceiling: {res['grasps']} grasps, each simulated again {res['repeats']} times "
            f"(moved within {1000 * res['translation_m']:.1f} mm and {res['rotation_deg']} deg, other shakes)",
            f"  a repeat's label differs from the dataset's: {100 * res['flip_rate']:.1f} % "
            f"(robust vs not: {100 * res['robust_flip_rate']:.1f} %)",
            f"  grasps whose repeats disagree (marginal): {100 * res['marginal_fraction']:.1f} %",
            f"  oracle of the majority label against the single-run labels: {100 * res['oracle_accuracy']:.1f} % "
            f"robust vs not; on robust-or-failed grasps {100 * (res['oracle_accuracy_robust_or_failed'] or 0):.1f} %, "
            f"balanced as Table I's pairs {100 * (res['oracle_balanced'] or 0):.1f} %",
            f"  robust: {100 * res['robust_fraction_stored']:.1f} % of the single-run labels, "
            f"{100 * res['robust_fraction_repeats']:.1f} % of the repeats ({res['seconds']:.0f} s)",
        ]
    )
