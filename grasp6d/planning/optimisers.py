"""The planner's optimisers: the project's BFGS, on one start or many at once (each step
vectorised over the starts), and, one start at a time, scipy's BFGS or L-BFGS-B or the paper's
gradient ascent.

They take a `Planner` (anything with its `objective`, `objective_batch`, `objective_score`, `distance`,
`pose_object`, `config` and `evaluations`) and return `PlanResult`s.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from ..poses import decode, encode, wrap
from .config import PlanResult


def _start_vector(start) -> np.ndarray:
    g0 = np.asarray(start, dtype=np.float64)
    if g0.shape == (4, 4):
        g0 = encode(g0)
    if g0.shape != (6,) or not np.all(np.isfinite(g0)):
        raise ValueError(f"start must be a finite (4, 4) pose or (6,) g, got shape {g0.shape}")
    return g0


def _recorder(planner, trajectory: list):
    """A callback that appends (g, score, d) of each iterate, reusing the latest evaluation's."""

    def record(g):
        last = planner._last
        if last is not None and np.array_equal(last[0], g):  # the optimiser's latest evaluation
            trajectory.append((wrap(g), last[1], last[2]))
        else:
            d = planner.distance(g)[0] if planner.config.barrier else float("nan")
            trajectory.append((wrap(g), planner.objective_score(g), d))

    return record


def _gradient_ascent(planner, g0: np.ndarray, record) -> tuple[np.ndarray, int, bool]:
    """Steepest ascent on the raw g (the paper's comparison), the step halved until the objective
    does not get worse (the barrier's gradient varies by orders of magnitude)."""
    c = planner.config
    g, it, ok, lr = g0.copy(), 0, False, c.lr
    f, grad = planner.objective(g)
    for it in range(1, c.max_iter + 1):  # noqa: B007 - `it` is the iteration count, read after the loop
        if np.linalg.norm(grad) < c.gtol:
            ok = True
            break
        for _ in range(40):
            g_new = g - lr * grad
            f_new, grad_new = planner.objective(g_new)
            if f_new <= f:
                break
            lr *= 0.5
        else:
            ok = True  # no step improves: stationary up to rounding
            break
        g, f, grad = g_new, f_new, grad_new
        record(g)
    return g, it, ok


def optimise(planner, start) -> PlanResult:
    """Optimises from one start (a (4, 4) hand pose in the camera frame or a (6,) g) with the
    configured method: the project's BFGS as a batch of one, scipy's methods or gradient ascent."""
    g0 = _start_vector(start)
    c = planner.config
    if c.method == "BFGS":
        return optimise_batch(planner, g0[None], c.max_iter)[0]
    t0 = time.perf_counter()
    planner.evaluations = 0
    start_score = planner.objective_score(g0)
    traj: list = []
    record = _recorder(planner, traj)
    record(g0)
    if c.method == "gradient":
        g, it, ok = _gradient_ascent(planner, g0, record)
    else:
        opts: dict[str, Any] = {"maxiter": c.max_iter, "gtol": c.gtol}
        method = c.method.removeprefix("scipy-")
        if method == "BFGS":
            opts["hess_inv0"] = c.inverse_hessian0()
        r = minimize(planner.objective, g0, jac=True, method=method, callback=record, options=opts)
        g, it, ok = r.x, int(r.nit), bool(r.success)
    g = wrap(g)
    s = planner.objective_score(g)
    d = planner.distance(g)[0]
    f = -planner.objective(g)[0]
    return PlanResult(
        start=wrap(g0),
        g=g,
        pose_camera=decode(g),
        pose_object=planner.pose_object(g),
        score=s,
        start_score=start_score,
        distance=d,
        objective=f,
        iterations=it,
        evaluations=planner.evaluations,
        seconds=time.perf_counter() - t0,
        success=ok,
        trajectory=traj,
    )


@dataclass
class _Batch:
    """Where each start of a batched BFGS stands: g, -f, -grad f, x1, d, inverse Hessian, counts."""

    G: np.ndarray
    F: np.ndarray
    Gr: np.ndarray
    S: np.ndarray
    D: np.ndarray
    H: np.ndarray
    evals: np.ndarray
    iters: np.ndarray
    success: np.ndarray
    active: np.ndarray
    traj: list


