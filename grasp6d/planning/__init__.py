"""Grasp planning by optimising the learned score plus a collision barrier (paper IV.B): the
settings and results (`config`), the network's pose stage in numpy (`head`), the objective
(`planner`) and its optimisers (`optimisers`)."""

from .config import METHODS, PlanConfig, PlanResult
from .head import NumpyHead
from .planner import Planner, one_blas_thread

__all__ = ["METHODS", "NumpyHead", "PlanConfig", "PlanResult", "Planner", "one_blas_thread"]
