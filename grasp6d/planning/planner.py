"""Grasp planning by optimising the learned score (paper IV.B).

From a depth image I and a start g (the paper's (x, y, z, roll, pitch, yaw) of the hand in the
image's camera frame), maximise

    f(g) = x1(g, I) - alpha / (eps + d(hand, object)) - workspace(g)

where x1 is the CNN's robust logit (`PlanConfig.score` offers the log-odds and the log
probability in its place) and d the signed hand-object distance (the paper assumes the
object's model is known for the distance). The image enters only the convolutional stage, so its
features are computed once and every step evaluates only the pose stage (`NumpyHead`).
Gradients: x1 through the head; d from the Rust core (a twist in the object frame), brought to g by
the chain rule (`grasp6d.poses.rpy_jacobian`). Angles leaving [0, 2 pi) are wrapped back before
the network sees them. The optimisers are in `optimisers`.
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from threadpoolctl import ThreadpoolController

from ..geometry import depth as depth_images
from ..geometry.queries import hand_distance
from ..poses import decode, features_of_rpy, rpy_jacobian
from .config import PlanConfig, PlanResult
from .head import NumpyHead
from .optimisers import optimise, optimise_batch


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


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (n, 3) arrays (np.cross is slow on small arrays)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


class Planner:
    """Optimises grasps for one depth image of one object.

    `rotation` is the object's orientation in the image (as stored with dataset images; identity
    for an object rendered as it is), which places the object frame in the camera frame."""

    def __init__(self, model, hand, obj, depth, camera, rotation=None, config: PlanConfig | None = None):
        self.model, self.hand, self.obj, self.camera = model, hand, obj, camera
        model.config.check_hand(hand, "planning")
        self.config = config or PlanConfig()
        self.config.validate()
        self.encoding = model.config.encoding
        depth = np.asarray(depth, dtype=np.float32)
        if depth.ndim != 2:
            raise ValueError(f"depth must be one (H, W) image, got shape {depth.shape}")
        self.depth = torch.from_numpy(depth)[None, None]
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        self.rotation = R  # the object's orientation in the image's world frame
        #: the object frame in the camera frame, and its inverse
        self.object_in_camera = depth_images.object_in_camera(R[None], camera)[0]
        self.camera_in_object = np.linalg.inv(self.object_in_camera)
        self.model.eval()
        with torch.no_grad():
            self.features = model.features(self.depth).detach()  # once per image
        # the objective's head: x1, or the log-odds under which log_prob is taken too
        self._score_head = NumpyHead(model, self.features, "x1" if self.config.score == "x1" else "log_odds")
        # the farthest corner of the object's bounding box from its centre of mass, plus the margin
        lo, hi = obj.bounds
        self.workspace_radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi)))) + self.config.workspace_margin
        self.evaluations = 0
        self._last: tuple[np.ndarray, float, float] | None = None  # (g, score, d) of the latest objective evaluation

    @functools.cached_property
    def _head(self) -> NumpyHead:
        """The x1 head of `logit`: the objective's own when it optimises x1, else built on first use."""
        return self._score_head if self.config.score == "x1" else NumpyHead(self.model, self.features)

    @property
    def C(self) -> np.ndarray:
        """The former name of `object_in_camera`."""
        return self.object_in_camera

    # --- pieces of the objective ----------------------------------------------------------------
    def logit(self, g, with_grad: bool = True, features=None):
        """x1(g) and its gradient (6,) w.r.t. g (the network sees wrapped angles). With `features`,
        through the torch head on them (the paper's way: see bench plan)."""
        F, J = features_of_rpy(np.asarray(g, dtype=np.float64)[None], self.encoding)
        if features is None:
            s, gF = self._head.batch(F, with_grad)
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
        return self.camera_in_object @ decode(np.asarray(g, dtype=np.float64))

    def distance(self, g):
        """d(g) and its gradient (6,) w.r.t. g, from the core's object-frame twist gradient."""
        G = np.asarray(g, dtype=np.float64)[None]
        d, gd = self._distance_batch(G, self.camera_in_object[None] @ decode(G))
        return float(d[0]), gd[0]

    def workspace(self, g):
        """The workspace penalty and its gradient (6,) w.r.t. g: w * max(0, |p| - R)^2 with p the
        palm origin in the object frame and R the object's bounding radius plus the margin."""
        G = np.asarray(g, dtype=np.float64)[None]
        w, gw = self._workspace_batch(G, self.camera_in_object[None] @ decode(G))
        return float(w[0]), gw[0]

    def _distance_batch(self, G: np.ndarray, T: np.ndarray):
        """d (n,) and its gradient (n, 6) w.r.t. G, T = the hand poses in the object frame. The
        core's twist gradient (v, w) is brought to g: translation in the camera frame, v = Rc dt;
        rotation w = Rc E drpy about the hand origin t, so v = -w x t and dd = w.(gw + gv x t)."""
        d, gx = hand_distance(self.hand, self.obj, T, threads=self.config.threads)
        gv, gw = gx[:, :3].astype(np.float64), gx[:, 3:].astype(np.float64)
        Rc = self.camera_in_object[:3, :3]  # camera -> object rotation
        grad = np.empty_like(G)
        grad[:, :3] = gv @ Rc
        E = Rc[None] @ rpy_jacobian(G[:, 3:])
        grad[:, 3:] = np.einsum("nij,ni->nj", E, gw + _cross(gv, T[:, :3, 3]))
        return d.astype(np.float64), grad

    def _workspace_batch(self, G: np.ndarray, T: np.ndarray):
        c = self.config
        p = T[:, :3, 3]
        r = np.sqrt(np.einsum("ni,ni->n", p, p))
        excess = np.maximum(r - self.workspace_radius, 0.0)
        grad = np.zeros_like(G)
        scale = 2 * c.workspace_weight * excess / np.maximum(r, 1e-12)
        grad[:, :3] = scale[:, None] * (p @ self.camera_in_object[:3, :3])
        return c.workspace_weight * excess**2, grad

    def objective(self, g):
        """(-f(g), -grad f(g)): the function the minimisers see."""
        F, Gr, S, D = self.objective_batch(np.asarray(g, dtype=np.float64)[None])
        self._last = (np.array(g, dtype=np.float64), float(S[0]), float(D[0]))
        return float(F[0]), Gr[0]

    def score_batch(self, G: np.ndarray):
        """The objective's logit (n,) and its gradient (n, 6) for a batch G: x1, or with a margin
        (`PlanConfig.margin_translation`, `margin_rotation`) its mean over each pose and its 12
        neighbours, in one call of the FC stage."""
        c = self.config
        if not (c.margin_translation or c.margin_rotation):
            return self._plain_scores(G)
        step = np.diag([c.margin_translation] * 3 + [c.margin_rotation] * 3)
        offsets = np.concatenate([np.zeros((1, 6)), step, -step])
        s, gs = self._plain_scores((G[:, None, :] + offsets[None]).reshape(-1, 6))
        return s.reshape(len(G), -1).mean(axis=1), gs.reshape(len(G), -1, 6).mean(axis=1)

    def objective_score(self, g) -> float:
        """The score term of the objective at one g: what results report and plans are ranked by."""
        return float(self.score_batch(np.asarray(g, dtype=np.float64)[None])[0][0])

    def _plain_scores(self, G: np.ndarray):
        """The configured score (`PlanConfig.score`) (n,) and its gradient (n, 6) w.r.t. g,
        through the network's pose features."""
        F, J = features_of_rpy(G, self.encoding)
        s, gF = self._head_scores(F)
        gs = np.einsum("nd,ndk->nk", gF, J)
        if self.config.score == "log_prob":  # log sigmoid(s), and its slope sigmoid(-s)
            slope = 0.5 * (1.0 - np.tanh(0.5 * s))
            s, gs = -np.logaddexp(0.0, -s), slope[:, None] * gs
        return s, gs

    def _head_scores(self, F: np.ndarray):
        """The head's output (x1, or the log-odds under log_prob too) (n,) and its gradient (n, d)
        w.r.t. the pose features F, through the cached image features (`NumpyHead`)."""
        return self._score_head.batch(F)

    def objective_batch(self, G: np.ndarray):
        """The objective for a batch G (n, 6): (-f (n,), -grad f (n, 6), its score (n,), d (n,)),
        with one call of the FC stage and one (rayon) distance call for all of them."""
        c = self.config
        G = np.asarray(G, dtype=np.float64)
        s, gs = self.score_batch(G)
        T = self.camera_in_object[None] @ decode(G)
        wp, gw = self._workspace_batch(G, T)
        f, gf = s - wp, gs - gw
        d = np.full(len(G), np.nan)
        if c.barrier:
            d, gd = self._distance_batch(G, T)
            den = np.maximum(c.eps + d, 1e-12)  # inside the object (d < -eps) the barrier is capped, not flipped
            f = f - c.alpha / den
            gf = gf + (c.alpha / den**2)[:, None] * gd
        self.evaluations += len(G)
        return -f, -gf, s, d

    # --- optimisation ---------------------------------------------------------------------------
    @one_blas_thread
    def plan(self, start) -> PlanResult:
        """Optimises from one start (a (4, 4) hand pose in the camera frame or a (6,) g) with the
        configured method (`optimisers.optimise`)."""
        return optimise(self, start)

    @one_blas_thread
    def plan_batch(self, starts) -> list[PlanResult]:
        """The project's BFGS on many starts at once ((n, 4, 4) or (n, 6); `optimisers.optimise_batch`)."""
        return optimise_batch(self, starts, self.config.batch_max_iter)

    def plan_many(self, starts) -> list[PlanResult]:
        """Optimises each start ((n, 4, 4) or (n, 6)); results in the same order. BFGS with
        `config.batched`: one vectorised batch (`plan_batch`: batch_max_iter iterations each, in
        less time than one by one); otherwise `plan` for each."""
        starts = np.asarray(starts, dtype=np.float64)
        if self.config.method == "BFGS" and self.config.batched and len(starts) > 1:
            return self.plan_batch(starts)
        return [self.plan(s) for s in starts]

    def best(self, results: list[PlanResult]) -> PlanResult:
        """The result with the highest predicted score among those clear of the object."""
        clear = [r for r in results if r.distance >= 0] or results
        return max(clear, key=lambda r: r.score)
