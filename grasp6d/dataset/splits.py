"""The paper's training splits (IV.A) and the five parts they make, defined once for training,
evaluation and the command line.

Robust against failed grasps only, balanced per object by undersampling the larger class; only
objects with >= `min_robust` robust grasps; a 90/10 split of the objects (seen / unseen) and, for
seen objects, 90/10 splits of their images and of their grasps. Everything from one seed
(`grasp6d._internal.seeds`: split-objects, split-seen, split-unseen, split-loose), recorded with a run.

Beyond the paper, training may count loose grasps (caught by the closing hand, then lost or moved
in the shakes) as negatives: `make_splits(loose=True)` splits each seen object's loose grasps
90/10 too and balances the training side's robust grasps against its failed and loose ones
together (`grasp_train_loose`). The five parts, and so Table I, stay robust against failed.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import numpy as np

from .._internal import seeds
from ..labels import FAILED, LABEL_NAMES, LOOSE, ROBUST
from .reader import DatasetFolder

#: The five parts, by name: (objects, images, grasps), attributes of Splits (images None: all of
#: the object's images). The first four are the cells of the paper's Table I.
PARTS = {
    "train": ("seen", "image_train", "grasp_train"),
    "image_train/grasp_test": ("seen", "image_train", "grasp_test"),
    "image_test/grasp_train": ("seen", "image_test", "grasp_train"),
    "image_test/grasp_test": ("seen", "image_test", "grasp_test"),
    "unseen": ("unseen", None, "grasp_unseen"),
}


@dataclass
class Splits:
    """Which objects, images and grasps each part uses (indices into the dataset)."""

    seed: int
    min_robust: int
    seen: list[int]  #: object indices (in DatasetFolder order)
    unseen: list[int]
    image_train: dict[int, list[int]] = field(default_factory=dict)  #: per seen object
    image_test: dict[int, list[int]] = field(default_factory=dict)
    grasp_train: dict[int, list[int]] = field(default_factory=dict)  #: balanced robust + failed
    grasp_test: dict[int, list[int]] = field(default_factory=dict)
    grasp_unseen: dict[int, list[int]] = field(default_factory=dict)  #: balanced, unseen objects
    #: per seen object, with make_splits(loose=True): robust against failed and loose grasps,
    #: balanced, all on the training side of the grasp splits (empty otherwise)
    grasp_train_loose: dict[int, list[int]] = field(default_factory=dict)

    def to_json(self) -> str:
        """The splits as JSON (a run's splits.json)."""
        d = asdict(self)
        if not d["grasp_train_loose"]:  # the paper's splits are written as they were before the field
            del d["grasp_train_loose"]
        return json.dumps(d)

    @classmethod
    def from_json(cls, text: str) -> Splits:
        """The splits of `to_json`'s text."""
        d = json.loads(text)
        for k in ("image_train", "image_test", "grasp_train", "grasp_test", "grasp_unseen", "grasp_train_loose"):
            d[k] = {int(a): b for a, b in d.get(k, {}).items()}
        return cls(**d)


def _split(rng: np.random.Generator, idx: np.ndarray, test: float) -> tuple[np.ndarray, np.ndarray]:
    idx = rng.permutation(idx)
    n_test = round(len(idx) * float(test))
    if len(idx) >= 2:
        n_test = min(max(n_test, 1), len(idx) - 1)
    return np.sort(idx[n_test:]), np.sort(idx[:n_test])


def balance(
    rng: np.random.Generator, labels: np.ndarray, idx: np.ndarray, robust: int, failed: int | tuple[int, ...]
) -> list[int]:
    """The robust and failed grasps among `idx` (`failed`: the negatives' code or codes), the larger
    class undersampled to the smaller's size."""
    r = idx[labels[idx] == robust]
    f = idx[np.isin(labels[idx], failed)]
    n = min(len(r), len(f))
    r = rng.choice(r, size=n, replace=False) if len(r) > n else r
    f = rng.choice(f, size=n, replace=False) if len(f) > n else f
    return sorted(int(x) for x in np.concatenate([r, f]))


def _codes(data: DatasetFolder) -> tuple[int, int]:
    """The robust and failed codes in the dataset's files."""
    return data.label_code(LABEL_NAMES[ROBUST]), data.label_code(LABEL_NAMES[FAILED])


def eligible(data: DatasetFolder, min_robust: int) -> list[int]:
    """The objects with at least `min_robust` robust grasps."""
    robust, _ = _codes(data)
    return [i for i in range(len(data)) if int((data.labels(i) == robust).sum()) >= min_robust]


def _unseen_grasps(data: DatasetFolder, i: int, seed: int) -> list[int]:
    """The balanced grasps of unseen object i."""
    robust, failed = _codes(data)
    labels = data.labels(i)
    return balance(seeds.rng(seed, "split-unseen", i), labels, np.arange(len(labels)), robust, failed)


def make_splits(
    data: DatasetFolder,
    seed: int = 0,
    min_robust: int = 10,
    object_test: float = 0.1,
    image_test: float = 0.1,
    grasp_test: float = 0.1,
    loose: bool = False,
) -> Splits:
    """The paper's splits, deterministic from `seed`; with `loose`, also `grasp_train_loose`
    (a stream of its own: the paper's splits are the same either way)."""
    robust, failed = _codes(data)
    loose_code = data.label_code(LABEL_NAMES[LOOSE])
    keep = eligible(data, min_robust)
    rng = seeds.rng(seed, "split-objects")
    seen, unseen = _split(rng, np.array(keep, dtype=int), object_test) if keep else (np.zeros(0, int), np.zeros(0, int))
    s = Splits(seed, min_robust, [int(i) for i in seen], [int(i) for i in unseen])
    for i in s.seen:
        r = seeds.rng(seed, "split-seen", i)
        labels = data.labels(i)
        itr, ite = _split(r, np.arange(len(data.rotations(i))), image_test)
        gtr, gte = _split(r, np.flatnonzero((labels == robust) | (labels == failed)), grasp_test)
        s.image_train[i], s.image_test[i] = itr.tolist(), ite.tolist()
        s.grasp_train[i] = balance(r, labels, gtr, robust, failed)
        s.grasp_test[i] = balance(r, labels, gte, robust, failed)
        if loose:
            s.grasp_train_loose[i] = _train_with_loose(
                seeds.rng(seed, "split-loose", i), labels, s.grasp_train[i], grasp_test, robust, (failed, loose_code)
            )
    for i in s.unseen:
        s.grasp_unseen[i] = _unseen_grasps(data, i, seed)
    return s


def _train_with_loose(
    rng: np.random.Generator,
    labels: np.ndarray,
    grasp_train: list[int],
    grasp_test: float,
    robust: int,
    negatives: tuple[int, int],
) -> list[int]:
    """A seen object's training grasps with loose ones as negatives: its balanced training grasps
    and the training side of a 90/10 split of its loose grasps (`negatives`: the failed and loose
    codes), robust balanced against the rest."""
    loose_train, _ = _split(rng, np.flatnonzero(labels == negatives[1]), grasp_test)
    idx = np.concatenate([np.asarray(grasp_train, dtype=np.int64), loose_train])
    return balance(rng, labels, idx, robust, negatives)


def all_unseen(data: DatasetFolder, min_robust: int = 10) -> Splits:
    """Every eligible object unseen, with the balanced grasps `make_splits(seed=0)` would give an
    unseen object: the splits of a model evaluated on data it was not trained on."""
    out = Splits(seed=0, min_robust=min_robust, seen=[], unseen=eligible(data, min_robust))
    for i in out.unseen:
        out.grasp_unseen[i] = _unseen_grasps(data, i, 0)
    return out


def part_pairs(data: DatasetFolder, splits: Splits, part: str) -> tuple[list[tuple[int, int]], dict[int, np.ndarray]]:
    """The part's images [(object, image)] and grasps {object: grasp indices}."""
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
