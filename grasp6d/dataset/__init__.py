"""Datasets: the format (`schema`), generation from objects (`generate`), a synthetic one for
tests (`synthetic`), reading a folder (`reader`) and the paper's splits and parts (`splits`)."""

from .generate import GenerateConfig, generate
from .reader import DatasetFolder, sample_pose
from .splits import PARTS, Splits, all_unseen, balance, make_splits, part_pairs
from .synthetic import write_synthetic_dataset

__all__ = [
    "PARTS",
    "DatasetFolder",
    "GenerateConfig",
    "Splits",
    "all_unseen",
    "balance",
    "generate",
    "make_splits",
    "part_pairs",
    "sample_pose",
    "write_synthetic_dataset",
]
