"""Training samples (paper IV.A): one depth image of an object paired with one grasp of the same
object, the grasp in that image's camera frame, as a torch Dataset of a part's pairs, and the
order an epoch visits them in."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .._internal import seeds
from ..dataset.reader import DatasetFolder
from ..dataset.soft import load_soft_labels, soft_label_settings
from ..dataset.splits import PARTS, Splits
from ..labels import LABEL_NAMES, ROBUST
from ..poses import ENCODINGS, encode


class PairDataset(torch.utils.data.Dataset):
    """(depth (1,H,W) float32, pose features (d,) float32, label int64) samples of one part; with
    `soft`, the label is the grasp's soft label, P(robust) as float32 (`grasp6d.dataset.soft`).

    Index space: every (image, grasp) pair of each object in the part; index k maps to a pair
    without building the list. Use a RandomSampler (or `sampler()` below) to draw pairs."""

    def __init__(
        self,
        data: DatasetFolder | str | Path,
        splits: Splits,
        part: str = "train",
        encoding: str = "rpy",
        soft: bool = False,
    ):
        if part not in PARTS:
            raise ValueError(f"unknown part {part!r}; known: {sorted(PARTS)}")
        self.data = data if isinstance(data, DatasetFolder) else DatasetFolder(data)
        self.part, self.encoding, self.soft = part, encoding, soft
        objs, images, grasps = PARTS[part]
        self.robust = self.data.label_code(LABEL_NAMES[ROBUST])
        self.objects = list(getattr(splits, objs))
        self.images = [
            np.asarray(getattr(splits, images)[i] if images else np.arange(len(self.data.rotations(i))), dtype=np.int64)
            for i in self.objects
        ]
        self.grasps = [np.asarray(getattr(splits, grasps)[i], dtype=np.int64) for i in self.objects]
        self.soft_labels = self._soft_labels() if soft else {}
        sizes = np.array([len(a) * len(b) for a, b in zip(self.images, self.grasps, strict=True)], dtype=np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])

    def _soft_labels(self) -> dict[int, np.ndarray]:
        """The part's objects' soft labels, checked to cover the part's grasps."""
        if soft_label_settings(self.data) is None:
            raise FileNotFoundError(f"{self.data.root} has no soft labels; make them with `grasp6d dataset relabel`")
        out = {}
        for i, g in zip(self.objects, self.grasps, strict=True):
            out[i] = load_soft_labels(self.data, i)
            if not np.all(np.isfinite(out[i][g])):
                raise ValueError(
                    f"object {i}'s soft labels do not cover its {self.part} grasps (made for other labels?)"
                )
        return out

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def locate(self, k: int) -> tuple[int, int, int]:
        """Sample k -> (object index, image index, grasp index) in the dataset."""
        if not 0 <= k < len(self):
            raise IndexError(f"sample {k} out of range ({len(self)})")
        o = int(np.searchsorted(self.offsets, k, side="right") - 1)
        r = k - int(self.offsets[o])
        ng = len(self.grasps[o])
        return self.objects[o], int(self.images[o][r // ng]), int(self.grasps[o][r % ng])

    def __getitem__(self, k):
        return self.__getitems__([k])[0]

    def __getitems__(self, ks):
        """A batch of samples (the DataLoader calls this with a whole batch of indices), read
        through `batch`: images with one HDF5 call per object, poses encoded together."""
        d, image, p, y = self.batch(ks)
        return [(d[image[j]], p[j], y[j]) for j in range(len(y))]

    def batch(self, ks):
        """A batch with each distinct image once: (depth (m, 1, H, W), image (B,) row of each
        sample's image in `depth`, pose (B, d), label (B,)) as tensors. The network's
        convolutional stage then runs once per image rather than once per sample
        (`model.head(model.features(depth)[image], pose)` equals `model(depth[image], pose)`)."""
        loc = np.array([self.locate(int(k)) for k in ks], dtype=np.int64).reshape(-1, 3)
        keys, first, image = np.unique(loc[:, 0] * (1 << 32) + loc[:, 1], return_index=True, return_inverse=True)
        depth = np.empty((len(keys), 1, *self.data.camera.shape), dtype=np.float32)
        pose = np.empty((len(loc), ENCODINGS[self.encoding]), dtype=np.float32)
        label = np.empty(len(loc), dtype=np.float32 if self.soft else np.int64)
        uobj, uimg = loc[first, 0], loc[first, 1]
        for i in np.unique(loc[:, 0]):
            u = np.flatnonzero(uobj == i)
            depth[u, 0] = self.data.depths(int(i), uimg[u])
            sel = np.flatnonzero(loc[:, 0] == i)
            img, gr = loc[sel, 1], loc[sel, 2]
            pose[sel] = encode(self.data.object_in_camera(int(i))[img] @ self.data.poses(int(i))[gr], self.encoding)
            if self.soft:
                label[sel] = self.soft_labels[int(i)][gr]
            else:
                label[sel] = self.data.labels(int(i))[gr] == self.robust
        return (
            torch.from_numpy(depth),
            torch.from_numpy(image.reshape(-1).astype(np.int64)),
            torch.from_numpy(pose),
            torch.from_numpy(label),
        )


class ImageBatches(torch.utils.data.Dataset):
    """A PairDataset whose DataLoader batches are `PairDataset.batch` tuples (use with
    `collate_fn=as_batch` and a batch sampler or `batch_size`)."""

    def __init__(self, ds: PairDataset):
        self.ds = ds

    def __len__(self) -> int:
        return len(self.ds)

    def __getitems__(self, ks):
        return self.ds.batch(ks)


def as_batch(b):
    """The DataLoader collate function of `ImageBatches`: the batch is already whole."""
    return b


class EpochSampler(torch.utils.data.Sampler):
    """The sample order of one epoch, from (seed, epoch) alone, starting at position `start`.

    One pass pairs every grasp of every training object with one random training image of that
    object; passes are shuffled and repeated (each with fresh images) or cut to `length`.
    With `group` > 1 an object's grasps are dealt in runs of `group` consecutive samples that
    share one image (the runs are shuffled, not the samples), so that a batch of B samples holds
    about B / group images and the convolutional stage runs that many times (`PairDataset.batch`)."""

    def __init__(self, dataset, seed: int, epoch: int, length: int | None = None, start: int = 0, group: int = 1):
        self.dataset, self.seed, self.epoch, self.group = dataset, int(seed), int(epoch), int(group)
        self.pass_len = int(sum(len(g) for g, im in zip(dataset.grasps, dataset.images, strict=True) if len(im)))
        self.length = int(length or self.pass_len)
        self.start = int(start)

    def _pass(self, rng: np.random.Generator) -> np.ndarray:
        ds, parts = self.dataset, []
        for o, (ims, gr) in enumerate(zip(ds.images, ds.grasps, strict=True)):
            ng, ni = len(gr), len(ims)
            if ng == 0 or ni == 0:
                continue
            if self.group <= 1:
                r = rng.integers(0, ni, size=ng)
                parts.append(int(ds.offsets[o]) + r * ng + np.arange(ng))
                continue
            g = rng.permutation(ng)
            runs = np.arange(0, ng, self.group)
            r = rng.integers(0, ni, size=len(runs))
            parts.extend(int(ds.offsets[o]) + r[k] * ng + g[a : a + self.group] for k, a in enumerate(runs))
        if not parts:
            return np.zeros(0, np.int64)
        if self.group <= 1:
            return rng.permutation(np.concatenate(parts))
        return np.concatenate([parts[k] for k in rng.permutation(len(parts))])

    def order(self) -> np.ndarray:
        """The epoch's full sample order (length `length`)."""
        if self.pass_len == 0:
            return np.zeros(0, np.int64)
        rng = seeds.rng(self.seed, "epoch", self.epoch)
        out, n = [], 0
        while n < self.length:
            p = self._pass(rng)
            out.append(p)
            n += len(p)
        return np.concatenate(out)[: self.length]

    def __iter__(self):
        return iter(self.order()[self.start :].tolist())

    def __len__(self) -> int:
        return max(self.length - self.start, 0)


def worker_init(_) -> None:
    """A DataLoader worker computes on one thread (the main process trains on the others)."""
    torch.set_num_threads(1)
