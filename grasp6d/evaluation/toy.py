"""The paper's toy problem (IV.B, Fig. 7): can a classifier's score be climbed?

A 20x20 matrix I of zeros holds a few random rectangular blobs of ones. A mix-in network, shaped
like the grasp CNN (the matrix through a convolutional stage, the query location (x, y) joining at
the fully connected stage), classifies the value of I at (x, y). The paper reports an error under
5 % and that local optimisation of the score f(x, y) = x1 (the "one" logit) from a start
(x_i, y_i) ends on a blob from almost every start.

Conventions: x is the column and y the row; cell (row r, column c) covers [c, c+1) x [r, r+1) and
its centre is (c + 0.5, r + 0.5). The network is trained and its error measured at cell centres
(the matrix's entries); the score is then a continuous function of (x, y) and ascent runs on it
with L-BFGS-B inside the matrix [0, 20]^2 (scipy), gradients from autograd. A run "ends on a
blob" when the cell holding its final point is a one.

The choices the paper leaves open are `ToyConfig`'s defaults. The coordinates enter the FC stage
as ``coord_scale * (2 x / size - 1)``: two inputs among hundreds of features need large weights to
select one cell, and starting them at that scale trains several times faster.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from scipy.optimize import minimize
from torch import nn
from tqdm import tqdm

from .._internal import seeds
from ..model.network import ACTIVATIONS
from ..viz.figures import pyplot, save_figure
from .paper import TOY_ERROR_BELOW


@dataclass
class ToyConfig:
    """The toy problem (paper Fig. 7): the random matrices of blobs and the network and training that learn them."""

    size: int = 20
    blobs: tuple[int, int] = (2, 5)  #: number of blobs, inclusive range
    side: tuple[int, int] = (3, 8)  #: blob side lengths (cells), inclusive range
    conv_channels: list[int] = field(default_factory=lambda: [16, 16, 8])
    fc_hidden: list[int] = field(default_factory=lambda: [512, 128])
    activation: str = "relu"
    coord_scale: float = 30.0
    steps: int = 3000
    matrices_per_step: int = 32
    queries_per_matrix: int = 32
    lr: float = 2e-3
    seed: int = 0

    def validate(self) -> None:
        """Refuses an odd or tiny size, empty blob ranges, an unknown activation and non-positive counts."""
        if self.size < 4 or self.size % 2:
            raise ValueError(f"size must be an even number >= 4, got {self.size}")
        if not (1 <= self.blobs[0] <= self.blobs[1]) or not (1 <= self.side[0] <= self.side[1] <= self.size):
            raise ValueError(f"bad blob ranges: blobs {self.blobs}, side {self.side} (size {self.size})")
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {self.activation!r}")
        if min(self.steps, self.matrices_per_step, self.queries_per_matrix) < 1:
            raise ValueError("steps, matrices_per_step and queries_per_matrix must be positive")


_DEFAULT_CONFIG = ToyConfig()  # the default of the functions below


def random_matrices(rng: np.random.Generator, n: int, cfg: ToyConfig = _DEFAULT_CONFIG) -> np.ndarray:
    """n matrices (n, size, size) float32 of zeros with random rectangular blobs of ones."""
    M = np.zeros((n, cfg.size, cfg.size), np.float32)
    for k in range(n):
        for _ in range(rng.integers(cfg.blobs[0], cfg.blobs[1] + 1)):
            h, w = rng.integers(cfg.side[0], cfg.side[1] + 1, size=2)
            r, c = rng.integers(0, cfg.size - h + 1), rng.integers(0, cfg.size - w + 1)
            M[k, r : r + h, c : c + w] = 1
    return M


def value_at(M: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The matrix value of the cell holding each point: M (size, size), xy (..., 2) -> (...)."""
    n = M.shape[-1]
    c = np.clip(np.floor(xy).astype(int), 0, n - 1)
    return M[c[..., 1], c[..., 0]]


