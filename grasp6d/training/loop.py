"""Training the mix-in CNN (paper IV.A) on a generated dataset, resumable exactly.

Data: the paper's splits (`grasp6d.dataset.splits`), recorded in ``RUN/splits.json`` so that
evaluation uses exactly the objects, images and grasps training never saw. An epoch visits every
training grasp once, each paired with a random training image of its object (`EpochSampler`);
the order comes from (seed, epoch) alone, so a run is reproducible and the sampler can restart at
any position. After every epoch the five parts are measured on fixed draws
(`grasp6d.model.measure`).

Exact resume: ``RUN/checkpoint.pt`` holds the model, the optimizer, the torch RNG states, the
epoch and the sampler position, the running sums of the epoch and the metric history. It is
written at the end of every epoch, periodically within one, and on Ctrl-C / SIGTERM; rerunning
the same command resumes, and on the CPU with deterministic settings the final weights equal
those of an uninterrupted run.

Outputs in RUN: ``model.safetensors`` (+ ``model.json``; the latest epoch), ``checkpoint.pt``,
``train_config.json``, ``splits.json``, ``metrics.csv`` and ``metrics.jsonl`` (one row per epoch),
``tensorboard/`` when TensorBoard is installed.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from .._internal.io import write_atomic
from ..dataset.reader import DatasetFolder
from ..dataset.splits import PARTS, Splits, make_splits
from ..labels import ROBUST_CLASS
from ..model.files import load_model, model_path, save_model, weights_digest
from ..model.measure import predict_part, roc_auc
from ..model.network import MixinCNN, ModelConfig, model_summary
from .checkpoint import CHECKPOINT, load_checkpoint, rng_state, save_checkpoint, set_rng_state
from .config import TrainConfig, default_workers
from .metrics import Tensorboard, write_metrics
from .samples import EpochSampler, ImageBatches, PairDataset, as_batch, worker_init

SPLITS = "splits.json"
TRAIN_CONFIG = "train_config.json"


def set_threads(threads: int | None) -> int:
    """torch intra-op threads: `threads` or every core (one process computes; loader workers use 1)."""
    n = threads or os.cpu_count() or 1
    torch.set_num_threads(n)
    return n


def learning_rate(cfg: TrainConfig, step: int, total: int) -> float:
    """The learning rate of step `step` (0-based) of `total` (a pure function: resumable)."""
    if cfg.schedule == "constant":
        return cfg.lr
    warm = min(500, int(cfg.warmup_fraction * total))
    if step < warm:
        return cfg.lr * (step + 1) / warm
    t = (step - warm) / max(total - warm - 1, 1)
    lo = cfg.min_lr_factor
    return cfg.lr * (lo + (1 - lo) * 0.5 * (1 + math.cos(math.pi * min(t, 1.0))))


def make_optimizer(model: nn.Module, lr: float = 1e-3, weight_decay: float = 1e-4) -> torch.optim.Optimizer:
    """AdamW; no weight decay on biases."""
    decay = [p for n, p in model.named_parameters() if p.dim() > 1]
    rest = [p for n, p in model.named_parameters() if p.dim() <= 1]
    return torch.optim.AdamW(
        [{"params": decay, "weight_decay": weight_decay}, {"params": rest, "weight_decay": 0.0}], lr=lr
    )


def train_step(
    model: MixinCNN,
    optimizer: torch.optim.Optimizer,
    depth: torch.Tensor,
    pose: torch.Tensor,
    label: torch.Tensor,
    image: torch.Tensor | None = None,
) -> tuple[float, int]:
    """One optimisation step on a batch: (mean cross-entropy, number of correct predictions).
    `label` is the robust class (int64) or, for soft labels, P(robust) (float; "correct" then
    means on the side of 0.5 the soft label is).

    With `image` (B,), `depth` holds each distinct image once and sample j uses depth[image[j]]:
    the same loss as on the expanded batch, with one convolutional pass per image."""
    logits = model(depth, pose) if image is None else model.head(model.features(depth)[image], pose)
    if label.is_floating_point():  # soft labels: P(robust), the target distribution over the two classes
        loss = nn.functional.cross_entropy(logits, torch.stack([1 - label, label], 1).to(logits.dtype))
        label = (label > 0.5).long()
    else:
        loss = nn.functional.cross_entropy(logits, label)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()
    return float(loss.detach()), int((logits.detach().argmax(1) == label).sum())


@torch.no_grad()
def predict(model, loader, device) -> tuple[np.ndarray, np.ndarray]:
    """P(robust) and labels over a loader of (depth, pose, label) batches."""
    was = model.training
    model.eval()
    probs, labels = [], []
    for depth, pose, label in loader:
        logits = model(depth.to(device, non_blocking=True), pose.to(device, non_blocking=True))
        probs.append(torch.softmax(logits, 1)[:, ROBUST_CLASS].float().cpu().numpy())
        labels.append(label.numpy())
    model.train(was)
    if not probs:
        return np.zeros(0, np.float32), np.zeros(0, np.int64)
    return np.concatenate(probs), np.concatenate(labels)


class Interrupted(Exception):
    """A run stopped early, by a signal or by max_steps, after writing its checkpoint."""

    pass


def _new_sums() -> dict:
    return {"loss": 0.0, "correct": 0, "n": 0, "robust": 0, "seconds": 0.0}


@dataclass
class _Run:
    """A run between its phases: what it trains on, and where it stands."""

    cfg: TrainConfig
    dir: Path
    device: torch.device
    data: DatasetFolder
    splits: Splits
    samples: PairDataset
    model: MixinCNN
    optimizer: torch.optim.Optimizer
    steps_per_epoch: int
    total_steps: int
    epoch: int = 0
    pos: int = 0  #: steps done in the current epoch
    step: int = 0  #: steps done in all
    history: list[dict] = field(default_factory=list)
    sums: dict = field(default_factory=_new_sums)

    @property
    def init(self) -> str | None:
        """The digest of the weights the run started from (`cfg.init`; None: `cfg.seed`'s)."""
        return _init_digest(self.model)

    @property
    def data_hash(self) -> str:
        return self.data.manifest["config_hash"]

    def checkpoint(self) -> None:
        save_checkpoint(
            self.dir / CHECKPOINT,
            {
                "format": 1,
                "config": json.dumps(self.cfg.result_dict()),
                "data_hash": self.data_hash,
                "data_objects": self.data.objects_digest,
                "init": self.init,
                "epochs": self.cfg.epochs,
                "epoch": self.epoch,
                "pos": self.pos,
                "step": self.step,
                "sums": self.sums,
                "history": self.history,
                "model": self.model.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "rng": rng_state(self.device),
            },
        )

    def summary(self, finished: bool, new_epochs: int) -> dict:
        out = {
            "run": str(self.dir),
            "finished": finished,
            "epoch": self.epoch,
            "step": self.step,
            "history": self.history,
            "new_epochs": new_epochs,
        }
        if finished:
            out["model"] = str(self.dir / "model.safetensors")
        return out


def _resolve_device(name: str) -> torch.device:
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(
            f"--device {name} asked for, but torch sees no CUDA GPU (torch {torch.__version__}, cuda build {torch.version.cuda})"
        )
    return torch.device(name)


def _set_determinism(cfg: TrainConfig, device: torch.device) -> None:
    if cfg.deterministic:
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.backends.cudnn.benchmark = False
        torch.backends.cudnn.deterministic = True
        if device.type == "cuda":
            os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")


def _open_run(cfg: TrainConfig, data: DatasetFolder, init: str | None) -> tuple[Path, dict | None, Splits]:
    """The run folder, its checkpoint (None for a new run) and its splits, checked against `cfg`,
    `data` and `init` (the digest of the starting weights); writes the splits of a new run and the
    run's configuration."""
    data_hash = data.manifest["config_hash"]
    run = Path(cfg.out)
    run.mkdir(parents=True, exist_ok=True)
    ckpt_path = run / CHECKPOINT
    state = load_checkpoint(ckpt_path) if ckpt_path.exists() else None
    if state is not None:
        old = json.loads(state["config"])
        # a setting newer than the checkpoint counts as its default
        defaults = TrainConfig.defaults()
        diff = {k: (old.get(k, defaults[k]), v) for k, v in cfg.result_dict().items() if old.get(k, defaults[k]) != v}
        if diff:
            raise ValueError(
                f"{run} holds a run with other settings {diff} (saved, now); use another --out or the same options to resume"
            )
        if not data.check_holds(state, f"the run {run}"):
            raise ValueError(f"{run} was trained on data {state['data_hash']}, --data {cfg.data} is {data_hash}")
        if state.get("init") != init:
            raise ValueError(
                f"{run} started from the weights {state.get('init') or 'of --seed'}, --init gives {init or 'none'}; "
                "use another --out or the same --init to resume"
            )
        splits = Splits.from_json((run / SPLITS).read_text())
    else:
        if (run / SPLITS).exists() or (run / "metrics.jsonl").exists():
            raise ValueError(f"{run} holds files of a run without its checkpoint; use an empty --out")
        splits = make_splits(data, seed=cfg.split_seed, min_robust=cfg.min_robust, loose=cfg.negatives != "failed")
        write_atomic(run / SPLITS, splits.to_json())
    write_atomic(run / TRAIN_CONFIG, json.dumps({**cfg.to_dict(), "data_hash": data_hash, "argv": sys.argv}, indent=1))
    return run, state, splits


def _training_splits(cfg: TrainConfig, splits: Splits) -> Splits:
    """The splits whose train part the run learns: the paper's, or with loose grasps among the
    negatives (`cfg.negatives`); the measured parts stay the paper's either way."""
    if cfg.negatives == "failed":
        return splits
    if not splits.grasp_train_loose:
        raise ValueError("the run's splits.json has no loose training grasps (made for negatives='failed')")
    return dataclasses.replace(splits, grasp_train=splits.grasp_train_loose)


def _build_model(cfg: TrainConfig, data: DatasetFolder, run: Path, device: torch.device) -> MixinCNN:
    """The network of `cfg` for the data's camera, initialised from `cfg.seed`."""
    torch.manual_seed(cfg.seed)
    arch = {k: list(getattr(cfg, k)) for k in ("conv_channels", "fc_hidden") if getattr(cfg, k) is not None}
    hand = data.hand()
    mcfg = ModelConfig.from_camera(
        data.camera,
        hand=None if hand.is_default else hand.record(),
        encoding=cfg.encoding,
        activation=cfg.activation,
        dropout=cfg.dropout,
        **arch,
        # the folders by name only: the weights travel, this machine's paths must not
        provenance={
            "data_hash": data.manifest["config_hash"],
            "data_objects": data.objects_digest,
            "data": Path(cfg.data).resolve().name,
            "split_seed": cfg.split_seed,
            "min_robust": cfg.min_robust,
            "run": Path(run).resolve().name,
        },
    )
    model = MixinCNN(mcfg)
    if cfg.init is not None:  # the provenance keeps its digest: `_init_digest`
        model.config.provenance["init"] = _init_from(cfg, model, data)
    if cfg.channels_last:
        model.use_channels_last()
    return model.to(device)


#: what an init model's config must share with the run's network for its weights to mean the same
_INIT_MUST_MATCH = (
    "image_height",
    "image_width",
    "encoding",
    "conv_channels",
    "conv_kernels",
    "fc_hidden",
    "activation",
    "depth_offset",
    "depth_scale",
    "pose_offset",
    "pose_scale",
    "camera",
    "hand",
)


def _init_from(cfg: TrainConfig, model: MixinCNN, data: DatasetFolder) -> dict:
    """Copies the weights of the model `cfg.init` into `model`; returns what the provenance keeps
    of it. Refuses another network, camera or hand, and a model trained on this data with other
    splits: this run would train on its test parts."""
    path = model_path(str(cfg.init))
    start = load_model(path)
    mine, its = model.config.to_dict(), start.config.to_dict()
    diff = {k: (its[k], mine[k]) for k in _INIT_MUST_MATCH if its[k] != mine[k]}
    if diff:
        raise ValueError(
            f"--init {cfg.init} is another network than this run's: {diff} (its, this run's); "
            "pass the options it was trained with"
        )
    prov = dict(start.config.provenance or {})
    if data.check_holds(prov, f"--init {cfg.init}") and (prov.get("split_seed"), prov.get("min_robust")) != (
        cfg.split_seed,
        cfg.min_robust,
    ):
        raise ValueError(
            f"--init {cfg.init} was trained on this data with --split-seed {prov.get('split_seed')} --min-robust "
            f"{prov.get('min_robust')}: other splits would train on its test parts; pass those"
        )
    model.load_state_dict(start.state_dict())
    return {"digest": weights_digest(path), "file": f"{path.parent.name}/{path.name}", "provenance": prov}


def _init_digest(model: MixinCNN) -> str | None:
    """The digest of the weights `model` started from (None: its seed's initialisation)."""
    return model.config.provenance.get("init", {}).get("digest")


def _prepare(cfg: TrainConfig, log: Callable[[str], None]) -> tuple[_Run, dict | None, int]:
    """Everything a run needs before its first step: (run, checkpoint or None, torch threads)."""
    cfg.validate()
    device = _resolve_device(cfg.device)
    threads = set_threads(cfg.threads)
    _set_determinism(cfg, device)
    data = DatasetFolder(cfg.data)
    if len(data) == 0:
        raise ValueError(f"dataset {cfg.data} has no objects")
    model = _build_model(cfg, data, Path(cfg.out), device)  # refuses a bad --init before anything is written
    run_dir, state, splits = _open_run(cfg, data, _init_digest(model))
    samples = PairDataset(data, _training_splits(cfg, splits), "train", cfg.encoding, soft=cfg.target == "soft")
    if len(samples) == 0:
        n_ok = len(splits.seen) + len(splits.unseen)
        raise ValueError(
            f"no training samples in {cfg.data}: {n_ok} of {len(data)} objects have >= {cfg.min_robust} robust grasps "
            f"and {len(splits.seen)} are seen (lower --min-robust or generate more grasps)"
        )
    optimizer = make_optimizer(model, cfg.lr, cfg.weight_decay)
    length = EpochSampler(samples, cfg.seed, 0, cfg.samples_per_epoch, group=cfg.grasps_per_image).length
    steps_per_epoch = math.ceil(length / cfg.batch)
    r = _Run(
        cfg, run_dir, device, data, splits, samples, model, optimizer, steps_per_epoch, steps_per_epoch * cfg.epochs
    )
    return r, state, threads


def _restore(r: _Run, state: dict | None, threads: int, log: Callable[[str], None]) -> None:
    """Resumes `r` from its checkpoint, or announces a new run."""
    cfg = r.cfg
    if state is None:
        log(model_summary(r.model))
        if cfg.init is not None:
            log(f"weights from {cfg.init} (digest {r.init}); optimiser and learning-rate schedule start afresh")
        log(
            f"{len(r.splits.seen)} seen / {len(r.splits.unseen)} unseen objects; "
            f"{EpochSampler(r.samples, cfg.seed, 0).pass_len} training grasps; "
            f"{r.steps_per_epoch} steps of {cfg.batch} per epoch; threads {threads}; device {r.device}"
        )
        return
    r.model.load_state_dict(state["model"])
    r.optimizer.load_state_dict(state["optimizer"])
    r.epoch, r.pos, r.step = int(state["epoch"]), int(state["pos"]), int(state["step"])
    r.sums, r.history = dict(state["sums"]), list(state["history"])
    set_rng_state(state["rng"], r.device)
    if int(state.get("epochs", cfg.epochs)) != cfg.epochs:
        log(
            f"note: --epochs {cfg.epochs} differs from the run's {state['epochs']}: the learning-rate schedule of the remaining "
            "steps follows the new total (the result differs from an uninterrupted run of either length)"
        )
    log(f"resuming {r.dir} at epoch {r.epoch + 1}, step {r.pos} of {r.steps_per_epoch} ({r.step} steps done)")


@contextmanager
def _stop_on_signals() -> Iterator[dict]:
    """{"signal": None}, set to the number of a SIGTERM or SIGINT received meanwhile."""
    stop: dict[str, Any] = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    old_handlers = {}
    if hasattr(signal, "SIGTERM"):
        try:
            old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        except ValueError:  # not the main thread: no handlers
            old_handlers = {}
    try:
        yield stop
    finally:
        for s, h in old_handlers.items():
            signal.signal(s, h)


def _loader(r: _Run, generator: torch.Generator) -> torch.utils.data.DataLoader:
    """The batches of the rest of the current epoch (`generator`: the loader's own, for its
    workers' seeds; the samples' order is the sampler's)."""
    cfg = r.cfg
    workers = default_workers() if cfg.workers is None else cfg.workers
    sampler = EpochSampler(
        r.samples, cfg.seed, r.epoch, cfg.samples_per_epoch, start=r.pos * cfg.batch, group=cfg.grasps_per_image
    )
    return torch.utils.data.DataLoader(
        ImageBatches(r.samples),
        batch_size=cfg.batch,
        sampler=sampler,
        collate_fn=as_batch,
        num_workers=workers,
        pin_memory=r.device.type == "cuda",
        worker_init_fn=worker_init if workers else None,
        generator=generator,
        persistent_workers=False,
    )


class _Epochs:
    """The epochs of a run, step by step, with its progress bar, TensorBoard and checkpoints."""

    def __init__(self, r: _Run, tb: Tensorboard, bar, stop: dict, log: Callable[[str], None]):
        self.r, self.tb, self.bar, self.stop, self.log = r, tb, bar, stop, log
        self.last_checkpoint = time.monotonic()
        self.generator = torch.Generator()

    def run_epoch(self) -> None:
        """The steps of the rest of the current epoch; raises Interrupted on a signal or max_steps."""
        r, cfg = self.r, self.r.cfg
        pin = r.device.type == "cuda"
        t_epoch = time.perf_counter()
        for depth, image, pose, label in _loader(r, self.generator):
            t0 = time.perf_counter()
            for g in r.optimizer.param_groups:
                g["lr"] = learning_rate(cfg, r.step, r.total_steps)
            loss, correct = train_step(
                r.model,
                r.optimizer,
                depth.to(r.device, non_blocking=pin),
                pose.to(r.device, non_blocking=pin),
                label.to(r.device, non_blocking=pin),
                image=image.to(r.device, non_blocking=pin),
            )
            if not math.isfinite(loss):
                raise FloatingPointError(f"training loss became {loss} at step {r.step}; lower --lr")
            self._count(loss, correct, label, time.perf_counter() - t0)
            if self.stop["signal"] is not None or (cfg.max_steps is not None and r.step >= cfg.max_steps):
                r.sums["seconds"] += time.perf_counter() - t_epoch
                r.checkpoint()
                why = (
                    f"signal {self.stop['signal']}" if self.stop["signal"] is not None else f"max steps {cfg.max_steps}"
                )
                raise Interrupted(why)
            if self._checkpoint_due() and r.pos < r.steps_per_epoch:
                r.sums["seconds"] += time.perf_counter() - t_epoch
                t_epoch = time.perf_counter()
                r.checkpoint()
                self.last_checkpoint = time.monotonic()
        r.sums["seconds"] += time.perf_counter() - t_epoch

    def _count(self, loss: float, correct: int, label: torch.Tensor, seconds: float) -> None:
        r, n = self.r, len(label)
        r.sums["loss"] += loss * n
        r.sums["correct"] += correct
        r.sums["n"] += n
        r.sums["robust"] += label.sum().item()  # soft labels: the expected robust count
        r.pos += 1
        r.step += 1
        self.tb.scalar("train/loss", loss, r.step)
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_description(f"train epoch {r.epoch + 1}/{r.cfg.epochs}")
            self.bar.set_postfix(
                loss=f"{r.sums['loss'] / r.sums['n']:.4f}",
                acc=f"{r.sums['correct'] / r.sums['n']:.3f}",
                rate=f"{n / max(seconds, 1e-9):.1f}/s",
                refresh=False,
            )

    def _checkpoint_due(self) -> bool:
        cfg = self.r.cfg
        return bool(
            (cfg.checkpoint_every and self.r.pos % cfg.checkpoint_every == 0)
            or (cfg.checkpoint_minutes and time.monotonic() - self.last_checkpoint > 60 * cfg.checkpoint_minutes)
        )

    def end_epoch(self) -> None:
        """The epoch's metrics row, the parts measured, the files written, the next epoch set up."""
        r, cfg = self.r, self.r.cfg
        s = r.sums
        row = {
            "epoch": r.epoch + 1,
            "step": r.step,
            "lr": learning_rate(cfg, r.step - 1, r.total_steps),
            "train_loss": s["loss"] / max(s["n"], 1),
            "train_accuracy": s["correct"] / max(s["n"], 1),
            "train_robust_fraction": s["robust"] / max(s["n"], 1),
            "samples": s["n"],
            "seconds": s["seconds"],
            "samples_per_second": s["n"] / max(s["seconds"], 1e-9),
        }
        t_eval = time.perf_counter()
        row |= self._measure_parts()
        r.model.train()
        row["eval_seconds"] = time.perf_counter() - t_eval
        for k in ("train_loss", "train_accuracy", "lr"):
            self.tb.scalar(f"epoch/{k}", row[k], r.step)
        r.history.append(row)
        if self.bar is not None:
            self.bar.write(" ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
        else:
            self.log(json.dumps(row))
        r.epoch, r.pos, r.sums = r.epoch + 1, 0, _new_sums()
        write_metrics(r.dir, r.history)
        meta = {"epoch": r.epoch, "step": r.step, "metrics": row, "train_config": cfg.result_dict()}
        save_model(r.model, r.dir, metadata=meta)
        r.checkpoint()
        self.last_checkpoint = time.monotonic()

    def _measure_parts(self) -> dict:
        """Accuracy, loss and AUC of every part on the same draws every epoch (features once per image)."""
        r, cfg, row = self.r, self.r.cfg, {}
        for part in PARTS:
            m = predict_part(
                r.model, r.data, r.splits, part, cfg.eval_images, cfg.eval_grasps, seed=cfg.seed, device=r.device
            )
            p, y = m["p"], m["y"]
            if not len(y):
                continue
            # the part "train" by its cell's name, beside (not over) the epoch's own train_* figures
            key = "image_train_grasp_train" if part == "train" else part.replace("/", "_")
            row[f"{key}_accuracy"] = float(((p >= 0.5) == (y == 1)).mean())
            row[f"{key}_loss"] = float(-np.mean(np.log(np.clip(np.where(y == 1, p, 1 - p), 1e-7, 1))))
            row[f"{key}_auc"] = roc_auc(p, y)
            self.tb.scalar(f"eval/{key}_accuracy", row[f"{key}_accuracy"], r.step)
        return row


def train(cfg: TrainConfig, progress: bool = True, log: Callable[[str], None] | None = None) -> dict:
    """Trains (or resumes) the run `cfg.out`; returns a summary (last epoch's metrics, paths).

    Raises ValueError for bad configurations and data with nothing to train on."""
    log = log or (lambda m: print(m, file=sys.stderr))
    r, state, threads = _prepare(cfg, log)
    _restore(r, state, threads, log)
    tb = Tensorboard(r.dir / "tensorboard", purge_step=r.step if r.step else None, log=log)
    bar = None
    if progress:
        bar = tqdm(
            total=r.total_steps, initial=min(r.step, r.total_steps), unit="step", dynamic_ncols=True, desc="train"
        )
    start_epoch = r.epoch
    r.model.train()
    try:
        with _stop_on_signals() as stop:
            epochs = _Epochs(r, tb, bar, stop, log)
            while r.epoch < cfg.epochs:
                epochs.run_epoch()
                epochs.end_epoch()
    except Interrupted as e:
        log(
            f"stopped ({e}) at epoch {r.epoch + 1}, step {r.pos}; checkpoint in {r.dir / CHECKPOINT}: rerun the same command to resume"
        )
        return r.summary(False, r.epoch - start_epoch)
    finally:
        if bar is not None:
            bar.close()
        tb.close()
    if r.epoch == start_epoch:
        log(f"{r.dir} is already trained for {r.epoch} epochs (--epochs {cfg.epochs}): nothing to do")
    return r.summary(True, r.epoch - start_epoch)
