"""Qualified grasps (paper III.A, Fig. 3): poses where the open hand is free of the object but
the closing hand would touch it, found by sliding the hand along random lines across the object.

Each line is a work item with its own generator (seed, line index): results are identical for any
thread count. See `rust/core/src/sampling.rs` for the exact construction.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from . import _core
from ._checks import as_seed, as_threads
from .hand import core_hand
from .objects import core_object

#: Default closing commands tested (the paper tests the closed hand; the way there counts too).
DEFAULT_CLOSING = (64.0, 96.0, 128.0, 160.0, 192.0, 224.0, 255.0)


@dataclass
class SampleStats:
    """Diagnostics of one sampling run."""

    line: np.ndarray  #: (n,) line index of each pose
    line_positions: np.ndarray  #: (L,) positions tested on each line
    line_qualified: np.ndarray  #: (L,) qualified positions found on each line
    seconds: float  #: wall time

    @property
    def lines(self) -> int:
        return len(self.line_positions)

    @property
    def qualified_per_line(self) -> float:
        return float(self.line_qualified.mean()) if self.lines else 0.0

    @property
    def yield_fraction(self) -> float:
        """Qualified positions per tested position."""
        tested = int(self.line_positions.sum())
        return float(self.line_qualified.sum()) / tested if tested else 0.0

    @property
    def poses_per_second(self) -> float:
        return len(self.line) / self.seconds if self.seconds > 0 else float("inf")


def sample_qualified_with_stats(
    hand,
    obj,
    n: int,
    seed: int = 0,
    *,
    step: float = 0.005,
    closing=DEFAULT_CLOSING,
    offset_fraction: float = 0.5,
    max_lines: int = 200_000,
    threads: int | None = None,
) -> tuple[np.ndarray, SampleStats]:
    """Like `sample_qualified`, also returning the per-line diagnostics."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    t0 = time.perf_counter()
    poses, line, positions, qualified = _core.sample_qualified(
        core_hand(hand),
        core_object(obj),
        int(n),
        as_seed(seed),
        step=float(step),
        closing=[float(g) for g in closing],
        offset_fraction=float(offset_fraction),
        max_lines=int(max_lines),
        threads=as_threads(threads),
    )
    stats = SampleStats(line, positions, qualified, time.perf_counter() - t0)
    if len(poses) < n:
        warnings.warn(f"found only {len(poses)} of {n} qualified grasps in {max_lines} lines", stacklevel=2)
    return poses, stats


def sample_qualified(hand, obj, n: int, seed: int = 0, **kwargs) -> np.ndarray:
    """`n` qualified grasp poses (n, 4, 4): the hand frame in the object frame.

    Parameters: `step` (m) between positions on a line; `closing`, the commands at which the
    closing hand is tested; `offset_fraction`, the line offset disk radius over the object radius;
    `max_lines`, when to give up (fewer poses are returned, with a warning); `threads` (default all
    cores; the result does not depend on it)."""
    return sample_qualified_with_stats(hand, obj, n, seed, **kwargs)[0]
