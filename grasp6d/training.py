"""Training the mix-in CNN (paper IV.A) on a generated dataset: `grasp6d train`.

Data: the paper's rules through :func:`grasp6d.dataset.make_splits` (robust vs failed only,
balanced per object by undersampling the larger class, objects with >= 10 robust grasps, 90/10 object,
image and grasp splits), recorded in ``RUN/splits.json`` so that evaluation uses exactly the
objects, images and grasps training never saw.

An epoch (default) visits every training grasp once, each paired with a random training image of
its object (`--samples-per-epoch` changes its length: passes repeat or are cut; `--grasps-per-image k`
deals runs of k grasps that share one image, and each distinct image of a batch goes through the
convolutional stage once: the loss is the same function, the samples are less independent). The order comes
from (seed, epoch) alone, so a run is reproducible and the sampler can restart at any position.

Defaults (the paper gives none): AdamW, learning rate 1e-3 with a linear warm-up over the first
2 % of steps (at most 500) and a cosine decay to 2 % of it at the last step, weight decay 1e-4,
batch 64, cross-entropy on the 2 logits, ReLU, no dropout, 10 epochs. After every epoch each of the five
evaluation parts is measured on fixed draws of 64 images x up to 64 grasps (`--eval-images`,
`--eval-grasps`; the full Table I is `grasp6d evaluate classifier`).

Exact resume: ``RUN/checkpoint.pt`` holds the model, the optimizer, the torch RNG states, the
epoch and the sampler position, the running sums of the epoch and the metric history. It is
written atomically at the end of every epoch and periodically within one (`--checkpoint-every`
steps and/or `--checkpoint-minutes`), and on Ctrl-C / SIGTERM. Rerunning the same command resumes;
on the CPU with deterministic settings the final weights equal those of an uninterrupted run.

Outputs in RUN: ``model.safetensors`` (+ ``model.json``; the latest epoch), ``checkpoint.pt``
(weights-only loadable), ``train_config.json``, ``splits.json``, ``metrics.csv`` and
``metrics.jsonl`` (one row per epoch), ``tensorboard/`` when TensorBoard is installed.
"""

from __future__ import annotations

import argparse
import copy
import csv
import dataclasses
import hashlib
import io
import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from .generate import write_atomic

if TYPE_CHECKING:
    from .model import MixinCNN

CHECKPOINT = "checkpoint.pt"
SPLITS = "splits.json"
TRAIN_CONFIG = "train_config.json"
PARTS_EVAL = ("train", "image_train/grasp_test", "image_test/grasp_train", "image_test/grasp_test", "unseen")


def default_workers() -> int:
    """DataLoader workers. On <= 2 cores none: the loader reads about 15,000 samples/s in the main
    process (measured here, 128x128), 500x a CPU training step, and a worker process would only take
    a core from the computation (and it moves images through shared memory at about 6,500/s). On
    bigger machines (GPU training, thousands of samples/s) half the cores, at most 8."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return 0 if n <= 2 else min(8, n // 2)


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
    activation: str = "relu"
    dropout: float = 0.0
    conv_channels: list[int] | None = None  #: None: the paper's [50, 50, 50, 50] (smaller: tests, ablations)
    fc_hidden: list[int] | None = None  #: None: the paper's [1000, 100]
    samples_per_epoch: int | None = None  #: None: one pass over the training grasps
    grasps_per_image: int = 1  #: 1: every sample draws its own image (the paper); k: runs of k grasps share one image
    eval_images: int = 64  #: images per part evaluated after every epoch (fixed draws; see grasp6d.evaluation)
    eval_grasps: int = 64  #: grasps paired with each of them at most
    checkpoint_every: int = 0  #: steps between checkpoints within an epoch (0: off)
    checkpoint_minutes: float = 10.0  #: minutes between checkpoints within an epoch (0: off)
    device: str = "cpu"
    workers: int | None = None
    threads: int | None = None  #: torch intra-op threads (default: all cores)
    deterministic: bool = True
    channels_last: bool = True
    max_steps: int | None = None  #: stop (with a checkpoint) after this many steps in all (tests, budgets)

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
    )

    def validate(self) -> None:
        from .poses import ENCODINGS

        for name in ("epochs", "batch", "grasps_per_image"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        if not (self.lr > 0 and self.weight_decay >= 0):
            raise ValueError("lr must be positive and weight_decay non-negative")
        if self.schedule not in ("cosine", "constant"):
            raise ValueError(f"schedule must be 'cosine' or 'constant', got {self.schedule!r}")
        if self.encoding not in ENCODINGS:
            raise ValueError(f"unknown pose encoding {self.encoding!r}; known: {sorted(ENCODINGS)}")
        if self.samples_per_epoch is not None and self.samples_per_epoch < 1:
            raise ValueError("samples_per_epoch must be positive")
        if self.device not in ("cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ValueError(f"device must be 'cpu' or 'cuda[:N]', got {self.device!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def result_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.RESULT_FIELDS}


def set_threads(threads: int | None) -> int:
    """torch intra-op threads: `threads` or every core (one process computes; loader workers use 1)."""
    n = threads or os.cpu_count() or 1
    torch.set_num_threads(n)
    return n


def _worker_init(_):
    torch.set_num_threads(1)


class EpochSampler(torch.utils.data.Sampler):
    """The sample order of one epoch, from (seed, epoch) alone, starting at position `start`.

    One pass pairs every grasp of every training object with one random training image of that
    object; passes are shuffled and repeated (each with fresh images) or cut to `length`.
    With `group` > 1 an object's grasps are dealt in runs of `group` consecutive samples that
    share one image (the runs are shuffled, not the samples), so that a batch of B samples holds
    about B / group images and the convolutional stage runs that many times (`GraspDataset.batch`)."""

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
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, self.epoch, 0x7EA1]))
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

    With `image` (B,), `depth` holds each distinct image once and sample j uses depth[image[j]]:
    the same loss as on the expanded batch, with one convolutional pass per image."""
    logits = model(depth, pose) if image is None else model.head(model.features(depth)[image], pose)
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
        p = torch.softmax(model(depth.to(device, non_blocking=True), pose.to(device, non_blocking=True)), 1)[:, 1]
        probs.append(p.float().cpu().numpy())
        labels.append(label.numpy())
    model.train(was)
    if not probs:
        return np.zeros(0, np.float32), np.zeros(0, np.int64)
    return np.concatenate(probs), np.concatenate(labels)