class ToyNet(nn.Module):
    """Mix-in network for the toy problem: ``head(features(M), xy)`` -> logits (B, 2)."""

    def __init__(self, cfg: ToyConfig = _DEFAULT_CONFIG):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        act = ACTIVATIONS[cfg.activation]
        ch = cfg.conv_channels
        layers: list[nn.Module] = [nn.Conv2d(1, ch[0], 3, padding=1), act()]
        for a, b in itertools.pairwise(ch[:-1]):
            layers += [nn.Conv2d(a, b, 3, padding=1), act()]
        layers += [
            nn.MaxPool2d(2),
            nn.Conv2d(ch[-2] if len(ch) > 1 else ch[0], ch[-1], 3, padding=1),
            act(),
            nn.Flatten(),
        ]
        self.conv = nn.Sequential(*layers)
        n_feat = ch[-1] * (cfg.size // 2) ** 2
        fc: list[nn.Module] = []
        nin = n_feat + 2
        for h in cfg.fc_hidden:
            fc += [nn.Linear(nin, h), act()]
            nin = h
        fc.append(nn.Linear(nin, 2))
        self.fc = nn.Sequential(*fc)
        self.feature_dim = n_feat

    def features(self, M: torch.Tensor) -> torch.Tensor:
        """(B, size, size) 0/1 matrices -> (B, F); computed once per matrix."""
        return self.conv(2 * M[:, None] - 1)

    def head(self, features: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
        """features (B, F) or (1, F) and points (B, 2) -> logits (B, 2)."""
        if features.shape[0] == 1 and xy.shape[0] != 1:
            features = features.expand(xy.shape[0], -1)
        c = self.cfg.coord_scale * (2 * xy / self.cfg.size - 1)
        return self.fc(torch.cat([features, c.to(features.dtype)], 1))

    def score(self, features: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
        """f(x, y) = x1, the "one" logit (B,)."""
        return self.head(features, xy)[:, 1]


def train_toy(
    cfg: ToyConfig = _DEFAULT_CONFIG, seconds: float | None = None, progress: bool = False
) -> tuple[ToyNet, dict]:
    """Trains a ToyNet on fresh random matrices each step (cell-centre queries), Adam with a cosine
    decay; stops after cfg.steps or `seconds` of wall time. Returns (net, info)."""
    torch.manual_seed(cfg.seed)
    rng = seeds.rng(cfg.seed, "toy-train")
    net = ToyNet(cfg)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    bar = None
    if progress:
        bar = tqdm(total=cfg.steps, unit="step", desc="toy train", dynamic_ncols=True)
    t0, losses, step = time.perf_counter(), [], 0
    n, q = cfg.matrices_per_step, cfg.queries_per_matrix
    for step in range(cfg.steps):
        for g in opt.param_groups:
            g["lr"] = cfg.lr * 0.5 * (1 + math.cos(math.pi * step / cfg.steps))
        M = random_matrices(rng, n, cfg)
        cells = rng.integers(0, cfg.size, size=(n, q, 2))
        v = M[np.arange(n)[:, None], cells[..., 1], cells[..., 0]]
        f = net.features(torch.from_numpy(M))
        f = f[:, None].expand(-1, q, -1).reshape(n * q, -1)
        logits = net.head(f, torch.from_numpy((cells + 0.5).reshape(-1, 2).astype(np.float32)))
        loss = nn.functional.cross_entropy(logits, torch.from_numpy(v.reshape(-1).astype(np.int64)))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        if bar is not None:
            bar.update(1)
            if step % 50 == 0:
                bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4f}", refresh=False)
        if seconds is not None and time.perf_counter() - t0 > seconds:
            break
    if bar is not None:
        bar.close()
    net.eval()
    return net, {"steps": step + 1, "seconds": time.perf_counter() - t0, "final_loss": float(np.mean(losses[-50:]))}


@torch.no_grad()
def toy_error(net: ToyNet, matrices: np.ndarray) -> dict:
    """Classification error over every cell (centre) of each matrix, with the fraction of ones (the
    error of always answering zero) and the balanced error."""
    n = net.cfg.size
    r, c = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    xy = torch.from_numpy(np.stack([c.ravel() + 0.5, r.ravel() + 0.5], 1).astype(np.float32))
    wrong, ones, miss1, miss0 = 0, 0, 0, 0
    for M in matrices:
        f = net.features(torch.from_numpy(M[None]))
        pred = net.head(f, xy).argmax(1).numpy()
        v = M[r.ravel(), c.ravel()].astype(int)
        wrong += int((pred != v).sum())
        ones += int(v.sum())
        miss1 += int(((pred == 0) & (v == 1)).sum())
        miss0 += int(((pred == 1) & (v == 0)).sum())
    total = len(matrices) * n * n
    return {
        "error": wrong / total,
        "ones_fraction": ones / total,
        "balanced_error": 0.5 * (miss1 / max(ones, 1) + miss0 / max(total - ones, 1)),
        "cells": total,
    }


def ascend(net: ToyNet, M: np.ndarray, start: np.ndarray, max_iter: int = 200) -> dict:
    """L-BFGS-B ascent of f(x, y) on matrix M from `start` inside [0, size]^2: final point, its
    value, the trajectory (points and scores)."""
    with torch.no_grad():
        f = net.features(torch.from_numpy(M[None].astype(np.float32)))
    traj: list[np.ndarray] = [np.array(start, dtype=np.float64)]

    def fun(p):
        x = torch.tensor(p[None], dtype=torch.float32, requires_grad=True)
        s = net.score(f, x)[0]
        (g,) = torch.autograd.grad(s, x)
        return -float(s.detach()), -g[0].double().numpy()

    hi = net.cfg.size - 1e-6
    res = minimize(
        fun,
        np.asarray(start, dtype=np.float64),
        jac=True,
        method="L-BFGS-B",
        bounds=[(0, hi), (0, hi)],
        callback=lambda p: traj.append(np.array(p)),
        options={"maxiter": max_iter},
    )
    pts = np.array(traj)
    with torch.no_grad():
        scores = net.score(f, torch.from_numpy(pts.astype(np.float32))).numpy()
    return {
        "end": res.x,
        "on_blob": bool(value_at(M, res.x) == 1),
        "started_on_blob": bool(value_at(M, np.asarray(start)) == 1),
        "trajectory": pts,
        "scores": scores,
        "iterations": int(res.nit),
    }


def ascent_success(net: ToyNet, matrices: np.ndarray, starts_per_matrix: int = 20, seed: int = 0) -> dict:
    """Fraction of uniform random starts from which ascent ends on a blob (all starts, and the
    starts that were not already on one)."""
    rng = seeds.rng(seed, "toy-ascent")
    on, off_on, off, its = 0, 0, 0, []
    for M in matrices:
        for s in rng.random((starts_per_matrix, 2)) * net.cfg.size:
            r = ascend(net, M, s)
            on += r["on_blob"]
            its.append(r["iterations"])
            if not r["started_on_blob"]:
                off += 1
                off_on += r["on_blob"]
    n = len(matrices) * starts_per_matrix
    return {
        "success": on / n,
        "success_from_off_blob": off_on / max(off, 1),
        "starts": n,
        "off_blob_starts": off,
        "mean_iterations": float(np.mean(its)) if its else 0.0,
    }


def trajectory_figure(net: ToyNet, M: np.ndarray, run: dict, path: str | Path) -> Path:
    """Fig. 7: the matrix with the optimisation trajectory (top), the score surface f(x, y) with the
    trajectory on it (bottom)."""
    n = net.cfg.size
    g = np.linspace(0, n, 4 * n + 1)
    X, Y = np.meshgrid(g, g)
    with torch.no_grad():
        f = net.features(torch.from_numpy(M[None]))
        S = (
            net.score(f, torch.from_numpy(np.stack([X.ravel(), Y.ravel()], 1).astype(np.float32)))
            .numpy()
            .reshape(X.shape)
        )
    t, s = run["trajectory"], run["scores"]
    fig = pyplot().figure(figsize=(6, 10))
    ax = fig.add_subplot(2, 1, 1)
    ax.imshow(M, cmap="Greys", extent=(0, n, n, 0), vmin=0, vmax=1.6)
    ax.plot(t[:, 0], t[:, 1], "-o", color="tab:red", ms=3, lw=1.5)
    ax.plot(*t[0], "s", color="tab:blue", ms=8, label="start")
    ax.plot(
        *t[-1], "*", color="tab:orange", ms=14, label="end" + (" (on a blob)" if run["on_blob"] else " (not on a blob)")
    )
    ax.set_xlabel("x (column)")
    ax.set_ylabel("y (row)")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title("toy problem: matrix and ascent trajectory")
    bx = fig.add_subplot(2, 1, 2, projection="3d")
    bx.plot_surface(X, Y, S, cmap="viridis", linewidth=0, antialiased=True, alpha=0.85)
    bx.plot(t[:, 0], t[:, 1], s + 0.05 * (S.max() - S.min()), "-o", color="tab:red", ms=3, lw=2)
    bx.set_xlabel("x")
    bx.set_ylabel("y")
    bx.set_zlabel("score x1")
    bx.invert_yaxis()
    bx.view_init(elev=40, azim=-60)
    bx.set_title("score surface f(x, y)")
    return save_figure(fig, path, dpi=110)


def run_toy(
    cfg: ToyConfig = _DEFAULT_CONFIG,
    seconds: float | None = None,
    test_matrices: int = 200,
    ascent_matrices: int = 50,
    starts: int = 20,
    out: str | Path | None = None,
    progress: bool = False,
) -> dict:
    """Trains, measures the error and the ascent success on fresh matrices, draws the figure."""
    net, info = train_toy(cfg, seconds, progress)
    rng = seeds.rng(cfg.seed, "toy-test")
    err = toy_error(net, random_matrices(rng, test_matrices, cfg))
    asc_M = random_matrices(rng, ascent_matrices, cfg)
    asc = ascent_success(net, asc_M, starts, seed=cfg.seed)
    res = {
        "config": dataclasses.asdict(cfg),
        "training": info,
        **err,
        "paper_error_below": TOY_ERROR_BELOW,
        **asc,
        "test_matrices": test_matrices,
        "ascent_matrices": ascent_matrices,
    }
    if out is not None:
        # a start off the blobs that ends on one (if any), so the figure shows a climb
        srng = seeds.rng(cfg.seed, "toy-figure")
        best = None
        for _ in range(20):
            r = ascend(net, asc_M[0], srng.random(2) * cfg.size)
            if best is None or (r["on_blob"] and not r["started_on_blob"] and len(r["trajectory"]) > 3):
                best = r
                if r["on_blob"] and not r["started_on_blob"] and len(r["trajectory"]) > 3:
                    break
        assert best is not None  # the first try sets it
        res["figure"] = str(trajectory_figure(net, asc_M[0], best, Path(out) / "toy_trajectory.png"))
    return res
