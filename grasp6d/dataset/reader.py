"""Reading a dataset folder made by `grasp6d generate` (the format: `grasp6d.dataset.schema`)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from ..geometry.depth import Camera, object_in_camera
from ..geometry.hand import Hand
from ..objects.mesh import Object
from ..poses import encode
from .schema import MANIFEST, digest


class DatasetFolder:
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

    def is_named(self, data_hash: str | None) -> bool:
        """Whether `data_hash` names this data: its configuration hash, or a former one (what a
        model, a checkpoint or soft labels made before the data was renamed record)."""
        return data_hash is not None and (
            data_hash == self.manifest["config_hash"] or data_hash in self.manifest.get("former_hashes", [])
        )

    @property
    def is_complete(self) -> bool:
        """Whether every object of the configuration has its shard (or skip record)."""
        return self.manifest["done"] == self.manifest["units"]

    @property
    def objects_digest(self) -> str:
        """Which objects the folder holds (units and shards): splits index objects in this order,
        so the same configuration with objects added or missing is other data to them."""
        return digest([(o["unit"], o["shard"]) for o in self.objects])

    def holds(self, record: dict) -> bool:
        """Whether this folder holds the data a record names (a model's provenance, a checkpoint):
        `data_hash`, and `data_objects` (the objects digest; a record without one was made before
        it was kept, on a complete dataset)."""
        if not self.is_named(record.get("data_hash")):
            return False
        if "data_objects" in record:
            return record["data_objects"] == self.objects_digest
        return self.is_complete

    def check_holds(self, record: dict, what: str) -> bool:
        """`holds(record)`, refusing data of the record's configuration with other objects (a
        generation not yet finished, or grown since): indices into it would name other objects."""
        held = self.holds(record)
        if not held and self.is_named(record.get("data_hash")):
            raise ValueError(
                f"{self.root} has the configuration of the data {what} was made on, but other objects "
                f"({self.manifest['done']} of {self.manifest['units']} units done): finish its generation "
                "(rerun `grasp6d generate`) or use the data it was made on"
            )
        return held

    @property
    def camera(self) -> Camera:
        return Camera.from_dict(self.manifest["config"]["camera"])

    def hand(self) -> Hand:
        """The hand the grasps were simulated with (the configuration's record; none: the paper's)."""
        return Hand.from_record(self.manifest["config"].get("hand"))

    @property
    def label_names(self) -> list[str]:
        if not self.objects:
            return []
        return json.loads(self._file(0).attrs["label_names"])

    def __len__(self) -> int:
        return len(self.objects)

    def key(self, i: int) -> str:
        """Object i's name unique in this folder, its shard's (unit number and name): names alone
        repeat when sources are joined with `+`."""
        return Path(self.objects[i]["shard"]).stem

    def _file(self, i: int) -> h5py.File:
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
        """Object i's grasp labels (n,), codes of `label_names`."""
        return self.array(i, "grasps/label")

    def label_code(self, name: str) -> int:
        """The code of a label name in this dataset's files (which name their labels)."""
        return self.label_names.index(name)

    def poses(self, i: int) -> np.ndarray:
        """Object i's grasp poses (n, 4, 4), the hand in the object frame."""
        return self.array(i, "grasps/poses")

    def rotations(self, i: int) -> np.ndarray:
        """Object i's image orientations (images, 3, 3), one per depth image."""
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
            # one raw chunk per image, read directly: h5py's fancy indexing is much slower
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
            self._cache[key] = object_in_camera(self.rotations(i), self.camera)
        return self._cache[key]

    def mesh(self, i: int) -> Object:
        """The object of shard i as a grasp6d.Object (object frame)."""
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
            "former_hashes": self.manifest.get("former_hashes", []),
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
        """Closes the open shard files (they reopen when next read)."""
        for f in self._files.values():
            f.close()
        self._files = {}

    def __getstate__(self):  # pickled into DataLoader workers without open files
        d = dict(self.__dict__)
        d["_files"], d["_cache"] = {}, {}
        return d


def sample_pose(data: DatasetFolder, i: int, image: int, grasp: int, encoding: str = "rpy") -> np.ndarray:
    """The CNN pose features of grasp `grasp` of object i seen in image `image` (paper IV.A: the
    grasp expressed in that image's camera frame)."""
    return encode(data.object_in_camera(i)[image] @ data.poses(i)[grasp], encoding)
