"""Grasp planning by optimising the learned score (paper IV.B).

From a depth image I and a start g (the paper's (x, y, z, roll, pitch, yaw) of the hand in the
image's camera frame), maximise

    f(g) = x1(g, I) - alpha / (eps + d(hand, object)) - workspace(g)

where x1 is the CNN's robust logit (`PlanConfig.score` offers the log-odds and the log
probability in its place) and d the signed hand-object distance (the paper assumes the
object's model is known for the distance). The image enters only the convolutional stage, so its
features are computed once (`pose_head`) and every step evaluates only the pose stage. The whole
objective, its exact gradient in g and the project's BFGS run in the Rust core
(`grasp6d._core.PlanObjective`); this class holds the image, the object and the settings, and
offers each term alone. The optimisers are in `optimisers`.
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from threadpoolctl import ThreadpoolController

from .. import _core
from .._internal.checks import as_g, as_g_batch
from ..geometry import depth as depth_images
from ..geometry.hand import core_hand
from ..objects.mesh import Object, core_object
from ..poses import decode, features_of_rpy
from .config import PlanConfig, PlanResult
from .head import pose_head
from .optimisers import as_starts, optimise, optimise_batch


def as_plane(plane) -> tuple[float, float, float, float]:
    """A support plane (nx, ny, nz, offset) as four floats."""
    p = np.asarray(plane, dtype=np.float64)
    if p.shape != (4,):
        raise ValueError(f"plane must be (nx, ny, nz, offset), got shape {p.shape}")
    return (float(p[0]), float(p[1]), float(p[2]), float(p[3]))


@functools.cache
def _threadpools() -> ThreadpoolController:
    return ThreadpoolController()


def one_blas_thread(fn):
    """Runs `fn` with BLAS on one thread. The planner's products are small, so BLAS threads only
    add synchronisation, and where another process keeps a core busy OpenBLAS's threads wait on
    each other for it, many times slower (`grasp6d bench plan --busy`)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _threadpools().limit(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper


class Planner:
    """Optimises grasps for one depth image of one object.

    `rotation` is the object's orientation in the image (as stored with dataset images; identity
    for an object rendered as it is), which places the object frame in the camera frame; a (4, 4)
    pose also shifts it (an observed object, whose camera is above its estimated centre of mass).
    `plane`: a support plane (nx, ny, nz, offset) in the object frame, n.p + offset >= 0 free, that
    the barrier keeps the hand above as well (a table under an observed object). `barrier`: another
    object, built from the same input coordinates as `obj` (an estimate of an observed object:
    `grasp6d.observation.completion`), that the barrier keeps the hand out of instead of `obj`;
    everything else stays in `obj`'s frame (the image's frames, poses, the plane, the starts
    `frame.clear_starts` samples and what `verify` simulates on)."""

    def __init__(
        self,
        model,
        hand,
        obj,
        depth,
        camera,
        rotation=None,
        config: PlanConfig | None = None,
        plane=None,
        barrier: Object | None = None,
    ):
        self.model, self.hand, self.obj, self.camera = model, hand, obj, camera
        #: the object the barrier keeps the hand out of (`obj` unless given another)
        self.barrier_obj = obj if barrier is None else barrier
        shape = core_object(self.barrier_obj)
        model.config.check_hand(hand, "planning")
        model.config.check_camera(camera, "the planner's image")
        self.config = config or PlanConfig()
        self.config.validate()
        self.encoding = model.config.encoding
        depth = np.asarray(depth, dtype=np.float32)
        if depth.shape != camera.shape:
            raise ValueError(f"depth must be one {camera.shape} image of the camera, got shape {depth.shape}")
        if not np.all(np.isfinite(depth)):
            raise ValueError(
                f"depth has {int((~np.isfinite(depth)).sum())} non-finite pixels (missing readings?); "
                f"fill them, e.g. with the camera's far plane ({camera.far} m)"
            )
        self.depth = torch.from_numpy(depth)[None, None]
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        #: the object's pose (4, 4) in the image's world frame (its orientation, and a shift where
        #: the camera is not above the object frame's origin)
        self.object_pose = np.eye(4)
        if R.shape == (4, 4):
            self.object_pose = R
        else:
            self.object_pose[:3, :3] = R
        self.rotation = self.object_pose[:3, :3]  # the object's orientation in the image's world frame
        #: the object frame in the camera frame, and its inverse
        self.object_in_camera = depth_images.object_in_camera(self.object_pose[None], camera)[0]
        self.camera_in_object = np.linalg.inv(self.object_in_camera)
        self.model.eval()
        with torch.no_grad():
            self.features = model.features(self.depth).detach()  # once per image
        # the objective's head: x1, or the log-odds under which log_prob is taken too
        self._score_head = pose_head(model, self.features, "x1" if self.config.score == "x1" else "log_odds")
        # The core measures the hand in the barrier object's frame: `obj`'s shifted by where its
        # origin lies there (zero without another barrier), the plane with it.
        shift = obj.origin_in(self.barrier_obj)
        camera_in_barrier = self.camera_in_object.copy()
        camera_in_barrier[:3, 3] += shift
        core_plane = None
        if plane is not None:
            nx, ny, nz, offset = as_plane(plane)
            core_plane = (nx, ny, nz, offset - float(np.dot((nx, ny, nz), shift)))
        # the farthest corner of the object's bounding box from the core frame's origin (the
        # object's centre of mass, or the barrier object's), plus the margin: the workspace is
        # centred there
        lo, hi = obj.bounds
        corner = np.maximum(np.abs(lo + shift), np.abs(hi + shift))
        self.workspace_radius = float(np.linalg.norm(corner)) + self.config.workspace_margin
        self._objective = _core.PlanObjective(
            self._score_head,
            core_hand(hand),
            shape,
            self.encoding,
            np.ascontiguousarray(camera_in_barrier),
            self.workspace_radius,
            plane=core_plane,
        )
        self.plane = None if plane is None else np.asarray(plane, dtype=np.float64)
        self.evaluations = 0
        #: (g, score, d) of the latest `objective` evaluation (the optimisers' callbacks reuse it)
        self.last_evaluation: tuple[np.ndarray, float, float] | None = None

    #: whether the objective's score is the core's head (a subclass that scores elsewhere, through
    #: `_score_override`, cannot use the core's BFGS)
    scores_in_core = True

    @functools.cached_property
    def _head(self) -> _core.PoseHead:
        """The x1 head of `logit`: the objective's own when it optimises x1, else built on first use."""
        return self._score_head if self.config.score == "x1" else pose_head(self.model, self.features)

    # --- pieces of the objective ----------------------------------------------------------------
    def settings(self, barrier: bool | None = None) -> _core.PlanSettings:
        """The configuration as the core's objective takes it (`barrier` overrides the config's)."""
        c = self.config
        return _core.PlanSettings(
            alpha=c.alpha,
            eps=c.eps,
            barrier=c.barrier if barrier is None else barrier,
            workspace_weight=c.workspace_weight,
            log_prob=c.score == "log_prob",
            margin_translation=c.margin_translation,
            margin_rotation=c.margin_rotation,
        )

    def terms(self, G, barrier: bool | None = None) -> _core.ObjectiveTerms:
        """Every term of the objective and its gradient for a batch G (n, 6), in the core."""
        G = as_g_batch(G)
        given = self._score_override(G)
        scores, grads = (None, None) if given is None else given
        return self._objective.evaluate(G, self.settings(barrier), scores, grads, threads=self.config.threads)

    def run_bfgs(self, G: np.ndarray, max_iter: int) -> _core.BfgsRuns:
        """The core's BFGS from each start G (n, 6), the starts in parallel (`optimisers.optimise_batch`)."""
        if not self.scores_in_core:
            raise ValueError(
                "the project's BFGS runs in the core, on the core's head: this planner scores elsewhere (use a scipy method)"
            )
        bfgs = self.config.bfgs_settings(max_iter)
        return self._objective.bfgs(np.ascontiguousarray(G), self.settings(), bfgs, threads=self.config.threads)

    def _score_override(self, G: np.ndarray):
        """None: the objective scores with the core's head. A subclass may return a score (n,)
        and its gradient (n, 6) computed elsewhere (the bench's whole network)."""
        return None

    def logit(self, g, with_grad: bool = True, features=None):
        """x1(g) and its gradient (6,) w.r.t. g (the network sees wrapped angles). With `features`,
        through the torch head on them (the paper's way: see bench plan)."""
        F, J = features_of_rpy(as_g(g)[None], self.encoding)
        if features is None:
            s, gF = self._head.scores(F, with_grad)
            return float(s[0]), (None if gF is None else gF[0] @ J[0])
        dtype = self.features.dtype
        x = torch.tensor(F, dtype=dtype, requires_grad=with_grad)
        with torch.set_grad_enabled(with_grad):
            t = self.model.score(features, x)[0]
        if not with_grad:
            return float(t), None
        (grad,) = torch.autograd.grad(t, x)
        return float(t.detach()), grad[0].double().numpy() @ J[0]

    def pose_object(self, g) -> np.ndarray:
        """The hand pose in the object frame for g."""
        return self.camera_in_object @ decode(as_g(g))

    def distance(self, g):
        """d(g) (to the barrier object, and the plane if any) and its gradient (6,) w.r.t. g: the
        core's object-frame twist gradient brought to g by the chain rule (`grasp6d.planning` in
        the core's documentation)."""
        t = self.terms(as_g(g)[None], barrier=True)
        return float(t.distance[0]), t.distance_grad[0]

    def workspace(self, g):
        """The workspace penalty and its gradient (6,) w.r.t. g: w * max(0, |p| - R)^2 with p the
        palm origin in the object frame (the barrier object's, with another barrier) and R the
        object's bounding radius from there plus the margin."""
        t = self.terms(as_g(g)[None], barrier=False)
        return float(t.workspace[0]), t.workspace_grad[0]

    def objective(self, g):
        """(-f(g), -grad f(g)): the function the minimisers see."""
        g = as_g(g)
        F, Gr, S, D = self.objective_batch(g[None])
        self.last_evaluation = (g, float(S[0]), float(D[0]))
        return float(F[0]), Gr[0]

    def score_batch(self, G: np.ndarray):
        """The objective's score (n,) and its gradient (n, 6) for a batch G: the configured score
        (`PlanConfig.score`), or with a margin (`PlanConfig.margin_translation`,
        `margin_rotation`) its mean over each pose and its 12 neighbours."""
        t = self.terms(G, barrier=False)
        return t.score, t.score_grad

    def objective_score(self, g) -> float:
        """The score term of the objective at one g: what results report and plans are ranked by."""
        return float(self.score_batch(as_g(g)[None])[0][0])

    def objective_batch(self, G: np.ndarray):
        """The objective for a batch G (n, 6): (-f (n,), -grad f (n, 6), its score (n,), d (n,),
        NaN without the barrier), the poses in parallel in the core."""
        t = self.terms(G)
        self.evaluations += len(t.value)
        return t.value, t.grad, t.score, t.distance

    # --- optimisation ---------------------------------------------------------------------------
    @one_blas_thread
    def plan(self, start) -> PlanResult:
        """Optimises from one start (a (4, 4) hand pose in the camera frame or a (6,) g) with the
        configured method (`optimisers.optimise`)."""
        return optimise(self, start)

    @one_blas_thread
    def plan_batch(self, starts) -> list[PlanResult]:
        """The project's BFGS on many starts at once ((n, 4, 4) or (n, 6); `optimisers.optimise_batch`),
        the starts in parallel on `config.threads` cores."""
        return optimise_batch(self, starts, self.config.batch_max_iter)

    def plan_many(self, starts) -> list[PlanResult]:
        """Optimises each start ((n, 4, 4) or (n, 6)); results in the same order. BFGS with
        `config.batched`: one batch (`plan_batch`: batch_max_iter iterations each, the starts in
        parallel); otherwise `plan` for each."""
        G = as_starts(starts)
        if self.config.method == "BFGS" and self.config.batched and len(G) > 1:
            return self.plan_batch(G)
        return [self.plan(g) for g in G]

    def best(self, results: list[PlanResult]) -> PlanResult:
        """The result with the highest predicted score among those clear of the object."""
        if not results:
            raise ValueError("no results to choose from")
        clear = [r for r in results if r.distance >= 0] or results
        return max(clear, key=lambda r: r.score)
