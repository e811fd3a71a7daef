"""A run's checkpoint: plain tensors, numbers, strings, lists and dicts (loadable weights-only),
written atomically, with the torch RNG states for an exact resume."""

from __future__ import annotations

import io
from pathlib import Path

import torch

from .._internal.io import write_atomic

CHECKPOINT = "checkpoint.pt"


def save_checkpoint(path: Path, state: dict) -> None:
    """torch.save of plain tensors, numbers, strings, lists and dicts (loadable weights-only), atomic."""
    buf = io.BytesIO()
    torch.save(state, buf)
    write_atomic(path, buf.getvalue())


def load_checkpoint(path: Path) -> dict:
    """A checkpoint's state (weights only, on the CPU); a file that cannot be read raises
    RuntimeError saying to remove it."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        raise RuntimeError(
            f"checkpoint {path} cannot be read ({type(e).__name__}: {e}); remove it to start over"
        ) from e


def rng_state(device: torch.device) -> dict:
    """The random state of torch and, on a GPU, of its device (what an exact resume restores)."""
    s = {"torch": torch.get_rng_state()}
    if device.type == "cuda":
        s["cuda"] = torch.cuda.get_rng_state(device)
    return s


def set_rng_state(s: dict, device: torch.device) -> None:
    """Restores a state of `rng_state`."""
    torch.set_rng_state(s["torch"])
    if device.type == "cuda" and "cuda" in s:
        torch.cuda.set_rng_state(s["cuda"], device)
