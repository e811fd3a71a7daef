"""Model files: safetensors weights with the JSON config in the file's metadata and beside it
(``<name>.json``); loading never executes code."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from .._internal.io import write_atomic
from .._internal.shipped import model_dir
from ..geometry.hand import DEFAULT_HAND
from .network import MixinCNN, ModelConfig

FORMAT = "grasp6d.mixin_cnn/1"
MODEL_FILE = "model.safetensors"


def default_model_path(hand: str = DEFAULT_HAND) -> Path:
    """The shipped pretrained model of the hand called `hand`: fixtures/model_<hand>/, with its
    card model.md."""
    p = model_dir(hand) / MODEL_FILE
    if not p.is_file():
        raise FileNotFoundError(
            f"no pretrained model for the hand {hand!r} at {p}; pass --model RUN (train one with `grasp6d train`)"
        )
    return p


def save_model(
    model: MixinCNN, path: str | Path, metadata: dict | None = None, dtype: torch.dtype | None = None
) -> Path:
    """Writes `path` (a .safetensors file, or a folder that gets ``model.safetensors``) with the
    config in the file's metadata, and the config as JSON beside it. Written atomically.
    `dtype=torch.float16` halves the file (a shipped model); loading casts back to float32."""
    path = Path(path)
    if path.suffix != ".safetensors":
        path.mkdir(parents=True, exist_ok=True)
        path = path / MODEL_FILE
    cfg = model.config.to_dict()
    meta = {"format": FORMAT, "config": json.dumps(cfg)}
    if metadata:
        meta["info"] = json.dumps(metadata)
    tensors = {k: v.detach().to("cpu", dtype=dtype or v.dtype).contiguous() for k, v in model.state_dict().items()}
    tmp = path.with_name(path.name + ".tmp")
    save_file(tensors, str(tmp), metadata=meta)
    os.replace(tmp, path)
    write_atomic(
        path.with_suffix(".json"), json.dumps({"format": FORMAT, "config": cfg, "info": metadata or {}}, indent=1)
    )
    return path


def model_path(path: str | Path) -> Path:
    """A model file from a file name or a run / model folder (``<folder>/model.safetensors``)."""
    p = Path(path)
    if p.is_dir():
        p = p / MODEL_FILE
    if not p.is_file():
        raise FileNotFoundError(f"no model at {path} (expected a .safetensors file or a folder with {MODEL_FILE})")
    return p


def weights_digest(path: str | Path) -> str:
    """The first 16 hex digits of the SHA-256 of a model file (or a folder's model.safetensors):
    names the weights a run started from, wherever the file lies."""
    return hashlib.sha256(model_path(path).read_bytes()).hexdigest()[:16]


def load_model(path: str | Path, device: str | torch.device = "cpu") -> MixinCNN:
    """Loads a model saved by `save_model` (safetensors: no code is executed), in eval mode."""
    p = model_path(path)
    try:
        with safe_open(str(p), framework="pt") as f:
            meta = f.metadata() or {}
    except Exception as e:
        raise ValueError(f"{p} is not a safetensors file: {e}") from e
    if meta.get("format") != FORMAT or "config" not in meta:
        raise ValueError(f"{p} is not a grasp6d mix-in CNN (format {meta.get('format')!r})")
    model = MixinCNN(ModelConfig.from_dict(json.loads(meta["config"])))
    state = load_file(str(p))
    missing, unexpected = set(model.state_dict()) - set(state), set(state) - set(model.state_dict())
    if missing or unexpected:
        raise ValueError(
            f"{p}: weights do not match the config (missing {sorted(missing)}, unexpected {sorted(unexpected)})"
        )
    model.load_state_dict({k: v.float() for k, v in state.items()})
    model.info = json.loads(meta.get("info", "{}"))
    return model.to(device).eval()
