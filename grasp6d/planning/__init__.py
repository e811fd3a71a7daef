"""Grasp planning by optimising the learned score plus a collision barrier (paper IV.B): the
settings and results (`config`), the network's pose stage for the core (`head`), the objective
(`planner`, evaluated in the Rust core), its optimisers (`optimisers`), and verified planning, which simulates the best plans
before answering (`verify`)."""

from .config import METHODS, SCORES, PlanConfig, PlanResult
from .head import pose_head
from .planner import Planner, one_blas_thread
from .verify import VERIFY_K, VERIFY_SHAKES, VerifiedPlan, verify

__all__ = [
    "METHODS",
    "SCORES",
    "VERIFY_K",
    "VERIFY_SHAKES",
    "PlanConfig",
    "PlanResult",
    "Planner",
    "VerifiedPlan",
    "one_blas_thread",
    "pose_head",
    "verify",
]
