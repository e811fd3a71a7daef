"""The network's pose stage in numpy: what each planning step evaluates."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import torch
from torch import nn

from ..labels import FAILED_CLASS, ROBUST_CLASS
from ..model.network import MixinCNN


class NumpyHead:
    """The robust logit x1 and its gradient w.r.t. g through the FC stage, in float64 numpy. The
    first FC layer acts on [features, pose]: its image part (h0) is constant per image and is
    computed once here, so each evaluation multiplies only the pose columns (w0). Same function
    as the torch head. `output`: "x1", the robust logit, or "log_odds", x1 - x0 (the last layer's
    two rows subtracted, so it costs nothing more)."""

    def __init__(self, model: MixinCNN, features: torch.Tensor, output: str = "x1"):
        fc0, F = cast(nn.Linear, model.fc[0]), model.feature_dim
        with torch.no_grad():
            self.h0 = (features @ fc0.weight[:, :F].T + fc0.bias)[0].double().numpy()
            self.w0 = fc0.weight[:, F:].double().numpy()
        self.offset = model.pose_offset.double().numpy()
        self.scale = model.pose_scale.double().numpy()
        # ("linear", W, b) | ("relu",) | ("elu",) | ("softplus", beta, threshold)
        self.layers: list[tuple[Any, ...]] = []
        for m in list(model.fc)[1:]:
            if isinstance(m, nn.Linear):
                self.layers.append(("linear", m.weight.detach().double().numpy(), m.bias.detach().double().numpy()))
            elif isinstance(m, nn.ReLU):
                self.layers.append(("relu",))
            elif isinstance(m, nn.ELU):
                self.layers.append(("elu", float(m.alpha)))
            elif isinstance(m, nn.Softplus):
                self.layers.append(("softplus", float(m.beta), float(m.threshold)))
            elif isinstance(m, nn.Dropout):
                continue  # evaluation mode
            else:
                raise ValueError(f"the planner's numpy head does not know {type(m).__name__}")
        W, b = self.layers[-1][1], self.layers[-1][2]
        self.output = output
        if output == "x1":
            W, b = W[ROBUST_CLASS], b[ROBUST_CLASS]
        elif output == "log_odds":
            W, b = W[ROBUST_CLASS] - W[FAILED_CLASS], b[ROBUST_CLASS] - b[FAILED_CLASS]
        else:
            raise ValueError(f"output must be 'x1' or 'log_odds', got {output!r}")
        self.layers[-1] = ("linear", W[None], b[None])

    def __call__(self, g: np.ndarray, with_grad: bool = True):
        """x1 and its gradient for one g (6,): (float, (6,) or None)."""
        s, grad = self.batch(np.asarray(g, dtype=np.float64)[None], with_grad)
        return float(s[0]), (None if grad is None else grad[0])

    def batch(self, G: np.ndarray, with_grad: bool = True):
        """x1 (n,) and its gradient (n, 6) for G (n, 6)."""
        h = self.h0[None] + ((G - self.offset) / self.scale) @ self.w0.T
        tape: list[Any] = []  # per layer: None (linear), the relu mask, or its input
        for layer in self.layers:
            kind = layer[0]
            if kind == "linear":
                tape.append(None)
                h = h @ layer[1].T + layer[2]
            elif kind == "relu":
                tape.append(h > 0)
                h = np.maximum(h, 0)
            elif kind == "elu":
                tape.append(h)
                h = np.where(h > 0, h, layer[1] * np.expm1(np.minimum(h, 0)))
            else:
                beta, thr = layer[1], layer[2]
                tape.append(h)
                h = np.where(h * beta > thr, h, np.log1p(np.exp(np.minimum(beta * h, thr))) / beta)
        s = h[:, 0].copy()
        if not with_grad:
            return s, None
        gh = np.ones((len(G), 1))
        for layer, t in zip(reversed(self.layers), reversed(tape), strict=True):
            kind = layer[0]
            if kind == "linear":
                gh = gh @ layer[1]
            elif kind == "relu":
                gh = gh * t
            elif kind == "elu":
                gh = gh * np.where(t > 0, 1.0, layer[1] * np.exp(np.minimum(t, 0)))
            else:
                beta, thr = layer[1], layer[2]
                gh = gh * np.where(t * beta > thr, 1.0, 1.0 / (1.0 + np.exp(-np.minimum(beta * t, thr))))
        return s, (gh @ self.w0) / self.scale
