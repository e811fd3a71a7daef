"""A run's metric files (one row per epoch) and TensorBoard, when installed."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from .._internal.io import write_atomic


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


class Tensorboard:
    """TensorBoard when installed; otherwise nothing (said once)."""

    def __init__(self, logdir: Path, purge_step: int | None, log):
        self.w = None
        try:
            from torch.utils.tensorboard import SummaryWriter  # the optional extra grasp6d[tensorboard]
        except Exception:
            log(
                "TensorBoard is not installed (pip install 'grasp6d[tensorboard]'): metrics go to metrics.csv / metrics.jsonl only"
            )
            return
        self.w = SummaryWriter(str(logdir), purge_step=purge_step)

    def scalar(self, tag: str, value: float, step: int) -> None:
        """Logs one scalar (nothing without TensorBoard)."""
        if self.w is not None:
            self.w.add_scalar(tag, value, step)

    def close(self) -> None:
        """Flushes and closes the writer (nothing without TensorBoard)."""
        if self.w is not None:
            self.w.close()
