"""A training run's settings."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

from ..poses import ENCODINGS


def default_workers() -> int:
    """DataLoader workers. On <= 2 cores none: the main process reads samples far faster than a
    CPU trains on them, and a worker process would only take a core from the computation. On
    bigger machines (GPU training, thousands of samples/s) half the cores, at most 8."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return 0 if n <= 2 else min(8, n // 2)


TARGETS = ("single", "soft")  #: what the network learns (`grasp6d.dataset.soft` for soft labels)
#: the grasps a single-label run learns robust against: the paper's failed ones, or failed and
#: loose ones together (`grasp6d.dataset.splits`, grasp_train_loose)
NEGATIVES = ("failed", "failed+loose")


@dataclass
class TrainConfig:
    """A training run. Fields in RESULT_FIELDS determine the weights: a resume must keep them."""

    data: str
    out: str
    epochs: int = 10
    batch: int = 64
    lr: float = 1e-3
    weight_decay: float = 1e-4
    schedule: str = "cosine"  #: "cosine" (warm-up, then cosine to min_lr_factor * lr) or "constant"
    min_lr_factor: float = 0.02
    warmup_fraction: float = 0.02
    seed: int = 0  #: weights' initialisation, sample order, dropout
    split_seed: int = 0  #: make_splits seed
    min_robust: int = 10
    encoding: str = "rpy"
    target: str = "single"  #: "single": the dataset's labels (the paper); "soft": the robust fraction of re-simulations
    negatives: str = "failed"  #: see NEGATIVES
    activation: str = "relu"
    dropout: float = 0.0
    conv_channels: list[int] | None = None  #: None: the paper's [50, 50, 50, 50] (smaller: tests, ablations)
    fc_hidden: list[int] | None = None  #: None: the paper's [1000, 100]
    samples_per_epoch: int | None = None  #: None: one pass over the training grasps
    grasps_per_image: int = 1  #: 1: every sample draws its own image (the paper); k: runs of k grasps share one image
    eval_images: int = 64  #: images per part measured after every epoch (fixed draws; see grasp6d.model.measure)
    eval_grasps: int = 64  #: grasps paired with each of them at most
    checkpoint_every: int = 0  #: steps between checkpoints within an epoch (0: off)
    checkpoint_minutes: float = 10.0  #: minutes between checkpoints within an epoch (0: off)
    device: str = "cpu"
    workers: int | None = None
    threads: int | None = None  #: torch intra-op threads (default: all cores)
    deterministic: bool = True
    channels_last: bool = True
    max_steps: int | None = None  #: stop (with a checkpoint) after this many steps in all (tests, budgets)
    #: a model (file or folder) whose weights start the run instead of `seed`'s initialisation:
    #: fine-tuning, or more epochs for a model whose checkpoint is gone (a resume checks its digest)
    init: str | None = None

    RESULT_FIELDS = (
        "batch",
        "lr",
        "weight_decay",
        "schedule",
        "min_lr_factor",
        "warmup_fraction",
        "seed",
        "split_seed",
        "min_robust",
        "encoding",
        "activation",
        "dropout",
        "conv_channels",
        "fc_hidden",
        "samples_per_epoch",
        "channels_last",
        "grasps_per_image",
        "target",
        "negatives",
    )

    def validate(self) -> None:
        """Refuses out-of-range settings and unknown choices, naming them."""
        for name in ("epochs", "batch", "grasps_per_image"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        if not (self.lr > 0 and self.weight_decay >= 0):
            raise ValueError("lr must be positive and weight_decay non-negative")
        if self.schedule not in ("cosine", "constant"):
            raise ValueError(f"schedule must be 'cosine' or 'constant', got {self.schedule!r}")
        if self.encoding not in ENCODINGS:
            raise ValueError(f"unknown pose encoding {self.encoding!r}; known: {sorted(ENCODINGS)}")
        if self.target not in TARGETS:
            raise ValueError(f"target must be one of {TARGETS}, got {self.target!r}")
        if self.negatives not in NEGATIVES:
            raise ValueError(f"negatives must be one of {NEGATIVES}, got {self.negatives!r}")
        if self.negatives != "failed" and self.target == "soft":
            raise ValueError("soft labels cover robust and failed grasps only: use negatives='failed' with them")
        if self.samples_per_epoch is not None and self.samples_per_epoch < 1:
            raise ValueError("samples_per_epoch must be positive")
        if self.device not in ("cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ValueError(f"device must be 'cpu' or 'cuda[:N]', got {self.device!r}")

    @classmethod
    def defaults(cls) -> dict:
        """Every field's default (the value of a setting a run's checkpoint predates)."""
        return {f.name: f.default for f in dataclasses.fields(cls)}

    def to_dict(self) -> dict:
        """Every field as a JSON-ready dict (the run's train_config.json)."""
        return dataclasses.asdict(self)

    def result_dict(self) -> dict:
        """The fields that determine the weights (RESULT_FIELDS), which a resume must keep."""
        return {k: getattr(self, k) for k in self.RESULT_FIELDS}