def _directions(b: _Batch, a: np.ndarray, H0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The quasi-Newton directions of the active starts `a` and their slopes; a start whose
    direction does not descend restarts from the scaled gradient."""
    P = -np.einsum("nij,nj->ni", b.H[a], b.Gr[a])
    slope = np.sum(b.Gr[a] * P, axis=1)
    bad = slope >= 0
    if bad.any():
        b.H[a[bad]] = H0
        P[bad] = -b.Gr[a[bad]] @ H0
        slope[bad] = np.sum(b.Gr[a[bad]] * P[bad], axis=1)
    return P, slope


def _line_search(planner, b: _Batch, a: np.ndarray, P: np.ndarray, slope: np.ndarray):
    """Backtracking (Armijo) from a first trial point at most max_step away (the barrier's
    curvature near contact can make the quasi-Newton step far too long, and each halving costs
    an evaluation), all starts' trial points evaluated together. Returns (accepted, X, F, Gr, S, D)."""
    c = planner.config
    nt, nr = np.linalg.norm(P[:, :3], axis=1), np.linalg.norm(P[:, 3:], axis=1)
    step = np.minimum(
        1.0,
        np.minimum(c.max_step_translation / np.maximum(nt, 1e-300), c.max_step_rotation / np.maximum(nr, 1e-300)),
    )
    ok = np.zeros(len(a), dtype=bool)
    Xn, Fn, Gn, Sn, Dn = b.G[a].copy(), b.F[a].copy(), b.Gr[a].copy(), b.S[a].copy(), b.D[a].copy()
    for _ls in range(30):
        todo = np.flatnonzero(~ok)
        if not len(todo):
            break
        X = b.G[a[todo]] + step[todo, None] * P[todo]
        f, g, s_, d_ = planner.objective_batch(X)
        b.evals[a[todo]] += 1
        acc = f <= b.F[a[todo]] + 1e-4 * step[todo] * slope[todo]
        j = todo[acc]
        Xn[j], Fn[j], Gn[j], Sn[j], Dn[j] = X[acc], f[acc], g[acc], s_[acc], d_[acc]
        ok[j] = True
        step[todo[~acc]] *= 0.5
    return ok, Xn, Fn, Gn, Sn, Dn


def _accept(planner, b: _Batch, a: np.ndarray, ok: np.ndarray, Xn, Fn, Gn, Sn, Dn) -> None:
    """Moves the starts whose line search succeeded, with the BFGS update of their inverse
    Hessians; stops those that improved by less than ftol, or found no step that improves."""
    stalled = ~ok  # no step improves: stationary up to rounding
    b.success[a[stalled]] = True
    b.active[a[stalled]] = False
    j = np.flatnonzero(ok)
    if not len(j):
        return
    idx = a[j]
    sv, yv = Xn[j] - b.G[idx], Gn[j] - b.Gr[idx]
    for k, i in enumerate(idx):
        ys = float(yv[k] @ sv[k])
        if ys > 1e-12:  # curvature condition: the BFGS update keeps H positive definite
            rho = 1.0 / ys
            V = np.eye(6) - rho * np.outer(sv[k], yv[k])
            b.H[i] = V @ b.H[i] @ V.T + rho * np.outer(sv[k], sv[k])
        b.traj[i].append((wrap(Xn[j[k]]), float(Sn[j[k]]), float(Dn[j[k]])))
    small = b.F[idx] - Fn[j] < planner.config.ftol * (1 + np.abs(b.F[idx]))
    b.G[idx], b.F[idx], b.Gr[idx], b.S[idx], b.D[idx] = Xn[j], Fn[j], Gn[j], Sn[j], Dn[j]
    b.iters[idx] += 1
    b.success[idx[small]] = True
    b.active[idx[small]] = False


def optimise_batch(planner, starts, max_iter: int) -> list[PlanResult]:
    """The project's BFGS on one start or many at once ((n, 4, 4) or (n, 6)): per start the BFGS
    update of its own inverse Hessian (from `PlanConfig.inverse_hessian0`), a backtracking (Armijo)
    line search from a first step of at most max_step, all starts' trial points evaluated
    together. A start is the same whatever the batch around it. Stops a start at gtol, when an
    iteration improves it by less than ftol (relative), when no step improves it, or at
    max_iter iterations. `seconds` of each result is the batch's time / n."""
    c = planner.config
    G = np.array(starts, dtype=np.float64)  # a copy: updated in place below
    if G.ndim == 3:
        G = encode(G)
    if G.ndim != 2 or G.shape[1] != 6 or not np.all(np.isfinite(G)):
        raise ValueError(f"starts must be finite (n, 4, 4) poses or (n, 6) g, got shape {G.shape}")
    n = len(G)
    t0 = time.perf_counter()
    planner.evaluations = 0
    G0 = G.copy()
    H0 = c.inverse_hessian0()
    F, Gr, S, D = planner.objective_batch(G)
    S0 = S.copy()
    b = _Batch(
        G=G,
        F=F,
        Gr=Gr,
        S=S,
        D=D,
        H=np.tile(H0, (n, 1, 1)),
        evals=np.ones(n, dtype=int),
        iters=np.zeros(n, dtype=int),
        success=np.zeros(n, dtype=bool),
        active=np.ones(n, dtype=bool),
        traj=[[(wrap(G[i]), float(S[i]), float(D[i]))] for i in range(n)],
    )
    for _ in range(max_iter):
        done = b.active & (np.linalg.norm(b.Gr, axis=1) < c.gtol)
        b.success |= done
        b.active &= ~done
        a = np.flatnonzero(b.active)
        if not len(a):
            break
        P, slope = _directions(b, a, H0)
        _accept(planner, b, a, *_line_search(planner, b, a, P, slope))
    seconds = (time.perf_counter() - t0) / max(n, 1)
    return [_batch_result(planner, b, i, G0[i], float(S0[i]), seconds) for i in range(n)]


def _batch_result(planner, b: _Batch, i: int, g0: np.ndarray, start_score: float, seconds: float) -> PlanResult:
    g = wrap(b.G[i])
    d = float(b.D[i]) if planner.config.barrier else planner.distance(g)[0]
    return PlanResult(
        start=wrap(g0),
        g=g,
        pose_camera=decode(g),
        pose_object=planner.pose_object(g),
        score=float(b.S[i]),
        start_score=start_score,
        distance=d,
        objective=float(-b.F[i]),
        iterations=int(b.iters[i]),
        evaluations=int(b.evals[i]),
        seconds=seconds,
        success=bool(b.success[i]),
        trajectory=b.traj[i],
    )