def save_checkpoint(path: Path, state: dict) -> None:
    """torch.save of plain tensors, numbers, strings, lists and dicts (loadable weights-only), atomic."""
    buf = io.BytesIO()
    torch.save(state, buf)
    write_atomic(path, buf.getvalue())


def load_checkpoint(path: Path) -> dict:
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        raise RuntimeError(
            f"checkpoint {path} cannot be read ({type(e).__name__}: {e}); remove it to start over"
        ) from e


def write_metrics(run: Path, history: list[dict]) -> None:
    """metrics.jsonl and metrics.csv, rewritten from the history (idempotent across resumes)."""
    write_atomic(run / "metrics.jsonl", "".join(json.dumps(r) + "\n" for r in history))
    keys: list[str] = []
    for r in history:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    for r in history:
        w.writerow(r)
    write_atomic(run / "metrics.csv", buf.getvalue())


class _Tensorboard:
    """TensorBoard when installed; otherwise nothing (said once)."""

    def __init__(self, logdir: Path, purge_step: int | None, log):
        self.w = None
        try:
            from torch.utils.tensorboard import SummaryWriter
        except Exception:
            log(
                "TensorBoard is not installed (pip install 'grasp6d[tensorboard]'): metrics go to metrics.csv / metrics.jsonl only"
            )
            return
        self.w = SummaryWriter(str(logdir), purge_step=purge_step)

    def scalar(self, tag: str, value: float, step: int) -> None:
        if self.w is not None:
            self.w.add_scalar(tag, value, step)

    def close(self) -> None:
        if self.w is not None:
            self.w.close()


class Interrupted(Exception):
    pass


def _resolve_device(name: str) -> torch.device:
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(
            f"--device {name} asked for, but torch sees no CUDA GPU (torch {torch.__version__}, cuda build {torch.version.cuda})"
        )
    return torch.device(name)


def _rng_state(device: torch.device) -> dict:
    s = {"torch": torch.get_rng_state()}
    if device.type == "cuda":
        s["cuda"] = torch.cuda.get_rng_state(device)
    return s


def _set_rng_state(s: dict, device: torch.device) -> None:
    torch.set_rng_state(s["torch"])
    if device.type == "cuda" and "cuda" in s:
        torch.cuda.set_rng_state(s["cuda"], device)


