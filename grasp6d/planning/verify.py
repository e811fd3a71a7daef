"""Verified planning, beyond the paper: the barrier already needs the object's model, so the
planner can also simulate its best plans on it before answering. The K best distinct plans (by
predicted score, clear of the object) are simulated with their own shakes (the `verify` seed
stream, never the shakes an evaluation tests with), and the best one that held is returned. By
default a plan must hold through twice the paper's ten shakes: a margin, since the shakes it
will meet are others."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .._internal import seeds
from ..labels import ROBUST
from ..objects.mesh import Object
from ..simulation import simulate
from .config import PlanResult

#: Two plans are distinct when their palms are this far apart (m) or their orientations differ by
#: this angle (rad): closer plans would be simulated as almost the same grasp.
DISTINCT_TRANSLATION = 0.01
DISTINCT_ROTATION = np.radians(15.0)
#: Plans simulated, and the shakes each must hold through, by default.
VERIFY_K = 8
VERIFY_SHAKES = 20


@dataclass
class VerifiedPlan:
    """The plan chosen after simulation, and what the simulation said of every plan it tried."""

    result: PlanResult  #: the chosen plan
    chosen: int  #: its index in `tried`
    held: bool  #: whether it held through every shake of its verification
    tried: list[PlanResult]  #: the plans simulated, best predicted first
    labels: list[str]  #: their simulated labels
    shakes_survived: list[int]
    seconds: float  #: wall time of the verification (the simulations)

    def to_dict(self) -> dict:
        """The verification as a JSON-ready summary: held, how many plans were tried, their labels and
        shakes survived, the chosen index and the time (not the plans themselves)."""
        return {
            "held": self.held,
            "tried": len(self.tried),
            "labels": self.labels,
            "shakes_survived": self.shakes_survived,
            "chosen": self.chosen,
            "seconds": self.seconds,
        }


def distinct_best(results: list[PlanResult], k: int) -> list[PlanResult]:
    """Up to `k` plans, best predicted first, clear of the object (all plans if none is), each
    distinct from those before it."""
    pool = [r for r in results if r.distance >= 0] or list(results)
    chosen: list[PlanResult] = []
    for r in sorted(pool, key=lambda r: -r.score):
        if all(not _close(r.pose_object, c.pose_object) for c in chosen):
            chosen.append(r)
        if len(chosen) == k:
            break
    return chosen


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    dt = np.linalg.norm(a[:3, 3] - b[:3, 3])
    cos = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2
    return bool(dt < DISTINCT_TRANSLATION and np.arccos(np.clip(cos, -1.0, 1.0)) < DISTINCT_ROTATION)


def verify(
    planner,
    results: list[PlanResult],
    k: int = VERIFY_K,
    shakes: int = VERIFY_SHAKES,
    seed: int = 0,
    estimate: Object | None = None,
) -> VerifiedPlan:
    """Simulates the `k` best distinct of `results` on the planner's object, or on `estimate` (an
    object built in the same input coordinates, as `observation.completion`'s), and returns the best
    predicted one that held (robust); if none did, the one that survived the most shakes."""
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    if not results:
        raise ValueError("no plans to verify")
    t0 = time.perf_counter()
    tried = distinct_best(results, k)
    poses = np.stack([r.pose_object for r in tried])
    if estimate is not None:  # the same poses in the estimate's object frame
        poses[:, :3, 3] += planner.obj.origin_in(estimate)
    sim = simulate(
        planner.hand,
        planner.obj if estimate is None else estimate,
        poses,
        shakes=shakes,
        seed=seeds.item_seed(seed, "verify"),
    )
    robust = np.flatnonzero(sim.labels == ROBUST)
    # np.argmax takes the first of equals: the best predicted among those that lasted longest
    pick = int(robust[0]) if len(robust) else int(np.argmax(sim.shakes_survived))
    return VerifiedPlan(
        result=tried[pick],
        chosen=pick,
        held=bool(len(robust)),
        tried=tried,
        labels=sim.names,
        shakes_survived=[int(s) for s in sim.shakes_survived],
        seconds=time.perf_counter() - t0,
    )
