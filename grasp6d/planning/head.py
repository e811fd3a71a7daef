"""The network's pose stage for one image, as the core's planner evaluates it."""

from __future__ import annotations

from typing import Any, cast

import torch
from torch import nn

from .. import _core
from ..labels import FAILED_CLASS, ROBUST_CLASS
from ..model.network import MixinCNN


def pose_head(model: MixinCNN, features: torch.Tensor, output: str = "x1") -> _core.PoseHead:
    """The core's `PoseHead` of `model` for one image's `features`: its score and the gradient in
    the pose features, in float64. The first FC layer acts on [features, pose]; its image part
    plus bias (h0) is constant per image and computed once here, so each evaluation multiplies
    only the pose columns (w0). The same function as the torch head (dropout off). `output`:
    "x1", the robust logit, or "log_odds", x1 - x0 (the last layer's two rows subtracted, so it
    costs nothing more)."""
    if output not in ("x1", "log_odds"):
        raise ValueError(f"output must be 'x1' or 'log_odds', got {output!r}")
    fc0, F = cast(nn.Linear, model.fc[0]), model.feature_dim

    def numpy(t: torch.Tensor):
        return t.detach().double().contiguous().numpy()

    with torch.no_grad():
        h0 = numpy((features @ fc0.weight[:, :F].T + fc0.bias)[0])
        w0 = numpy(fc0.weight[:, F:])
    layers: list[tuple[Any, ...]] = []
    for m in list(model.fc)[1:]:
        if isinstance(m, nn.Linear):
            layers.append(("linear", numpy(m.weight), numpy(m.bias)))
        elif isinstance(m, nn.ReLU):
            layers.append(("relu",))
        elif isinstance(m, nn.ELU):
            layers.append(("elu", float(m.alpha)))
        elif isinstance(m, nn.Softplus):
            layers.append(("softplus", float(m.beta), float(m.threshold)))
        elif isinstance(m, nn.Dropout):
            continue  # evaluation mode
        else:
            raise ValueError(f"the planner's pose head does not know {type(m).__name__}")
    _, W, b = layers[-1]
    if output == "x1":
        W, b = W[ROBUST_CLASS], b[ROBUST_CLASS]
    else:
        W, b = W[ROBUST_CLASS] - W[FAILED_CLASS], b[ROBUST_CLASS] - b[FAILED_CLASS]
    layers[-1] = ("linear", W[None].copy(), b[None].copy())
    return _core.PoseHead(h0, w0, numpy(model.pose_offset), numpy(model.pose_scale), layers)