def train(cfg: TrainConfig, progress: bool = True, log=None) -> dict:
    """Trains (or resumes) the run `cfg.out`; returns a summary (last epoch's metrics, paths).

    Raises ValueError for bad configurations and data with nothing to train on."""
    from .dataset import GraspData, GraspDataset, ImageBatches, Splits, as_batch, make_splits
    from .evaluation import predict_part, roc_auc
    from .model import MixinCNN, ModelConfig, model_summary, save_model

    log = log or (lambda m: print(m, file=sys.stderr))
    cfg.validate()
    device = _resolve_device(cfg.device)
    threads = set_threads(cfg.threads)
    if cfg.deterministic:
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.backends.cudnn.benchmark = False
        torch.backends.cudnn.deterministic = True
        if device.type == "cuda":
            os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    data = GraspData(cfg.data)
    if len(data) == 0:
        raise ValueError(f"dataset {cfg.data} has no objects")
    data_hash = data.manifest["config_hash"]
    run = Path(cfg.out)
    run.mkdir(parents=True, exist_ok=True)
    ckpt_path = run / CHECKPOINT
    state = load_checkpoint(ckpt_path) if ckpt_path.exists() else None

    if state is not None:
        old = json.loads(state["config"])
        diff = {k: (old.get(k), v) for k, v in cfg.result_dict().items() if old.get(k) != v}
        if diff:
            raise ValueError(
                f"{run} holds a run with other settings {diff} (saved, now); use another --out or the same options to resume"
            )
        if state["data_hash"] != data_hash:
            raise ValueError(f"{run} was trained on data {state['data_hash']}, --data {cfg.data} is {data_hash}")
        splits = Splits.from_json((run / SPLITS).read_text())
    else:
        if (run / SPLITS).exists() or (run / "metrics.jsonl").exists():
            raise ValueError(f"{run} holds files of a run without its checkpoint; use an empty --out")
        splits = make_splits(data, seed=cfg.split_seed, min_robust=cfg.min_robust)
        write_atomic(run / SPLITS, splits.to_json())
    write_atomic(run / TRAIN_CONFIG, json.dumps({**cfg.to_dict(), "data_hash": data_hash, "argv": sys.argv}, indent=1))

    ds = GraspDataset(data, splits, "train", cfg.encoding)
    if len(ds) == 0:
        n_ok = len(splits.seen) + len(splits.unseen)
        raise ValueError(
            f"no training samples in {cfg.data}: {n_ok} of {len(data)} objects have >= {cfg.min_robust} robust grasps "
            f"and {len(splits.seen)} are seen (lower --min-robust or generate more grasps)"
        )
    torch.manual_seed(cfg.seed)
    arch = {k: list(getattr(cfg, k)) for k in ("conv_channels", "fc_hidden") if getattr(cfg, k) is not None}
    mcfg = ModelConfig.from_camera(
        data.camera,
        encoding=cfg.encoding,
        activation=cfg.activation,
        dropout=cfg.dropout,
        **arch,
        # the folders by name only: the weights travel, this machine's paths must not
        provenance={
            "data_hash": data_hash,
            "data": Path(cfg.data).resolve().name,
            "split_seed": cfg.split_seed,
            "min_robust": cfg.min_robust,
            "run": Path(run).resolve().name,
        },
    )
    model = MixinCNN(mcfg)
    if cfg.channels_last:
        model.use_channels_last()
    model.to(device)
    opt = make_optimizer(model, cfg.lr, cfg.weight_decay)
    sampler0 = EpochSampler(ds, cfg.seed, 0, cfg.samples_per_epoch, group=cfg.grasps_per_image)
    steps_per_epoch = math.ceil(sampler0.length / cfg.batch)
    total_steps = steps_per_epoch * cfg.epochs

    epoch, pos, step, history = 0, 0, 0, []
    sums = {"loss": 0.0, "correct": 0, "n": 0, "robust": 0, "seconds": 0.0}
    if state is not None:
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        epoch, pos, step = int(state["epoch"]), int(state["pos"]), int(state["step"])
        sums, history = dict(state["sums"]), list(state["history"])
        _set_rng_state(state["rng"], device)
        if int(state.get("epochs", cfg.epochs)) != cfg.epochs:
            log(
                f"note: --epochs {cfg.epochs} differs from the run's {state['epochs']}: the learning-rate schedule of the remaining "
                "steps follows the new total (the result differs from an uninterrupted run of either length)"
            )
        log(f"resuming {run} at epoch {epoch + 1}, step {pos} of {steps_per_epoch} ({step} steps done)")
    else:
        log(model_summary(model))
        log(
            f"{len(splits.seen)} seen / {len(splits.unseen)} unseen objects; {sampler0.pass_len} training grasps; "
            f"{steps_per_epoch} steps of {cfg.batch} per epoch; threads {threads}; device {device}"
        )

    workers = default_workers() if cfg.workers is None else cfg.workers
    pin = device.type == "cuda"
    loader_kw: dict[str, Any] = {
        "num_workers": workers,
        "pin_memory": pin,
        "worker_init_fn": _worker_init if workers else None,
        "generator": torch.Generator(),
        "persistent_workers": False,
    }

    def checkpoint():
        save_checkpoint(
            ckpt_path,
            {
                "format": 1,
                "config": json.dumps(cfg.result_dict()),
                "data_hash": data_hash,
                "epochs": cfg.epochs,
                "epoch": epoch,
                "pos": pos,
                "step": step,
                "sums": sums,
                "history": history,
                "model": model.state_dict(),
                "optimizer": opt.state_dict(),
                "rng": _rng_state(device),
            },
        )

    tb = _Tensorboard(run / "tensorboard", purge_step=step if step else None, log=log)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total_steps, initial=min(step, total_steps), unit="step", dynamic_ncols=True, desc="train")
    stop = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    old_handlers = {}
    if hasattr(signal, "SIGTERM"):
        try:
            old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        except ValueError:  # not the main thread: no handlers
            old_handlers = {}
    last_ckpt = time.monotonic()
    start_epoch = epoch
    model.train()
    try:
        while epoch < cfg.epochs:
            sampler = EpochSampler(
                ds, cfg.seed, epoch, cfg.samples_per_epoch, start=pos * cfg.batch, group=cfg.grasps_per_image
            )
            loader = torch.utils.data.DataLoader(
                ImageBatches(ds), batch_size=cfg.batch, sampler=sampler, collate_fn=as_batch, **loader_kw
            )
            t_epoch = time.perf_counter()
            for depth, image, pose, label in loader:
                t0 = time.perf_counter()
                for g in opt.param_groups:
                    g["lr"] = learning_rate(cfg, step, total_steps)
                loss, correct = train_step(
                    model,
                    opt,
                    depth.to(device, non_blocking=pin),
                    pose.to(device, non_blocking=pin),
                    label.to(device, non_blocking=pin),
                    image=image.to(device, non_blocking=pin),
                )
                if not math.isfinite(loss):
                    raise FloatingPointError(f"training loss became {loss} at step {step}; lower --lr")
                n = len(label)
                sums["loss"] += loss * n
                sums["correct"] += correct
                sums["n"] += n
                sums["robust"] += int(label.sum())
                pos += 1
                step += 1
                tb.scalar("train/loss", loss, step)
                if bar is not None:
                    bar.update(1)
                    bar.set_description(f"train epoch {epoch + 1}/{cfg.epochs}")
                    bar.set_postfix(
                        loss=f"{sums['loss'] / sums['n']:.4f}",
                        acc=f"{sums['correct'] / sums['n']:.3f}",
                        rate=f"{n / max(time.perf_counter() - t0, 1e-9):.1f}/s",
                        refresh=False,
                    )
                due = (cfg.checkpoint_every and pos % cfg.checkpoint_every == 0) or (
                    cfg.checkpoint_minutes and time.monotonic() - last_ckpt > 60 * cfg.checkpoint_minutes
                )
                if stop["signal"] is not None or (cfg.max_steps is not None and step >= cfg.max_steps):
                    sums["seconds"] += time.perf_counter() - t_epoch
                    checkpoint()
                    raise Interrupted(
                        f"signal {stop['signal']}" if stop["signal"] is not None else f"max steps {cfg.max_steps}"
                    )
                if due and pos < steps_per_epoch:
                    sums["seconds"] += time.perf_counter() - t_epoch
                    t_epoch = time.perf_counter()
                    checkpoint()
                    last_ckpt = time.monotonic()
            sums["seconds"] += time.perf_counter() - t_epoch
            row = {
                "epoch": epoch + 1,
                "step": step,
                "lr": learning_rate(cfg, step - 1, total_steps),
                "train_loss": sums["loss"] / max(sums["n"], 1),
                "train_accuracy": sums["correct"] / max(sums["n"], 1),
                "train_robust_fraction": sums["robust"] / max(sums["n"], 1),
                "samples": sums["n"],
                "seconds": sums["seconds"],
                "samples_per_second": sums["n"] / max(sums["seconds"], 1e-9),
            }
            t_eval = time.perf_counter()
            for part in PARTS_EVAL:  # features once per image, the same draws every epoch
                r = predict_part(
                    model, data, splits, part, cfg.eval_images, cfg.eval_grasps, seed=cfg.seed, device=device
                )
                p, y = r["p"], r["y"]
                if not len(y):
                    continue
                key = part.replace("/", "_")
                row[f"{key}_accuracy"] = float(((p >= 0.5) == (y == 1)).mean())
                row[f"{key}_loss"] = float(-np.mean(np.log(np.clip(np.where(y == 1, p, 1 - p), 1e-7, 1))))
                row[f"{key}_auc"] = roc_auc(p, y)
                tb.scalar(f"eval/{key}_accuracy", row[f"{key}_accuracy"], step)
            model.train()
            row["eval_seconds"] = time.perf_counter() - t_eval
            for k in ("train_loss", "train_accuracy", "lr"):
                tb.scalar(f"epoch/{k}", row[k], step)
            history.append(row)
            if bar is not None:
                bar.write(" ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
            else:
                log(json.dumps(row))
            epoch, pos = epoch + 1, 0
            sums = {"loss": 0.0, "correct": 0, "n": 0, "robust": 0, "seconds": 0.0}
            write_metrics(run, history)
            save_model(
                model, run, metadata={"epoch": epoch, "step": step, "metrics": row, "train_config": cfg.result_dict()}
            )
            checkpoint()
            last_ckpt = time.monotonic()
    except Interrupted as e:
        log(
            f"stopped ({e}) at epoch {epoch + 1}, step {pos}; checkpoint in {ckpt_path}: rerun the same command to resume"
        )
        return {
            "run": str(run),
            "finished": False,
            "epoch": epoch,
            "step": step,
            "history": history,
            "new_epochs": epoch - start_epoch,
        }
    finally:
        if bar is not None:
            bar.close()
        tb.close()
        for s, h in old_handlers.items():
            signal.signal(s, h)
    if epoch == start_epoch:
        log(f"{run} is already trained for {epoch} epochs (--epochs {cfg.epochs}): nothing to do")
    return {
        "run": str(run),
        "finished": True,
        "epoch": epoch,
        "step": step,
        "history": history,
        "new_epochs": epoch - start_epoch,
        "model": str(run / "model.safetensors"),
    }


def _int_list(text: str) -> list[int]:
    try:
        v = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not v or min(v) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="grasp6d train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    d = TrainConfig(data="", out="")
    ap.add_argument("--data", required=True, type=Path, help="dataset folder made by `grasp6d generate`")
    ap.add_argument("--out", required=True, type=Path, help="run folder (created; rerun the same command to resume)")
    ap.add_argument("--epochs", type=int, default=d.epochs, help="default %(default)s")
    ap.add_argument("--batch", type=int, default=d.batch, help="default %(default)s")
    ap.add_argument("--lr", type=float, default=d.lr, help="peak learning rate (default %(default)s)")
    ap.add_argument("--weight-decay", type=float, default=d.weight_decay)
    ap.add_argument("--schedule", choices=("cosine", "constant"), default=d.schedule)
    ap.add_argument("--seed", type=int, default=d.seed, help="initialisation, sample order, dropout")
    ap.add_argument("--split-seed", type=int, default=d.split_seed, help="seed of the paper's splits")
    ap.add_argument(
        "--min-robust", type=int, default=d.min_robust, help="objects need this many robust grasps (paper: 10)"
    )
    ap.add_argument("--encoding", choices=("rpy", "quat", "6d"), default=d.encoding, help="pose input (paper: rpy)")
    ap.add_argument("--activation", choices=("relu", "elu", "softplus"), default=d.activation)
    ap.add_argument("--dropout", type=float, default=d.dropout)
    ap.add_argument(
        "--conv-channels",
        type=_int_list,
        help="channels of the 4 conv layers, e.g. 16,16,16,16 (default: the paper's 50 each)",
    )
    ap.add_argument("--fc-hidden", type=_int_list, help="hidden FC sizes, e.g. 256,64 (default: the paper's 1000,100)")
    ap.add_argument("--samples-per-epoch", type=int, help="default: one pass over the training grasps")
    ap.add_argument(
        "--grasps-per-image",
        type=int,
        default=1,
        help="runs of this many grasps of one object share one image, so the conv stage runs once per run "
        "(1: each sample draws its own image, the paper; 16: ~10x faster on a CPU)",
    )
    ap.add_argument(
        "--eval-images", type=int, default=d.eval_images, help="images per part evaluated after each epoch (0: all)"
    )
    ap.add_argument(
        "--eval-grasps", type=int, default=d.eval_grasps, help="grasps per evaluated image at most (0: all)"
    )
    ap.add_argument(
        "--checkpoint-every",
        type=int,
        default=d.checkpoint_every,
        help="steps between checkpoints within an epoch (0: off)",
    )
    ap.add_argument(
        "--checkpoint-minutes",
        type=float,
        default=d.checkpoint_minutes,
        help="minutes between checkpoints within an epoch (0: off)",
    )
    ap.add_argument("--device", default=d.device, help="cpu or cuda[:N]")
    ap.add_argument("--workers", type=int, help=f"DataLoader workers (default here: {default_workers()})")
    ap.add_argument("--threads", type=int, help="torch threads (default: all cores)")
    ap.add_argument("--max-steps", type=int, help="stop with a checkpoint after this many steps in all")
    ap.add_argument("--nondeterministic", action="store_true", help="allow nondeterministic (faster GPU) kernels")
    ap.add_argument("--no-channels-last", action="store_true", help="plain NCHW convolutions")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    cfg = TrainConfig(
        data=str(a.data),
        out=str(a.out),
        epochs=a.epochs,
        batch=a.batch,
        lr=a.lr,
        weight_decay=a.weight_decay,
        schedule=a.schedule,
        seed=a.seed,
        split_seed=a.split_seed,
        min_robust=a.min_robust,
        encoding=a.encoding,
        activation=a.activation,
        dropout=a.dropout,
        conv_channels=a.conv_channels,
        fc_hidden=a.fc_hidden,
        samples_per_epoch=a.samples_per_epoch,
        grasps_per_image=a.grasps_per_image,
        eval_images=a.eval_images,
        eval_grasps=a.eval_grasps,
        checkpoint_every=a.checkpoint_every,
        checkpoint_minutes=a.checkpoint_minutes,
        device=a.device,
        workers=a.workers,
        threads=a.threads,
        deterministic=not a.nondeterministic,
        channels_last=not a.no_channels_last,
        max_steps=a.max_steps,
    )
    try:
        res = train(cfg, progress=not a.no_progress)
    except (ValueError, FileNotFoundError, RuntimeError, FloatingPointError) as e:
        print(f"grasp6d train: {e}", file=sys.stderr)
        return 2
    if not res["finished"]:
        return 3
    if res["history"]:
        last = res["history"][-1]
        accs = ", ".join(
            f"{k[:-9]} {100 * v:.1f} %" for k, v in last.items() if k.endswith("_accuracy") and k != "train_accuracy"
        )
        print(
            f"trained {res['epoch']} epochs ({res['step']} steps): train loss {last['train_loss']:.4f}; {accs} -> {res['model']}"
        )
    return 0


# ---------------------------------------------------------------------------------------------
# Shipping a trained model: half-precision weights and a model card.


def fixture_check(model, data: str | Path, threads: int | None = 1) -> dict:
    """The model's figures on a dataset it never saw (every pair of every object, all unseen):
    what a shipped model's card states about the fixture data and what a test recomputes."""
    from .dataset import GraspData
    from .evaluation import classifier_splits, evaluate_classifier

    d = GraspData(data)
    splits, mode = classifier_splits(None, model, d)
    if threads:
        torch.set_num_threads(threads)
    m = evaluate_classifier(model, d, splits, images=0, grasps_per_image=0, progress=False)["unseen"]
    return {
        "data": Path(data).name,
        "config_hash": d.manifest["config_hash"],
        "objects": m.get("objects"),
        "pairs": m["n"],
        "accuracy": m["accuracy"],
        "roc_auc": m["roc_auc"],
        "precision": m["precision"],
        "recall": m["recall"],
        "mode": mode,
    }


def export_model(
    run: str | Path,
    data: str | Path,
    evaluation: str | Path,
    dest: str | Path,
    name: str = "mixin_cnn",
    check_data: str | Path | None = None,
    notes: str = "",
) -> dict:
    """Writes ``dest/<name>.safetensors`` (float16 weights, about 4 MB, config and provenance inside),
    ``dest/<name>.json`` and ``dest/<name>.md``, a model card: the data's generation config and
    object set, its grasp and image counts, the training command and settings, the epochs trained,
    and the Table I figures of `evaluation` (the JSON of `grasp6d evaluate classifier`) beside
    the paper's. Returns the paths."""
    import torch

    from .dataset import GraspData
    from .model import load_model, save_model

    run, dest = Path(run), Path(dest)
    model = load_model(run)
    d = GraspData(data)
    if model.config.provenance.get("data_hash") != d.manifest["config_hash"]:
        raise ValueError(
            f"{run} was not trained on {data} (data hash {model.config.provenance.get('data_hash')} vs {d.manifest['config_hash']})"
        )
    ev = json.loads(Path(evaluation).read_text())
    tc = json.loads((run / TRAIN_CONFIG).read_text())
    history = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines() if x.strip()]
    dest.mkdir(parents=True, exist_ok=True)
    argv = list(tc.get("argv", [])[1:])
    if argv[:1] == ["train"]:  # run through the `grasp6d` dispatcher
        argv = argv[1:]
    # the folders as placeholders: the command is what matters, not this machine's paths
    argv = ["DATA" if a == str(tc.get("data")) else "RUN" if a == str(tc.get("out")) else a for a in argv]
    info = {
        "epochs": len(history),
        "train_command": " ".join(["grasp6d", "train", *argv]),
        "data_manifest_hash": d.manifest["config_hash"],
        "evaluation": {
            p: {k: m.get(k) for k in ("accuracy", "accuracy_ci95", "precision", "recall", "roc_auc", "ece", "n")}
            for p, m in ev["parts"].items()
        },
    }
    if check_data is not None:  # measured on the weights as shipped: rounded to float16 (load_model casts back)
        shipped = copy.deepcopy(model)
        shipped.load_state_dict({k: v.half().float() for k, v in model.state_dict().items()})
        info["fixture_check"] = fixture_check(shipped, check_data)
    path = save_model(model, dest / f"{name}.safetensors", metadata=info, dtype=torch.float16)
    info_d = d.info()
    cfg = d.manifest["config"]
    gen = [
        "grasp6d generate",
        f"--objects {cfg['objects']}",
        "--out DATA",
        f"--grasps-per-object {cfg.get('grasps_per_object')}",
        f"--images-per-object {cfg.get('images_per_object')}",
        f"--seed {cfg.get('seed')}",
        f"--shakes {cfg.get('shakes')}",
    ]
    if cfg.get("compression"):
        gen.append(f"--compression {cfg['compression']}")
    P = ev["paper"]

    def acc(p):
        return f"{100 * ev['parts'][p]['accuracy']:.1f}" if ev["parts"][p].get("n") else "n/a"

    last = history[-1] if history else {}
    card = [
        f"# Model card: {name}",
        "",
        "The paper's mix-in CNN (Zhou & Hauser IV.A) trained by this project's pipeline on data it generated.",
        f"Weights: `{path.name}` (safetensors, float16; `grasp6d.model.load_model` loads it without executing code).",
        "",
        "## Data",
        "",
        f"- generation: `{' '.join(gen)}` (manifest hash `{d.manifest['config_hash']}`, grasp6d {d.manifest.get('code_version')})",
        f"- full generation config: `{json.dumps(cfg, sort_keys=True)}`",
        f"- objects: {info_d['objects']} ({cfg['objects']}); grasps {info_d['grasps']}, images {info_d['images']}",
        "- labels: "
        + ", ".join(f"{k} {v} ({100 * info_d['fractions'][k]:.1f} %)" for k, v in info_d["labels"].items()),
        "",
        "## Training",
        "",
        f"- command: `{info['train_command']}`",
        f"- settings: `{json.dumps({k: tc[k] for k in TrainConfig.RESULT_FIELDS if k in tc}, sort_keys=True)}`",
        f"- epochs: {len(history)}, steps {last.get('step')}, last train loss {last.get('train_loss', float('nan')):.4f}",
        "",
        "## Table I (accuracy %, paper in brackets)",
        "",
        f"Evaluation: `grasp6d evaluate classifier` ({ev['mode']}; {ev['images_per_part']} images per part, "
        f"at most {ev['grasps_per_image']} grasps per image, seed {ev['seed']}).",
        "",
        "| | grasp train | grasp test |",
        "|---|---|---|",
        f"| image train | {acc('train')} ({P['train']}) | {acc('image_train/grasp_test')} ({P['image_train/grasp_test']}) |",
        f"| image test | {acc('image_test/grasp_train')} ({P['image_test/grasp_train']}) | {acc('image_test/grasp_test')} ({P['image_test/grasp_test']}) |",
        "",
        f"Unseen objects: {acc('unseen')} % (paper {P['unseen']} %).",
        "",
        "| part | pairs | accuracy | 95 % CI | precision | recall | ROC AUC | ECE |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p, m in ev["parts"].items():
        if m.get("n"):
            ci = m.get("accuracy_ci95_objects") or m["accuracy_ci95"]
            card.append(
                f"| {p} | {m['n']} | {100 * m['accuracy']:.1f} | {100 * ci[0]:.1f}-{100 * ci[1]:.1f} | {100 * m['precision']:.1f} | "
                f"{100 * m['recall']:.1f} | {m['roc_auc']:.3f} | {m['ece']:.3f} |"
            )
    fc = info.get("fixture_check")
    if fc:
        card += [
            "",
            "## On the fixture data (objects it never saw)",
            "",
            f"`{fc['data']}` (config `{fc['config_hash']}`): {fc['objects']} objects, {fc['pairs']} balanced pairs: accuracy "
            f"{100 * fc['accuracy']:.1f} %, ROC AUC {fc['roc_auc']:.3f}, precision {100 * fc['precision']:.1f} %, recall "
            f"{100 * fc['recall']:.1f} % (float16 weights as shipped; `tests/test_shipped_model.py` recomputes these).",
        ]
    if notes:
        card += ["", "## Notes", "", notes.strip()]
    (dest / f"{name}.md").write_text("\n".join(card) + "\n")
    return {"model": str(path), "config": str(path.with_suffix(".json")), "card": str(dest / f"{name}.md")}


def export_main(argv=None) -> int:
    """`grasp6d export`: ship a trained run (see :func:`export_model`)."""
    ap = argparse.ArgumentParser(prog="grasp6d export", description=export_model.__doc__)
    ap.add_argument("run", type=Path, help="training run folder")
    ap.add_argument("--data", type=Path, required=True, help="the dataset it was trained on")
    ap.add_argument(
        "--evaluation", type=Path, required=True, help="JSON of `grasp6d evaluate classifier --model RUN --data DATA`"
    )
    ap.add_argument("--out", type=Path, required=True, help="destination folder (e.g. fixtures/model)")
    ap.add_argument("--name", default="model")
    ap.add_argument(
        "--check-data",
        type=Path,
        help="a dataset the model never saw, measured on the shipped weights (e.g. fixtures/data)",
    )
    ap.add_argument("--notes", type=Path, help="a Markdown file appended to the card")
    a = ap.parse_args(argv)
    try:
        paths = export_model(
            a.run, a.data, a.evaluation, a.out, a.name, a.check_data, a.notes.read_text() if a.notes else ""
        )
    except (ValueError, FileNotFoundError) as e:
        print(f"grasp6d export: {e}", file=sys.stderr)
        return 2
    for k, v in paths.items():
        print(f"{k}: {v}")
    return 0


# ---------------------------------------------------------------------------------------------
# A small synthetic dataset in the generate() layout (tests, benchmarks; no simulation).


def write_synthetic_dataset(
    out: str | Path,
    objects: int = 10,
    grasps_per_object: int = 120,
    images_per_object: int = 12,
    camera=None,
    seed: int = 0,
) -> Path:
    """Writes a dataset folder in exactly the layout of :mod:`grasp6d.generate` (manifest and
    one HDF5 shard per object) whose labels follow a geometric rule instead of simulation.

    Objects: boxes with random half-extents (a >= b >= c). Grasps: random positions within 0.1 m
    within 0.12 m of the centre of mass, random orientations. A grasp is robust when its palm lies
    within a of the centre and its approach axis is not within 45 degrees of the box's long axis
    (|cos| < 0.7), loose when near with 0.7 <= |cos| < 0.8, failed otherwise. Both the pose (its
    distance from the centre, which sits at a fixed place in the camera frame) and the image (the
    box's size and long axis) carry the label, so a classifier beats chance only by learning."""
    import h5py
    import trimesh

    from . import __version__
    from .generate import FORMAT, MANIFEST, SHARDS, shard_name
    from .images import Camera, random_rotations, render_depth
    from .objects import Object

    out = Path(out)
    (out / SHARDS).mkdir(parents=True, exist_ok=True)
    cam = camera if isinstance(camera, Camera) else Camera(**(camera or {}))
    config = {
        "objects": f"synthetic-boxes:{objects}",
        "grasps_per_object": grasps_per_object,
        "images_per_object": images_per_object,
        "seed": seed,
        "camera": cam.to_dict(),
        "labels": "geometric rule (grasp6d.training.write_synthetic_dataset)",
    }
    chash = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]
    names = ["robust", "loose", "failed"]
    entries, totals = [], dict.fromkeys(names, 0)
    for u in range(objects):
        rng = np.random.default_rng(np.random.SeedSequence([seed, u, 0x5A]))
        half = np.sort(rng.uniform([0.06, 0.02, 0.015], [0.1, 0.045, 0.03]))[::-1]
        obj = Object.from_trimesh(trimesh.creation.box(2 * half), name=f"box{u}")
        poses = np.zeros((grasps_per_object, 4, 4))
        poses[:, 3, 3] = 1
        poses[:, :3, :3] = random_rotations(grasps_per_object, seed=int(rng.integers(2**62)))
        d = rng.normal(size=(grasps_per_object, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        poses[:, :3, 3] = d * 0.12 * rng.random((grasps_per_object, 1)) ** (1 / 3)
        near = np.linalg.norm(poses[:, :3, 3], axis=1) < half[0]
        cosang = np.abs(poses[:, 0, 2])  # approach axis (hand z) . box long axis (object x)
        label = np.full(grasps_per_object, 2, np.int8)
        label[near & (cosang < 0.7)] = 0
        label[near & (cosang >= 0.7) & (cosang < 0.8)] = 1
        rotations = random_rotations(images_per_object, seed=int(rng.integers(2**62)))
        depth = render_depth(obj, rotations, camera=cam, threads=1)
        path = out / SHARDS / shard_name(u, obj.name)
        with h5py.File(path.with_name(path.name + ".partial"), "w") as f:
            a = f.attrs
            a["format"], a["config_hash"], a["unit"], a["code_version"] = FORMAT, chash, u, __version__
            a["name"], a["kind"] = obj.name, "synthetic"
            a["label_names"] = json.dumps(names)
            a["camera"] = json.dumps(cam.to_dict())
            a["seconds"] = json.dumps({})
            f.create_dataset("object/vertices", data=obj.vertices)
            f.create_dataset("object/faces", data=obj.faces)
            f.create_dataset("grasps/poses", data=poses)
            f.create_dataset("grasps/label", data=label)
            f.create_dataset("images/rotations", data=rotations)
            f.create_dataset("images/depth", data=depth, chunks=(1, *depth.shape[1:]))
            a["complete"] = 1
        os.replace(path.with_name(path.name + ".partial"), path)
        counts = {n: int((label == i).sum()) for i, n in enumerate(names)}
        for k, v in counts.items():
            totals[k] += v
        entries.append(
            {
                "unit": u,
                "name": obj.name,
                "shard": f"{SHARDS}/{path.name}",
                "grasps": grasps_per_object,
                "images": images_per_object,
                "labels": counts,
                "seconds": {},
            }
        )
    manifest = {
        "format": FORMAT,
        "code_version": __version__,
        "config": config,
        "config_hash": chash,
        "units": objects,
        "done": objects,
        "objects": entries,
        "skipped": [],
        "labels": totals,
        "grasps": objects * grasps_per_object,
        "images": objects * images_per_object,
    }
    write_atomic(out / MANIFEST, json.dumps(manifest, indent=1))
    return out


if __name__ == "__main__":
    sys.exit(main())
