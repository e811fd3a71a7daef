"""Training the mix-in CNN: a run's settings (`config`), its samples and their order (`samples`),
the loop with exact resume (`loop`), its checkpoint (`checkpoint`) and metric files (`metrics`)."""

from .checkpoint import CHECKPOINT, load_checkpoint, save_checkpoint
from .config import TrainConfig, default_workers
from .loop import SPLITS, TRAIN_CONFIG, learning_rate, make_optimizer, predict, set_threads, train, train_step
from .samples import EpochSampler, ImageBatches, PairDataset, as_batch

__all__ = [
    "CHECKPOINT",
    "SPLITS",
    "TRAIN_CONFIG",
    "EpochSampler",
    "ImageBatches",
    "PairDataset",
    "TrainConfig",
    "as_batch",
    "default_workers",
    "learning_rate",
    "load_checkpoint",
    "make_optimizer",
    "predict",
    "save_checkpoint",
    "set_threads",
    "train",
    "train_step",
]
