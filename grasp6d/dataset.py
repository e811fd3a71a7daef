"""Reading a generated dataset: shard access, the paper's training splits, and a torch Dataset.

A training sample (paper IV.A) pairs one depth image of an object with one grasp of the same
object, the grasp expressed in that image's camera frame and encoded as (x, y, z, roll, pitch,
yaw) (`grasp6d.poses`). The rules: robust (1) vs failed (0) only, balanced per object by
undersampling the larger class; only objects with >= 10 robust grasps; a 90/10 object split (seen / unseen);
for seen objects a 90/10 image split and a 90/10 grasp split. Everything from one seed, recorded.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .generate import MANIFEST
from .poses import ENCODINGS as ENCODING_DIMS

if TYPE_CHECKING:
    import h5py

ROBUST, LOOSE, FAILED = "robust", "loose", "failed"


class GraspData:
    """A dataset folder made by `grasp6d generate`: its manifest and lazily opened shards.

    Small per-grasp arrays are read once per object and cached; images are read one at a time.
    File handles are opened on first use in each process (safe with DataLoader workers)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        path = self.root / MANIFEST
        if not path.is_file():
            raise FileNotFoundError(f"{self.root} is not a grasp6d dataset (no {MANIFEST})")
        self.manifest = json.loads(path.read_text())
        self.objects = sorted(self.manifest["objects"], key=lambda o: o["unit"])
        self._files: dict[int, h5py.File] = {}
        self._pid = os.getpid()
        self._cache: dict[tuple[int, str], np.ndarray] = {}

    @property
    def camera(self):
        from .images import Camera

        return Camera.from_dict(self.manifest["config"]["camera"])

    @property
    def label_names(self) -> list[str]:
        if not self.objects:
            return []
        return json.loads(self._file(0).attrs["label_names"])

    def __len__(self) -> int:
        return len(self.objects)

    def _file(self, i: int):
        import h5py

        if os.getpid() != self._pid:  # forked into a worker: never share HDF5 handles
            self._files, self._pid = {}, os.getpid()
        f = self._files.get(i)
        if f is None:
            f = self._files[i] = h5py.File(self.root / self.objects[i]["shard"], "r")
        return f

    def array(self, i: int, name: str) -> np.ndarray:
        """A whole small dataset of object i (e.g. "grasps/poses", "grasps/label"), cached."""
        key = (i, name)
        if key not in self._cache:
            self._cache[key] = self._file(i)[name][()]
        return self._cache[key]

    def labels(self, i: int) -> np.ndarray:
        return self.array(i, "grasps/label")

    def label_code(self, name: str) -> int:
        return self.label_names.index(name)

    def poses(self, i: int) -> np.ndarray:
        return self.array(i, "grasps/poses")

    def rotations(self, i: int) -> np.ndarray:
        return self.array(i, "images/rotations")

    def depth(self, i: int, j: int) -> np.ndarray:
        """Image j of object i, (H, W) float32 metres."""
        return self._file(i)["images/depth"][j]

    def depths(self, i: int, images) -> np.ndarray:
        """Images (k, H, W) of object i, in the order given (one HDF5 read for all of them)."""
        images = np.asarray(images, dtype=np.int64)
        ds = self._file(i)["images/depth"]
        out = np.empty((len(images), *ds.shape[1:]), dtype=np.float32)
        if ds.compression is None and ds.chunks == (1, *ds.shape[1:]) and ds.dtype == np.float32:
            # one raw chunk per image: h5py's fancy indexing is ~20x slower than this
            for k, j in enumerate(images):
                out[k] = np.frombuffer(ds.id.read_direct_chunk((int(j), 0, 0))[1], dtype=np.float32).reshape(
                    ds.shape[1:]
                )
        else:
            for k, j in enumerate(images):
                ds.read_direct(out, np.s_[int(j)], np.s_[k])
        return out

    def object_in_camera(self, i: int) -> np.ndarray:
        """(K, 4, 4): object i's frame in the camera frame of each of its images (cached)."""
        key = (i, "object_in_camera")
        if key not in self._cache:
            from .images import object_in_camera

            self._cache[key] = object_in_camera(self.rotations(i), self.camera)
        return self._cache[key]

    def mesh(self, i: int):
        """The object of shard i as a grasp6d.Object (object frame)."""
        from .objects import Object

        return Object.from_arrays(
            self.array(i, "object/vertices"), self.array(i, "object/faces"), name=self.objects[i]["name"]
        )

    def info(self) -> dict:
        """Objects, shards, label counts and fractions, size on disk."""
        size = sum((self.root / o["shard"]).stat().st_size for o in self.objects)
        labels = self.manifest["labels"]
        total = max(sum(labels.values()), 1)
        return {
            "root": str(self.root),
            "config_hash": self.manifest["config_hash"],
            "code_version": self.manifest["code_version"],
            "objects": len(self.objects),
            "skipped": len(self.manifest["skipped"]),
            "units": self.manifest["units"],
            "shards": len(self.objects),
            "grasps": self.manifest["grasps"],
            "images": self.manifest["images"],
            "labels": labels,
            "fractions": {k: v / total for k, v in labels.items()},
            "bytes": size,
            "camera": self.manifest["config"]["camera"],
        }

    def close(self) -> None:
        for f in self._files.values():
            f.close()
        self._files = {}

    def __getstate__(self):  # pickled into DataLoader workers without open files
        d = dict(self.__dict__)
        d["_files"], d["_cache"] = {}, {}
        return d


