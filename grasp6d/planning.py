"""Grasp planning by optimising the learned score (paper IV.B).

From a depth image I and a start pose g (the paper's (x, y, z, roll, pitch, yaw) of the hand in
the image's camera frame), maximise

    f(g) = x1(g, I) - alpha / (eps + d(hand, object))

where x1 is the CNN's robust logit and d the signed hand-object distance (the paper assumes the
object's model is known for the distance). The image enters only the convolutional stage, so its
features are computed once and every step evaluates only the pose stage. Gradients: x1 from torch
autograd; d from the Rust core (a twist in the object frame), brought to g by the chain rule.
Angles leaving [0, 2 pi) are wrapped back before the network sees them.

Defaults: eps = 1e-4 m and alpha = 0.05 m, so that the penalty is 500 at distance 0 (the paper:
"about 500, compared to common values of 2 to 4 for x1") and falls to 5 at 1 cm.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .geometry import hand_distance
from .poses import TAU, decode, encode

METHODS = ("BFGS", "L-BFGS-B", "gradient")


@dataclass
class PlanConfig:
    """Optimisation settings (defaults as above; `barrier=False` drops the collision term)."""

    alpha: float = 0.05
    eps: float = 1e-4
    barrier: bool = True
    method: str = "BFGS"
    max_iter: int = 100
    gtol: float = 1e-4
    lr: float = 1e-4  #: gradient ascent step (the paper notes it spends its effort on translation)

    def validate(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not (self.alpha >= 0 and self.eps > 0 and self.max_iter >= 1 and self.lr > 0):
            raise ValueError("need alpha >= 0, eps > 0, max_iter >= 1, lr > 0")


@dataclass
class PlanResult:
    """One optimisation: start and final poses (camera and object frames), score, distance."""

    start: np.ndarray  #: (6,) start g
    g: np.ndarray  #: (6,) final g, angles in [0, 2 pi)
    pose_camera: np.ndarray  #: (4, 4) final hand pose in the camera frame
    pose_object: np.ndarray  #: (4, 4) final hand pose in the object frame
    score: float  #: final robust logit x1
    start_score: float
    distance: float  #: final signed distance (m)
    objective: float  #: final f(g)
    iterations: int
    evaluations: int
    seconds: float
    success: bool  #: the optimiser's own convergence flag
    trajectory: list = field(default_factory=list)  #: (g, x1, d) per iteration

    def to_dict(self) -> dict:
        d = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items() if k != "trajectory"}
        d["trajectory"] = [{"g": g.tolist(), "score": s, "distance": dd} for g, s, dd in self.trajectory]
        return d


def wrap(g: np.ndarray) -> np.ndarray:
    """Angles of g (..., 6) wrapped into [0, 2 pi)."""
    g = np.array(g, dtype=np.float64)
    g[..., 3:] = np.mod(g[..., 3:], TAU)
    return g


def rpy_jacobian(rpy) -> np.ndarray:
    """E (3, 3): the spatial angular velocity of R = Rz(y) Ry(p) Rx(r) is E @ d(r, p, y)."""
    r, p, y = rpy
    cz, sz, cy, sy = np.cos(y), np.sin(y), np.cos(p), np.sin(p)
    ex = np.array([cz * cy, sz * cy, -sy])  # Rz Ry e_x
    ey = np.array([-sz, cz, 0.0])  # Rz e_y
    return np.stack([ex, ey, [0.0, 0.0, 1.0]], axis=1)


class Planner:
    """Optimises grasps for one depth image of one object.

    `rotation` is the object's orientation in the image (as stored with dataset images; identity
    for an object rendered as it is), which places the object frame in the camera frame."""

    def __init__(self, model, hand, obj, depth, camera, rotation=None, config: PlanConfig | None = None):
        import torch

        from .images import object_in_camera

        self.model, self.hand, self.obj, self.camera = model, hand, obj, camera
        self.config = config or PlanConfig()
        self.config.validate()
        if model.config.encoding != "rpy":
            raise ValueError(f"the planner optimises the paper's (x, y, z, roll, pitch, yaw); model encoding is {model.config.encoding!r}")
        depth = np.asarray(depth, dtype=np.float32)
        if depth.ndim != 2:
            raise ValueError(f"depth must be one (H, W) image, got shape {depth.shape}")
        self.depth = torch.from_numpy(depth)[None, None]
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        self.C = object_in_camera(R[None], camera)[0]  # object frame in the camera frame
        self.C_inv = np.linalg.inv(self.C)
        self.model.eval()
        with torch.no_grad():
            self.features = model.features(self.depth).detach()  # once per image
        self.evaluations = 0

    # --- pieces of the objective ----------------------------------------------------------------
    def logit(self, g, with_grad: bool = True, features=None):
        """x1(g) and its gradient (6,) w.r.t. g (the network sees wrapped angles)."""
        import torch

        f = self.features if features is None else features
        x = torch.tensor(wrap(g)[None], dtype=f.dtype, requires_grad=with_grad)
        with torch.set_grad_enabled(with_grad):
            s = self.model.score(f, x)[0]
        if not with_grad:
            return float(s), None
        (grad,) = torch.autograd.grad(s, x)
        return float(s.detach()), grad[0].double().numpy()

    def pose_object(self, g) -> np.ndarray:
        """The hand pose in the object frame for g."""
        return self.C_inv @ decode(np.asarray(g, dtype=np.float64))

    def distance(self, g):
        """d(g) and its gradient (6,) w.r.t. g, from the core's object-frame twist gradient."""
        T = self.pose_object(g)
        d, gx = hand_distance(self.hand, self.obj, T, threads=1)
        gv, gw = gx[0, :3], gx[0, 3:]
        Rc = self.C_inv[:3, :3]  # camera -> object rotation
        t_obj = T[:3, 3]
        grad = np.empty(6)
        grad[:3] = Rc.T @ gv  # translation in the camera frame: v = Rc dt
        # rotation: w = Rc E drpy, and the origin stays put: v = -w x t_obj, so
        # dd = gv.v + gw.w = w.(gw + gv x t_obj)
        E = Rc @ rpy_jacobian(np.asarray(g)[3:])
        grad[3:] = E.T @ (gw + np.cross(gv, t_obj))
        return float(d[0]), grad

    def objective(self, g):
        """(-f(g), -grad f(g)): the function the minimisers see."""
        self.evaluations += 1
        s, gs = self.logit(g)
        if not self.config.barrier:
            return -s, -gs
        d, gd = self.distance(g)
        a, e = self.config.alpha, self.config.eps
        den = max(e + d, 1e-12)  # inside the object (d < -eps) the barrier is capped, not flipped
        f = s - a / den
        gf = gs + a / den**2 * gd
        return -f, -gf

    # --- optimisation ---------------------------------------------------------------------------
    def plan(self, start) -> PlanResult:
        """Optimises from one start (a (4, 4) hand pose in the camera frame or a (6,) g)."""
        from scipy.optimize import minimize

        g0 = np.asarray(start, dtype=np.float64)
        if g0.shape == (4, 4):
            g0 = encode(g0)
        if g0.shape != (6,) or not np.all(np.isfinite(g0)):
            raise ValueError(f"start must be a finite (4, 4) pose or (6,) g, got shape {g0.shape}")
        c = self.config
        t0 = time.perf_counter()
        self.evaluations = 0
        start_score = self.logit(g0, with_grad=False)[0]
        traj = []

        def record(g):
            traj.append((wrap(g), self.logit(g, with_grad=False)[0], self.distance(g)[0] if c.barrier else float("nan")))

        record(g0)
        if c.method == "gradient":
            g, it, ok = g0.copy(), 0, False
            for it in range(1, c.max_iter + 1):
                _, grad = self.objective(g)
                g = g - c.lr * grad
                record(g)
                if np.linalg.norm(grad) < c.gtol:
                    ok = True
                    break
        else:
            opts = {"maxiter": c.max_iter, "gtol": c.gtol} if c.method == "BFGS" else {"maxiter": c.max_iter, "gtol": c.gtol}
            r = minimize(self.objective, g0, jac=True, method=c.method, callback=record, options=opts)
            g, it, ok = r.x, int(r.nit), bool(r.success)
        g = wrap(g)
        s = self.logit(g, with_grad=False)[0]
        d = self.distance(g)[0]
        f = -self.objective(g)[0]
        return PlanResult(
            start=wrap(g0), g=g, pose_camera=decode(g), pose_object=self.pose_object(g), score=s, start_score=start_score,
            distance=d, objective=f, iterations=it, evaluations=self.evaluations, seconds=time.perf_counter() - t0,
            success=ok, trajectory=traj,
        )

    def plan_many(self, starts) -> list[PlanResult]:
        """Optimises each start ((n, 4, 4) or (n, 6)); results in the same order."""
        return [self.plan(s) for s in starts]

    def best(self, results: list[PlanResult]) -> PlanResult:
        """The result with the highest predicted score among those clear of the object."""
        clear = [r for r in results if r.distance >= 0] or results
        return max(clear, key=lambda r: r.score)
