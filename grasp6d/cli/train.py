"""`grasp6d train`: trains the mix-in CNN (paper IV.A) on a dataset made by `grasp6d generate`.

Data: the paper's splits (robust against failed only, balanced per object, objects with enough
robust grasps, 90/10 splits of objects, images and grasps), recorded in RUN/splits.json so that
evaluation uses exactly what training never saw (`--negatives failed+loose` learns robust against
failed and loose grasps; Table I stays robust against failed). An epoch visits every training grasp once, each
with a random training image of its object (`--samples-per-epoch` changes its length;
`--grasps-per-image k` deals runs of k grasps that share one image, whose convolutional stage
then runs once). After every epoch the five parts are measured on fixed draws (`--eval-images`,
`--eval-grasps`; the full Table I is `grasp6d evaluate classifier`).

Resumable exactly: RUN/checkpoint.pt is written at the end of every epoch, periodically within
one (`--checkpoint-every`, `--checkpoint-minutes`) and on Ctrl-C / SIGTERM; rerun the same command
to resume. RUN also gets model.safetensors (the latest epoch), train_config.json, metrics.csv and
metrics.jsonl, and tensorboard/ when TensorBoard is installed.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ..model.network import ACTIVATIONS
from ..poses import ENCODINGS
from ..training.config import NEGATIVES, TARGETS, TrainConfig, default_workers
from ..training.loop import train
from .options import fail, int_list, parser


def build_parser() -> argparse.ArgumentParser:
    ap = parser("train", __doc__)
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
    ap.add_argument("--encoding", choices=tuple(ENCODINGS), default=d.encoding, help="pose input (paper: rpy)")
    ap.add_argument(
        "--target",
        choices=TARGETS,
        default=d.target,
        help="single: the dataset's labels (the paper); soft: the robust fraction of re-simulations "
        "(`grasp6d dataset relabel` makes them)",
    )
    ap.add_argument(
        "--negatives",
        choices=NEGATIVES,
        default=d.negatives,
        help="what robust grasps are learned against: failed ones (the paper) or failed and loose ones "
        "(caught by the closing hand, then lost or moved in the shakes), which the paper's splits leave out",
    )
    ap.add_argument("--activation", choices=tuple(ACTIVATIONS), default=d.activation)
    ap.add_argument("--dropout", type=float, default=d.dropout)
    ap.add_argument(
        "--conv-channels",
        type=int_list,
        help="channels of the 4 conv layers, e.g. 16,16,16,16 (default: the paper's 50 each)",
    )
    ap.add_argument("--fc-hidden", type=int_list, help="hidden FC sizes, e.g. 256,64 (default: the paper's 1000,100)")
    ap.add_argument("--samples-per-epoch", type=int, help="default: one pass over the training grasps")
    ap.add_argument(
        "--grasps-per-image",
        type=int,
        default=d.grasps_per_image,
        help="runs of this many grasps of one object share one image, so the conv stage runs once per run "
        "(1: each sample draws its own image, the paper; 16: many times faster on a CPU)",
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
    ap.add_argument(
        "--init",
        help="a model (file or run folder) whose weights start the run instead of --seed's: fine-tuning, "
        "or more epochs for a model whose checkpoint is gone; the optimiser and schedule start afresh",
    )
    ap.add_argument("--nondeterministic", action="store_true", help="allow nondeterministic (faster GPU) kernels")
    ap.add_argument("--no-channels-last", action="store_true", help="plain NCHW convolutions")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def config(a: argparse.Namespace) -> TrainConfig:
    """The TrainConfig of parsed options (each field from the option of its name)."""
    given = {f.name: getattr(a, f.name) for f in dataclasses.fields(TrainConfig) if hasattr(a, f.name)}
    given |= {"data": str(a.data), "out": str(a.out)}
    return TrainConfig(**given, deterministic=not a.nondeterministic, channels_last=not a.no_channels_last)


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    try:
        res = train(config(a), progress=not a.no_progress)
    except (ValueError, FileNotFoundError, RuntimeError, FloatingPointError) as e:
        return fail("train", e)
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