@dataclass
class Splits:
    """Which objects, images and grasps each part uses (indices into the dataset)."""

    seed: int
    min_robust: int
    seen: list[int]  #: object indices (in GraspData order)
    unseen: list[int]
    image_train: dict[int, list[int]] = field(default_factory=dict)  #: per seen object
    image_test: dict[int, list[int]] = field(default_factory=dict)
    grasp_train: dict[int, list[int]] = field(default_factory=dict)  #: balanced robust + failed
    grasp_test: dict[int, list[int]] = field(default_factory=dict)
    grasp_unseen: dict[int, list[int]] = field(default_factory=dict)  #: balanced, unseen objects

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> Splits:
        d = json.loads(text)
        for k in ("image_train", "image_test", "grasp_train", "grasp_test", "grasp_unseen"):
            d[k] = {int(a): b for a, b in d[k].items()}
        return cls(**d)


def _split(rng: np.random.Generator, idx: np.ndarray, test: float) -> tuple[np.ndarray, np.ndarray]:
    idx = rng.permutation(idx)
    n_test = round(len(idx) * float(test))
    if len(idx) >= 2:
        n_test = min(max(n_test, 1), len(idx) - 1)
    return np.sort(idx[n_test:]), np.sort(idx[:n_test])


def balance(rng: np.random.Generator, labels: np.ndarray, idx: np.ndarray, robust: int, failed: int) -> list[int]:
    """The robust and failed grasps among `idx`, the larger class undersampled to the smaller's size."""
    r = idx[labels[idx] == robust]
    f = idx[labels[idx] == failed]
    n = min(len(r), len(f))
    r = rng.choice(r, size=n, replace=False) if len(r) > n else r
    f = rng.choice(f, size=n, replace=False) if len(f) > n else f
    return sorted(int(x) for x in np.concatenate([r, f]))


def make_splits(
    data: GraspData,
    seed: int = 0,
    min_robust: int = 10,
    object_test: float = 0.1,
    image_test: float = 0.1,
    grasp_test: float = 0.1,
) -> Splits:
    """The paper's splits, deterministic from `seed`."""
    robust, failed = data.label_code(ROBUST), data.label_code(FAILED)
    keep = [i for i in range(len(data)) if int((data.labels(i) == robust).sum()) >= min_robust]
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    seen, unseen = _split(rng, np.array(keep, dtype=int), object_test) if keep else (np.zeros(0, int), np.zeros(0, int))
    s = Splits(seed, min_robust, [int(i) for i in seen], [int(i) for i in unseen])
    for i in s.seen:
        r = np.random.default_rng(np.random.SeedSequence([seed, 1, i]))
        labels = data.labels(i)
        itr, ite = _split(r, np.arange(len(data.rotations(i))), image_test)
        gtr, gte = _split(r, np.flatnonzero((labels == robust) | (labels == failed)), grasp_test)
        s.image_train[i], s.image_test[i] = itr.tolist(), ite.tolist()
        s.grasp_train[i], s.grasp_test[i] = (
            balance(r, labels, gtr, robust, failed),
            balance(r, labels, gte, robust, failed),
        )
    for i in s.unseen:
        r = np.random.default_rng(np.random.SeedSequence([seed, 2, i]))
        labels = data.labels(i)
        s.grasp_unseen[i] = balance(r, labels, np.arange(len(labels)), robust, failed)
    return s


#: The evaluation parts: (objects, images, grasps).
PARTS = {
    "train": ("seen", "image_train", "grasp_train"),
    "image_train/grasp_test": ("seen", "image_train", "grasp_test"),
    "image_test/grasp_train": ("seen", "image_test", "grasp_train"),
    "image_test/grasp_test": ("seen", "image_test", "grasp_test"),
    "unseen": ("unseen", None, "grasp_unseen"),
}


def sample_pose(data: GraspData, i: int, image: int, grasp: int, encoding: str = "rpy") -> np.ndarray:
    """The CNN pose features of grasp `grasp` of object i seen in image `image`."""
    from .poses import encode

    return encode(data.object_in_camera(i)[image] @ data.poses(i)[grasp], encoding)


try:
    from torch.utils.data import Dataset as _TorchDataset
except ImportError:  # pragma: no cover - torch is a dependency, but keep reading usable without it
    _TorchDataset = object  # type: ignore[misc,assignment]  # a plain base class when torch is absent


