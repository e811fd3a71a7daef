"""Grasp planning by optimising the learned score plus a collision barrier (paper IV.B): the
settings and results (`config`), the network's pose stage in numpy (`head`), the objective
(`planner`), its optimisers (`optimisers`), and verified planning, which simulates the best plans
before answering (`verify`)."""

from .config import METHODS, SCORES, PlanConfig, PlanResult
from .head import NumpyHead
from .planner import Planner, one_blas_thread
from .verify import VERIFY_K, VERIFY_SHAKES, VerifiedPlan, verify

__all__ = [
    "METHODS",
    "SCORES",
    "VERIFY_K",
    "VERIFY_SHAKES",
    "NumpyHead",
    "PlanConfig",
    "PlanResult",
    "Planner",
    "VerifiedPlan",
    "one_blas_thread",
    "verify",
]
