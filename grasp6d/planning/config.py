"""The planner's settings and results."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _core
from .._internal.checks import as_count, as_threads

#: "BFGS": the project's, in the Rust core (`optimisers.optimise_batch`: a backtracking line search
#: from a capped first step, and a restart from the scaled gradient at a kink), for one start or
#: many at once;
#: "scipy-BFGS": scipy's (a Wolfe line search, whose runs end at a kink of the barrier or of the
#: ReLU network, "precision loss", far from a stationary point); "L-BFGS-B": scipy's;
#: "gradient": the paper's steepest ascent
METHODS = ("BFGS", "scipy-BFGS", "L-BFGS-B", "gradient")
#: the objective's score: the paper's robust logit x1; the log-odds x1 - x0 (what the softmax
#: classifier was trained on: x1 alone can rise with x0 at no gain in probability); or the log
#: probability of robust, log sigmoid(x1 - x0), which stops rewarding a score once it is sure
SCORE_NAMES = {"x1": "robust logit x1", "log_odds": "log-odds x1 - x0", "log_prob": "log p(robust)"}
SCORES = tuple(SCORE_NAMES)


@dataclass
class PlanConfig:
    """Optimisation settings (`barrier=False` drops the collision term). The defaults were tuned
    on validation problems, never the test ones (docs/results/planner_tuning.json): the log-odds
    score, and a barrier of alpha / eps = 200 at contact, 2 at 1 mm and 0.2 at 1 cm (the paper:
    x1 and "about 500, compared to common values of 2 to 4 for x1"). Two additions to the paper: BFGS starts from a
    scaled inverse Hessian (translation and rotation differ in units, and the barrier's steep
    gradient would otherwise make the first trial step far too long), and a workspace bound (a
    quadratic penalty once the palm is farther from the object than any qualified grasp can be),
    because the barrier alone rewards flying away wherever the network is flat."""

    alpha: float = 2e-3
    eps: float = 1e-5
    barrier: bool = True
    method: str = "BFGS"
    score: str = "log_odds"  #: one of SCORES ("x1": the paper's)
    max_iter: int = 50  #: iterations at most of one start (`plan`), whatever the method
    gtol: float = 1e-4
    #: iterations at most of each start of `plan_batch` (many starts, the best of which is kept:
    #: less polish per start, so that 64 starts stay within their time target)
    batch_max_iter: int = 30
    max_step_translation: float = 0.01  #: the project's BFGS: longest first trial step, translation (m)
    max_step_rotation: float = 0.2  #: the project's BFGS: longest first trial step, rotation (rad)
    #: the project's BFGS also stops a start whose objective improved by less than ftol * (1 + |f|) in an iteration
    ftol: float = 1e-7
    lr: float = 1e-4  #: gradient ascent's first step (halved when it overshoots; the paper notes that it spends its effort on translation)
    step_translation: float = 1e-5  #: BFGS initial inverse Hessian, translation (m^2 per unit objective)
    step_rotation: float = 1e-3  #: BFGS initial inverse Hessian, rotation (rad^2 per unit objective)
    workspace_margin: float = 0.15  #: m beyond the object's bounding sphere the palm may go freely
    workspace_weight: float = 1e4  #: penalty per m^2 beyond it (1 at 1 cm)
    #: a score that prefers margins (beyond the paper; 0 turns it off): the objective's logit is the
    #: mean over the pose and its 12 neighbours +- margin_translation (m) and +- margin_rotation (rad)
    #: along each coordinate of g, so a plan on a narrow ridge of the score counts less
    margin_translation: float = 0.0
    margin_rotation: float = 0.0
    batched: bool = True  #: plan_many with BFGS: all starts as one batch, in parallel (else `plan` on each)
    threads: int | None = None  #: cores for a batch of starts or poses in the core (None: all; one start runs on one)

    @property
    def score_name(self) -> str:
        """The objective's score in words, for tables and pictures."""
        return SCORE_NAMES[self.score] + (
            " (mean of neighbours)" if self.margin_translation or self.margin_rotation else ""
        )

    def inverse_hessian0(self) -> np.ndarray:
        """BFGS's initial inverse Hessian (6, 6): step_translation and step_rotation on the diagonal."""
        return np.diag([self.step_translation] * 3 + [self.step_rotation] * 3)

    def bfgs_settings(self, max_iter: int) -> _core.BfgsSettings:
        """The project's BFGS settings as the core takes them, with `max_iter` iterations at most."""
        return _core.BfgsSettings(
            max_iter=max_iter,
            gtol=self.gtol,
            ftol=self.ftol,
            max_step_translation=self.max_step_translation,
            max_step_rotation=self.max_step_rotation,
            step_translation=self.step_translation,
            step_rotation=self.step_rotation,
        )

    def validate(self) -> None:
        """Refuses an unknown method or score and out-of-range settings, naming them."""
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.score not in SCORES:
            raise ValueError(f"score must be one of {SCORES}, got {self.score!r}")
        if not (self.alpha >= 0 and self.eps > 0 and self.max_iter >= 1 and self.batch_max_iter >= 1 and self.lr > 0):
            raise ValueError("need alpha >= 0, eps > 0, max_iter >= 1, batch_max_iter >= 1, lr > 0")
        if not (
            self.step_translation > 0
            and self.step_rotation > 0
            and self.workspace_margin > 0
            and self.workspace_weight >= 0
        ):
            raise ValueError("need step_translation, step_rotation, workspace_margin > 0 and workspace_weight >= 0")
        if not (self.margin_translation >= 0 and self.margin_rotation >= 0):
            raise ValueError("need margin_translation >= 0 and margin_rotation >= 0")
        for name in ("max_iter", "batch_max_iter"):
            as_count(getattr(self, name), name)
        as_threads(self.threads)


@dataclass
class PlanResult:
    """One optimisation: start and final poses (camera and object frames), score, distance."""

    start: np.ndarray  #: (6,) start g
    g: np.ndarray  #: (6,) final g, angles in [0, 2 pi)
    pose_camera: np.ndarray  #: (4, 4) final hand pose in the camera frame
    pose_object: np.ndarray  #: (4, 4) final hand pose in the object frame
    score: float  #: final score: the objective's (PlanConfig.score_name)
    start_score: float
    distance: float  #: final signed distance (m)
    objective: float  #: final f(g)
    iterations: int
    evaluations: int
    seconds: float
    success: bool  #: the optimiser's own convergence flag
    trajectory: list = field(default_factory=list)  #: (g, score, d) per iteration

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (arrays as lists, the trajectory as records)."""
        d = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items() if k != "trajectory"}
        d["trajectory"] = [{"g": g.tolist(), "score": s, "distance": dd} for g, s, dd in self.trajectory]
        return d