class GraspDataset(_TorchDataset):
    """(depth (1,H,W) float32, pose features (d,) float32, label int64) samples of one part.

    Index space: every (image, grasp) pair of each object in the part; index k maps to a pair
    without building the list. Use a RandomSampler (or `sampler()` below) to draw pairs."""

    def __init__(self, data: GraspData | str | Path, splits: Splits, part: str = "train", encoding: str = "rpy"):
        if part not in PARTS:
            raise ValueError(f"unknown part {part!r}; known: {sorted(PARTS)}")
        self.data = data if isinstance(data, GraspData) else GraspData(data)
        self.part, self.encoding = part, encoding
        objs, images, grasps = PARTS[part]
        self.robust = self.data.label_code(ROBUST)
        self.objects = list(getattr(splits, objs))
        self.images = [
            np.asarray(getattr(splits, images)[i] if images else np.arange(len(self.data.rotations(i))), dtype=np.int64)
            for i in self.objects
        ]
        self.grasps = [np.asarray(getattr(splits, grasps)[i], dtype=np.int64) for i in self.objects]
        sizes = np.array([len(a) * len(b) for a, b in zip(self.images, self.grasps, strict=True)], dtype=np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])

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
        import torch

        from .poses import encode

        loc = np.array([self.locate(int(k)) for k in ks], dtype=np.int64).reshape(-1, 3)
        keys, first, image = np.unique(loc[:, 0] * (1 << 32) + loc[:, 1], return_index=True, return_inverse=True)
        depth = np.empty((len(keys), 1, *self.data.camera.shape), dtype=np.float32)
        pose = np.empty((len(loc), ENCODING_DIMS[self.encoding]), dtype=np.float32)
        label = np.empty(len(loc), dtype=np.int64)
        uobj, uimg = loc[first, 0], loc[first, 1]
        for i in np.unique(loc[:, 0]):
            u = np.flatnonzero(uobj == i)
            depth[u, 0] = self.data.depths(int(i), uimg[u])
            sel = np.flatnonzero(loc[:, 0] == i)
            img, gr = loc[sel, 1], loc[sel, 2]
            pose[sel] = encode(self.data.object_in_camera(int(i))[img] @ self.data.poses(int(i))[gr], self.encoding)
            label[sel] = self.data.labels(int(i))[gr] == self.robust
        return (
            torch.from_numpy(depth),
            torch.from_numpy(image.reshape(-1).astype(np.int64)),
            torch.from_numpy(pose),
            torch.from_numpy(label),
        )


class ImageBatches(_TorchDataset):
    """A GraspDataset whose DataLoader batches are `GraspDataset.batch` tuples (use with
    `collate_fn=grasp6d.dataset.as_batch` and a batch sampler or `batch_size`)."""

    def __init__(self, ds: GraspDataset):
        self.ds = ds

    def __len__(self) -> int:
        return len(self.ds)

    def __getitems__(self, ks):
        return self.ds.batch(ks)


def as_batch(b):
    """The DataLoader collate function of `ImageBatches`: the batch is already whole."""
    return b


def info_main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d dataset info", description="Summarise a dataset folder.")
    ap.add_argument("root", type=Path)
    ap.add_argument("--json", type=Path, help="write the summary as JSON")
    a = ap.parse_args(argv)
    try:
        info = GraspData(a.root).info()
    except FileNotFoundError as e:
        print(f"grasp6d dataset info: {e}", file=sys.stderr)
        return 2
    print(f"dataset {info['root']} (config {info['config_hash']}, grasp6d {info['code_version']})")
    print(
        f"  objects {info['objects']} of {info['units']} ({info['skipped']} skipped), shards {info['shards']}, {info['bytes'] / 1e6:.1f} MB"
    )
    print(f"  grasps {info['grasps']}, images {info['images']}")
    for k, v in info["labels"].items():
        print(f"  {k:<8} {v:>10}  {100 * info['fractions'][k]:5.1f} %")
    if a.json:
        a.json.write_text(json.dumps(info, indent=2))
    return 0


def show_main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="grasp6d dataset show",
        description="Draw one sample: its depth image with the grasp on it, beside hand and object.",
    )
    ap.add_argument("root", type=Path)
    ap.add_argument("--sample", type=int, default=0, help="index into the training part (seed 0 splits)")
    ap.add_argument("--part", default="train", choices=sorted(PARTS))
    ap.add_argument("--min-robust", type=int, default=10, help="objects need this many robust grasps (the paper: 10)")
    ap.add_argument("--out", type=Path, default=Path("sample.png"))
    a = ap.parse_args(argv)
    from .viz import sample_figure

    data = GraspData(a.root)
    ds = GraspDataset(data, make_splits(data, min_robust=a.min_robust), a.part)
    if not 0 <= a.sample < len(ds):
        print(
            f"grasp6d dataset show: sample {a.sample} is outside the {a.part!r} part ({len(ds)} samples)",
            file=sys.stderr,
        )
        return 2
    i, image, grasp = ds.locate(a.sample)
    path = sample_figure(data, i, image, grasp, a.out)
    print(
        f"object {data.objects[i]['name']}, image {image}, grasp {grasp} ({data.label_names[data.labels(i)[grasp]]}) -> {path}"
    )
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    cmds = {"info": info_main, "show": show_main}
    if not argv or argv[0] not in cmds:
        print("usage: grasp6d dataset {info,show} DIR [options]", file=sys.stderr)
        return 2
    return cmds[argv[0]](argv[1:])
