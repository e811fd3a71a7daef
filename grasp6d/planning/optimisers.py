"""The planner's optimisers: the project's BFGS, in the core, on one start or many at once (the
starts in parallel), and, one start at a time, scipy's BFGS or L-BFGS-B or the paper's gradient
ascent.

They take a `Planner` (its `objective`, `objective_score`, `distance`, `pose_object`,
`last_evaluation`, `config` and `evaluations`, and `run_bfgs` for the core's BFGS) and return
`PlanResult`s.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy.optimize import minimize

from .._internal.checks import as_g_batch, as_rigid_poses
from ..poses import decode, encode, wrap
from .config import PlanResult


def as_starts(starts, name: str = "starts") -> np.ndarray:
    """Starts as (n, 6) g: (n, 4, 4) or (4, 4) rigid poses in the camera frame, or (n, 6) or (6,) g."""
    a = np.asarray(starts)
    if a.ndim >= 2 and a.shape[-2:] == (4, 4):
        return encode(as_rigid_poses(a, name))
    return as_g_batch(a, name)


def _start_vector(start) -> np.ndarray:
    G = as_starts(start, "start")
    if len(G) != 1:
        raise ValueError(f"start must be one (4, 4) pose or (6,) g, got {len(G)} starts")
    return G[0]


def _recorder(planner, trajectory: list):
    """A callback that appends (g, score, d) of each iterate, reusing the latest evaluation's."""

    def record(g):
        last = planner.last_evaluation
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


def optimise_batch(planner, starts, max_iter: int) -> list[PlanResult]:
    """The project's BFGS on one start or many ((n, 4, 4) or (n, 6)), in the core
    (`_core.PlanObjective.bfgs`, the starts in parallel on `PlanConfig.threads` cores): per start
    the BFGS update of its own inverse Hessian (from `PlanConfig.inverse_hessian0`), a backtracking
    (Armijo) line search from a first step of at most max_step, and a restart from the scaled
    gradient where the direction does not descend (a kink of the barrier or the ReLU network). A
    start is the same whatever the batch around it. Stops a start at gtol, when an iteration
    improves it by less than ftol (relative), when no step improves it, or at max_iter
    iterations. `seconds` of each result is the batch's time / n."""
    c = planner.config
    G = as_starts(starts)
    n = len(G)
    t0 = time.perf_counter()
    runs = planner.run_bfgs(G, max_iter)
    planner.evaluations = int(runs.evaluations.sum())
    seconds = (time.perf_counter() - t0) / max(n, 1)
    lengths = runs.trajectory_lengths
    first = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(int)
    results = []
    for i in range(n):
        rows = runs.trajectories[first[i] : first[i] + lengths[i]]
        g = wrap(runs.g[i])
        results.append(
            PlanResult(
                start=wrap(G[i]),
                g=g,
                pose_camera=decode(g),
                pose_object=planner.pose_object(g),
                score=float(runs.score[i]),
                start_score=float(rows[0, 6]),
                distance=float(runs.distance[i]) if c.barrier else planner.distance(g)[0],
                objective=float(-runs.value[i]),
                iterations=int(runs.iterations[i]),
                evaluations=int(runs.evaluations[i]),
                seconds=seconds,
                success=bool(runs.success[i]),
                trajectory=[(r[:6].copy(), float(r[6]), float(r[7])) for r in rows],
            )
        )
    return results
