"""Qualified grasps (paper III.A, Fig. 3): poses where the open hand is free of the object but
the closing hand would touch it, found by sliding the hand along random lines across the object.

The construction and its defaults live in the Rust core (rust/core/src/sampling.rs); options left
out here take the core's defaults (`sampling_defaults`). Each line is a work item with its own
generator (seed, line index), so results are identical for any thread count.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _core
from .._internal.checks import as_count, as_seed, as_threads
from ..objects.mesh import core_object
from .hand import core_hand


def sampling_defaults(hand=None) -> dict:
    """The sampling options with their defaults, from the core (`SamplingParams`), the closing
    commands those of `hand`'s actuation file (default: the paper's hand); `closing` as a tuple."""
    d: dict[str, Any] = dict(_core.sampling_defaults(None if hand is None else core_hand(hand)))
    return {**d, "closing": tuple(float(g) for g in d["closing"])}


#: The closing commands tested by default with the paper's hand (it tests the closed hand; the way
#: there counts too).
DEFAULT_CLOSING: tuple[float, ...] = sampling_defaults()["closing"]


@dataclass
class SampleStats:
    """Diagnostics of one sampling run."""

    line: np.ndarray  #: (n,) line index of each pose
    line_positions: np.ndarray  #: (L,) positions tested on each line
    line_qualified: np.ndarray  #: (L,) qualified positions found (and kept) on each line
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
    step: float | None = None,
    closing=None,
    offset_fraction: float | None = None,
    spacing: float | None = None,
    max_lines: int | None = None,
    threads: int | None = None,
) -> tuple[np.ndarray, SampleStats]:
    """Like `sample_qualified`, also returning the per-line diagnostics."""
    n = as_count(n, "n")
    options = {"step": step, "offset_fraction": offset_fraction, "spacing": spacing}
    given: dict[str, Any] = {k: float(v) for k, v in options.items() if v is not None}
    if max_lines is not None:
        given["max_lines"] = as_count(max_lines, "max_lines")
    if closing is not None:
        given["closing"] = [float(g) for g in np.atleast_1d(closing)]
        if not given["closing"]:
            raise ValueError("closing needs at least one command")
    t0 = time.perf_counter()
    poses, line, positions, qualified = _core.sample_qualified(
        core_hand(hand), core_object(obj), n, as_seed(seed), threads=as_threads(threads), **given
    )
    stats = SampleStats(line, positions, qualified, time.perf_counter() - t0)
    if len(poses) < n:
        lines = given.get("max_lines", sampling_defaults(hand)["max_lines"])
        warnings.warn(f"found only {len(poses)} of {n} qualified grasps in {lines} lines", stacklevel=2)
    return poses, stats


def sample_qualified(hand, obj, n: int, seed: int = 0, **options) -> np.ndarray:
    """`n` qualified grasp poses (n, 4, 4): the hand frame in the object frame.

    Options (`sampling_defaults()`): `step` (m) between positions on a line; `closing`, the
    commands at which the closing hand is tested; `offset_fraction`, the line offset disk radius
    over the object radius; `spacing` (m), the least distance along a line between two kept
    positions (0 keeps every qualified one, as the paper does; more spreads the grasps over more
    lines, so neighbours are less alike); `max_lines`, when to give up (fewer poses are returned, with a
    warning); `threads` (default all cores; the result does not depend on it)."""
    return sample_qualified_with_stats(hand, obj, n, seed, **options)[0]
