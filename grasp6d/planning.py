"""Grasp planning by optimising the learned score (paper IV.B).

From a depth image I and a start pose g (the paper's (x, y, z, roll, pitch, yaw) of the hand in
the image's camera frame), maximise

    f(g) = x1(g, I) - alpha / (eps + d(hand, object))

where x1 is the CNN's robust logit and d the signed hand-object distance (the paper assumes the
object's model is known for the distance). The image enters only the convolutional stage, so its
features are computed once and every step evaluates only the pose stage. Gradients: x1 from torch
autograd; d from the Rust core (a twist in the object frame), brought to g by the chain rule.
Angles leaving [0, 2 pi) are wrapped back before the network sees them.

Defaults: eps = 1e-5 m and alpha = 5e-3 m, so that the penalty is 500 at distance 0 (the paper:
"about 500, compared to common values of 2 to 4 for x1"; it gives no more) and falls to 5 at 1 mm
and 0.5 at 1 cm. Measured with the shipped model on 2 x 24 perturbed problems from held-out
procedural objects (robust under 10 shakes, BFGS): alpha 0.05 / eps 1e-4 (5 at 1 cm) 54 %,
alpha 5e-3 / eps 1e-5 75 % and 88 %, alpha 5e-4 / eps 1e-6 88 % on the second set, alpha 0.5 /
eps 1e-3 21 %, no barrier 0 % and 4 % (the plans sink into the object): a barrier felt far from
the surface pushes good grasps away from it.

Two additions to the paper's objective, both documented in PlanConfig: BFGS starts from a scaled
inverse Hessian (translation and rotation differ in units, and the barrier's gradient of ~500 per
metre would otherwise make scipy's first trial step hundreds of metres long), and a workspace bound
(a quadratic penalty once the hand's palm is farther from the object than any qualified grasp can
be), because the barrier alone rewards flying away wherever the network is flat, and far from
its training data the network is meaningless.

Each step costs one FC pass: the image part of the first FC layer is computed once per image, and
the FC stage and its gradient run in numpy (about 20 us against about 400 us through torch).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import ThreadpoolController

from .geometry import hand_distance
from .poses import TAU, decode, encode

METHODS = ("BFGS", "L-BFGS-B", "gradient")


@functools.cache
def _threadpools() -> ThreadpoolController:
    return ThreadpoolController()


def one_blas_thread(fn):
    """Runs `fn` with BLAS on one thread. The planner's products are small (64 x 1000 x 100 at
    most), so BLAS threads only add synchronisation, and where another process keeps a core busy
    OpenBLAS's threads wait on each other for it, many times slower (`grasp6d bench plan --busy`)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _threadpools().limit(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper


@dataclass
class PlanConfig:
    """Optimisation settings (defaults as above; `barrier=False` drops the collision term)."""

    alpha: float = 5e-3
    eps: float = 1e-5
    barrier: bool = True
    method: str = "BFGS"
    max_iter: int = 100
    gtol: float = 1e-4
    batch_max_iter: int = (
        30  #: plan_batch's iterations at most (25 already match scipy's one-by-one objectives: bench plan)
    )
    max_step_translation: float = 0.01  #: plan_batch: longest first trial step, translation (m)
    max_step_rotation: float = 0.2  #: plan_batch: longest first trial step, rotation (rad)
    ftol: float = (
        1e-7  #: plan_batch also stops a start whose objective improved by less than ftol * (1 + |f|) in an iteration
    )
    lr: float = 1e-4  #: gradient ascent's first step (halved when it overshoots; the paper notes that it spends its effort on translation)
    step_translation: float = 1e-5  #: BFGS initial inverse Hessian, translation (m^2 per unit objective)
    step_rotation: float = 1e-3  #: BFGS initial inverse Hessian, rotation (rad^2 per unit objective)
    workspace_margin: float = 0.15  #: m beyond the object's bounding sphere the palm may go freely
    workspace_weight: float = 1e4  #: penalty per m^2 beyond it (1 at 1 cm)
    batched: bool = True  #: plan_many with BFGS: all starts as one vectorised batch (else scipy, one by one)
    threads: int | None = 1  #: Rust threads for a batch's distances (1: one core; None: all)

    def inverse_hessian0(self) -> np.ndarray:
        """BFGS's initial inverse Hessian (6, 6): step_translation and step_rotation on the diagonal."""
        return np.diag([self.step_translation] * 3 + [self.step_rotation] * 3)

    def validate(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not (self.alpha >= 0 and self.eps > 0 and self.max_iter >= 1 and self.batch_max_iter >= 1 and self.lr > 0):
            raise ValueError("need alpha >= 0, eps > 0, max_iter >= 1, batch_max_iter >= 1, lr > 0")
        if not (
            self.step_translation > 0
            and self.step_rotation > 0
            and self.workspace_margin > 0
            and self.workspace_weight >= 0
        ):
            raise ValueError("need step_translation, step_rotation, workspace_margin > 0 and workspace_weight >= 0")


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


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (n, 3) arrays (np.cross costs ~60 us per call here)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


class _NumpyHead:
    """The robust logit x1 and its gradient w.r.t. g through the FC stage, in float64 numpy. The
    first FC layer acts on [features, pose]: its image part (h0) is constant per image and is
    computed once here, so each evaluation multiplies only the pose columns (w0). Same function
    as the torch head."""

    def __init__(self, model, features):
        import torch
        import torch.nn as nn

        from .model import ROBUST_CLASS

        fc0, F = model.fc[0], model.feature_dim
        with torch.no_grad():
            self.h0 = (features @ fc0.weight[:, :F].T + fc0.bias)[0].double().numpy()
            self.w0 = fc0.weight[:, F:].double().numpy()
        self.offset = model.pose_offset.double().numpy()
        self.scale = model.pose_scale.double().numpy()
        # ("linear", W, b) | ("relu",) | ("elu",) | ("softplus", beta, threshold)
        self.layers: list[tuple[Any, ...]] = []
        for m in list(model.fc)[1:]:
            if isinstance(m, nn.Linear):
                self.layers.append(("linear", m.weight.detach().double().numpy(), m.bias.detach().double().numpy()))
            elif isinstance(m, nn.ReLU):
                self.layers.append(("relu",))
            elif isinstance(m, nn.ELU):
                self.layers.append(("elu", float(m.alpha)))
            elif isinstance(m, nn.Softplus):
                self.layers.append(("softplus", float(m.beta), float(m.threshold)))
            elif isinstance(m, nn.Dropout):
                continue  # evaluation mode
            else:
                raise ValueError(f"the planner's numpy head does not know {type(m).__name__}")
        W, b = self.layers[-1][1], self.layers[-1][2]
        self.layers[-1] = ("linear", W[ROBUST_CLASS : ROBUST_CLASS + 1], b[ROBUST_CLASS : ROBUST_CLASS + 1])

    def __call__(self, g: np.ndarray, with_grad: bool = True):
        """x1 and its gradient for one g (6,): (float, (6,) or None)."""
        s, grad = self.batch(np.asarray(g, dtype=np.float64)[None], with_grad)
        return float(s[0]), (None if grad is None else grad[0])

    def batch(self, G: np.ndarray, with_grad: bool = True):
        """x1 (n,) and its gradient (n, 6) for G (n, 6)."""
        h = self.h0[None] + ((G - self.offset) / self.scale) @ self.w0.T
        tape: list[Any] = []  # per layer: None (linear), the relu mask, or its input
        for layer in self.layers:
            kind = layer[0]
            if kind == "linear":
                tape.append(None)
                h = h @ layer[1].T + layer[2]
            elif kind == "relu":
                tape.append(h > 0)
                h = np.maximum(h, 0)
            elif kind == "elu":
                tape.append(h)
                h = np.where(h > 0, h, layer[1] * np.expm1(np.minimum(h, 0)))
            else:
                beta, thr = layer[1], layer[2]
                tape.append(h)
                h = np.where(h * beta > thr, h, np.log1p(np.exp(np.minimum(beta * h, thr))) / beta)
        s = h[:, 0].copy()
        if not with_grad:
            return s, None
        gh = np.ones((len(G), 1))
        for layer, t in zip(reversed(self.layers), reversed(tape), strict=True):
            kind = layer[0]
            if kind == "linear":
                gh = gh @ layer[1]
            elif kind == "relu":
                gh = gh * t
            elif kind == "elu":
                gh = gh * np.where(t > 0, 1.0, layer[1] * np.exp(np.minimum(t, 0)))
            else:
                beta, thr = layer[1], layer[2]
                gh = gh * np.where(t * beta > thr, 1.0, 1.0 / (1.0 + np.exp(-np.minimum(beta * t, thr))))
        return s, (gh @ self.w0) / self.scale


def wrap(g: np.ndarray) -> np.ndarray:
    """Angles of g (..., 6) wrapped into [0, 2 pi)."""
    g = np.array(g, dtype=np.float64)
    g[..., 3:] = np.mod(g[..., 3:], TAU)
    return g


def rpy_jacobian(rpy) -> np.ndarray:
    """E (..., 3, 3): the spatial angular velocity of R = Rz(y) Ry(p) Rx(r) is E @ d(r, p, y)."""
    rpy = np.asarray(rpy, dtype=np.float64)
    p, y = rpy[..., 1], rpy[..., 2]
    cz, sz, cy, sy = np.cos(y), np.sin(y), np.cos(p), np.sin(p)
    E = np.zeros((*rpy.shape[:-1], 3, 3))
    E[..., 0, 0], E[..., 1, 0], E[..., 2, 0] = cz * cy, sz * cy, -sy  # Rz Ry e_x
    E[..., 0, 1], E[..., 1, 1] = -sz, cz  # Rz e_y
    E[..., 2, 2] = 1.0  # e_z
    return E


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
            raise ValueError(
                f"the planner optimises the paper's (x, y, z, roll, pitch, yaw); model encoding is {model.config.encoding!r}"
            )
        depth = np.asarray(depth, dtype=np.float32)
        if depth.ndim != 2:
            raise ValueError(f"depth must be one (H, W) image, got shape {depth.shape}")
        self.depth = torch.from_numpy(depth)[None, None]
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        self.rotation = R  # the object's orientation in the image's world frame
        self.C = object_in_camera(R[None], camera)[0]  # object frame in the camera frame
        self.C_inv = np.linalg.inv(self.C)
        self.model.eval()
        with torch.no_grad():
            self.features = model.features(self.depth).detach()  # once per image
        self._head = _NumpyHead(model, self.features)
        # the farthest corner of the object's bounding box from its centre of mass, plus the margin
        lo, hi = obj.bounds
        self.workspace_radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi)))) + self.config.workspace_margin
        self.evaluations = 0
        self._last: tuple[np.ndarray, float, float] | None = None  # (g, x1, d) of the latest objective evaluation

    # --- pieces of the objective ----------------------------------------------------------------
    def logit(self, g, with_grad: bool = True, features=None):
        """x1(g) and its gradient (6,) w.r.t. g (the network sees wrapped angles). With `features`,
        through the torch head on them (the paper's way: see bench plan)."""
        if features is None:
            return self._head(wrap(g), with_grad)
        import torch

        dtype = self.features.dtype
        x = torch.tensor(wrap(g)[None], dtype=dtype, requires_grad=with_grad)
        with torch.set_grad_enabled(with_grad):
            s = self.model.score(features, x)[0]
        if not with_grad:
            return float(s), None
        (grad,) = torch.autograd.grad(s, x)
        return float(s.detach()), grad[0].double().numpy()

    def pose_object(self, g) -> np.ndarray:
        """The hand pose in the object frame for g."""
        return self.C_inv @ decode(np.asarray(g, dtype=np.float64))

    def distance(self, g):
        """d(g) and its gradient (6,) w.r.t. g, from the core's object-frame twist gradient."""
        G = np.asarray(g, dtype=np.float64)[None]
        d, gd = self._distance_batch(G, self.C_inv[None] @ decode(G))
        return float(d[0]), gd[0]

    def workspace(self, g):
        """The workspace penalty and its gradient (6,) w.r.t. g: w * max(0, |p| - R)^2 with p the
        palm origin in the object frame and R the object's bounding radius plus the margin."""
        G = np.asarray(g, dtype=np.float64)[None]
        w, gw = self._workspace_batch(G, self.C_inv[None] @ decode(G))
        return float(w[0]), gw[0]

    def _distance_batch(self, G: np.ndarray, T: np.ndarray):
        """d (n,) and its gradient (n, 6) w.r.t. G, T = the hand poses in the object frame. The
        core's twist gradient (v, w) is brought to g: translation in the camera frame, v = Rc dt;
        rotation w = Rc E drpy about the hand origin t, so v = -w x t and dd = w.(gw + gv x t)."""
        d, gx = hand_distance(self.hand, self.obj, T, threads=self.config.threads)
        gv, gw = gx[:, :3].astype(np.float64), gx[:, 3:].astype(np.float64)
        Rc = self.C_inv[:3, :3]  # camera -> object rotation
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
        grad[:, :3] = (2 * c.workspace_weight * excess / np.maximum(r, 1e-12))[:, None] * (p @ self.C_inv[:3, :3])
        return c.workspace_weight * excess**2, grad

    def objective(self, g):
        """(-f(g), -grad f(g)): the function the minimisers see."""
        F, Gr, S, D = self.objective_batch(np.asarray(g, dtype=np.float64)[None])
        self._last = (np.array(g, dtype=np.float64), float(S[0]), float(D[0]))
        return float(F[0]), Gr[0]

    def objective_batch(self, G: np.ndarray):
        """The objective for a batch G (n, 6): (-f (n,), -grad f (n, 6), x1 (n,), d (n,)), with one
        call of the FC stage and one (rayon) distance call for all of them."""
        c = self.config
        G = np.asarray(G, dtype=np.float64)
        s, gs = self._head.batch(wrap(G))
        T = self.C_inv[None] @ decode(G)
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
            last = self._last
            if last is not None and np.array_equal(last[0], g):  # the optimiser's latest evaluation
                traj.append((wrap(g), last[1], last[2]))
            else:
                traj.append(
                    (wrap(g), self.logit(g, with_grad=False)[0], self.distance(g)[0] if c.barrier else float("nan"))
                )

        record(g0)
        if c.method == "gradient":
            # steepest ascent on the raw g (the paper's comparison), the step halved until the
            # objective does not get worse (the barrier's gradient varies by orders of magnitude)
            g, it, ok, lr = g0.copy(), 0, False, c.lr
            f, grad = self.objective(g)
            for it in range(1, c.max_iter + 1):  # noqa: B007 - `it` is the iteration count, read after the loop
                if np.linalg.norm(grad) < c.gtol:
                    ok = True
                    break
                for _ in range(40):
                    g_new = g - lr * grad
                    f_new, grad_new = self.objective(g_new)
                    if f_new <= f:
                        break
                    lr *= 0.5
                else:
                    ok = True  # no step improves: stationary up to rounding
                    break
                g, f, grad = g_new, f_new, grad_new
                record(g)
        else:
            opts: dict[str, Any] = {"maxiter": c.max_iter, "gtol": c.gtol}
            if c.method == "BFGS":
                opts["hess_inv0"] = c.inverse_hessian0()
            r = minimize(self.objective, g0, jac=True, method=c.method, callback=record, options=opts)
            g, it, ok = r.x, int(r.nit), bool(r.success)
        g = wrap(g)
        s = self.logit(g, with_grad=False)[0]
        d = self.distance(g)[0]
        f = -self.objective(g)[0]
        return PlanResult(
            start=wrap(g0),
            g=g,
            pose_camera=decode(g),
            pose_object=self.pose_object(g),
            score=s,
            start_score=start_score,
            distance=d,
            objective=f,
            iterations=it,
            evaluations=self.evaluations,
            seconds=time.perf_counter() - t0,
            success=ok,
            trajectory=traj,
        )

    @one_blas_thread
    def plan_batch(self, starts) -> list[PlanResult]:
        """BFGS on many starts at once ((n, 4, 4) or (n, 6)): per start the BFGS update of its
        own inverse Hessian (from the same scaled start as `plan`), a backtracking (Armijo) line
        search, all starts' trial points evaluated together. Stops a start at gtol, when an
        iteration improves it by less than ftol (relative), when no step improves it, or at
        batch_max_iter. `seconds` of each result is the batch's time / n."""
        c = self.config
        G = np.array(starts, dtype=np.float64)  # a copy: updated in place below
        if G.ndim == 3:
            G = encode(G)
        if G.ndim != 2 or G.shape[1] != 6 or not np.all(np.isfinite(G)):
            raise ValueError(f"starts must be finite (n, 4, 4) poses or (n, 6) g, got shape {G.shape}")
        n = len(G)
        t0 = time.perf_counter()
        self.evaluations = 0
        G0 = G.copy()
        H0 = c.inverse_hessian0()
        H = np.tile(H0, (n, 1, 1))
        F, Gr, S, D = self.objective_batch(G)
        S0 = S.copy()
        evals = np.ones(n, dtype=int)
        iters = np.zeros(n, dtype=int)
        success = np.zeros(n, dtype=bool)
        active = np.ones(n, dtype=bool)
        traj = [[(wrap(G[i]), float(S[i]), float(D[i]))] for i in range(n)]
        for _ in range(c.batch_max_iter):
            done = active & (np.linalg.norm(Gr, axis=1) < c.gtol)
            success |= done
            active &= ~done
            a = np.flatnonzero(active)
            if not len(a):
                break
            P = -np.einsum("nij,nj->ni", H[a], Gr[a])
            slope = np.sum(Gr[a] * P, axis=1)
            bad = slope >= 0  # not a descent direction: restart from the scaled gradient
            if bad.any():
                H[a[bad]] = H0
                P[bad] = -Gr[a[bad]] @ H0
                slope[bad] = np.sum(Gr[a[bad]] * P[bad], axis=1)
            # the first trial point at most max_step away (the barrier's curvature near contact
            # can make the quasi-Newton step far too long, and each halving costs an evaluation)
            nt, nr = np.linalg.norm(P[:, :3], axis=1), np.linalg.norm(P[:, 3:], axis=1)
            step = np.minimum(
                1.0,
                np.minimum(
                    c.max_step_translation / np.maximum(nt, 1e-300), c.max_step_rotation / np.maximum(nr, 1e-300)
                ),
            )
            ok = np.zeros(len(a), dtype=bool)
            Xn, Fn, Gn, Sn, Dn = G[a].copy(), F[a].copy(), Gr[a].copy(), S[a].copy(), D[a].copy()
            for _ls in range(30):
                todo = np.flatnonzero(~ok)
                if not len(todo):
                    break
                X = G[a[todo]] + step[todo, None] * P[todo]
                f, g, s_, d_ = self.objective_batch(X)
                evals[a[todo]] += 1
                acc = f <= F[a[todo]] + 1e-4 * step[todo] * slope[todo]
                j = todo[acc]
                Xn[j], Fn[j], Gn[j], Sn[j], Dn[j] = X[acc], f[acc], g[acc], s_[acc], d_[acc]
                ok[j] = True
                step[todo[~acc]] *= 0.5
            stalled = ~ok  # no step improves: stationary up to rounding
            success[a[stalled]] = True
            active[a[stalled]] = False
            j = np.flatnonzero(ok)
            if len(j):
                idx = a[j]
                sv, yv = Xn[j] - G[idx], Gn[j] - Gr[idx]
                for k, i in enumerate(idx):
                    ys = float(yv[k] @ sv[k])
                    if ys > 1e-12:  # curvature condition: the BFGS update keeps H positive definite
                        rho = 1.0 / ys
                        V = np.eye(6) - rho * np.outer(sv[k], yv[k])
                        H[i] = V @ H[i] @ V.T + rho * np.outer(sv[k], sv[k])
                    traj[i].append((wrap(Xn[j[k]]), float(Sn[j[k]]), float(Dn[j[k]])))
                small = F[idx] - Fn[j] < c.ftol * (1 + np.abs(F[idx]))
                G[idx], F[idx], Gr[idx], S[idx], D[idx] = Xn[j], Fn[j], Gn[j], Sn[j], Dn[j]
                iters[idx] += 1
                success[idx[small]] = True
                active[idx[small]] = False
        seconds = (time.perf_counter() - t0) / max(n, 1)
        out = []
        for i in range(n):
            g = wrap(G[i])
            d = float(D[i]) if c.barrier else self.distance(g)[0]
            out.append(
                PlanResult(
                    start=wrap(G0[i]),
                    g=g,
                    pose_camera=decode(g),
                    pose_object=self.pose_object(g),
                    score=float(S[i]),
                    start_score=float(S0[i]),
                    distance=d,
                    objective=float(-F[i]),
                    iterations=int(iters[i]),
                    evaluations=int(evals[i]),
                    seconds=seconds,
                    success=bool(success[i]),
                    trajectory=traj[i],
                )
            )
        return out

    def plan_many(self, starts) -> list[PlanResult]:
        """Optimises each start ((n, 4, 4) or (n, 6)); results in the same order. BFGS with
        `config.batched`: one vectorised batch (`plan_batch`); otherwise `plan` for each."""
        starts = np.asarray(starts, dtype=np.float64)
        if self.config.method == "BFGS" and self.config.batched and len(starts) > 1:
            return self.plan_batch(starts)
        return [self.plan(s) for s in starts]

    def best(self, results: list[PlanResult]) -> PlanResult:
        """The result with the highest predicted score among those clear of the object."""
        clear = [r for r in results if r.distance >= 0] or results
        return max(clear, key=lambda r: r.score)


# --- simulation of planned grasps ---------------------------------------------------------------
def robust_after_shakes(hand, obj, poses_object, seed: int = 0, shakes: int = 10, threads=None) -> dict:
    """Simulates grasps (hand poses in the object frame): labels, and whether each holds after
    1 shake and after all `shakes` (the paper's "robust under one shake" and "under ten")."""
    from .simulation import simulate

    res = simulate(
        hand,
        obj,
        np.asarray(poses_object, dtype=np.float64).reshape(-1, 4, 4),
        shakes=shakes,
        seed=seed,
        threads=threads,
    )
    names = list(res.label_names)
    labels = np.asarray(res.labels)
    survived = np.asarray(res.shakes_survived)
    robust, loose = names.index("robust"), names.index("loose")
    held = (labels == robust) | (labels == loose)
    return {
        "label": [names[i] for i in labels],
        "robust_1": (held & (survived >= 1)) | (labels == robust),
        "robust_all": labels == robust,
        "shakes_survived": survived,
    }


# --- command line ----------------------------------------------------------------------------------
def _start_from_json(path, planner: Planner) -> np.ndarray:
    import json

    with open(path) as fh:
        d = json.loads(fh.read())
    if "g" in d:
        return np.asarray(d["g"], dtype=np.float64)
    if "pose_camera" in d:
        return encode(np.asarray(d["pose_camera"], dtype=np.float64))
    if "pose_object" in d:
        return encode(planner.C @ np.asarray(d["pose_object"], dtype=np.float64))
    raise ValueError(
        f"{path}: give 'pose_object' (4x4, hand in the object frame), 'pose_camera' (4x4) or 'g' (6 values)"
    )


def plan_figure(planner: Planner, result: PlanResult, path) -> Path:
    """The depth image with the planned hand's outline on it, the hand before and after on the
    object, and the score along the optimisation."""
    from .viz import _plt, draw_grasp, draw_grasp_on_depth, save_figure

    plt = _plt()
    fig = plt.figure(figsize=(16, 4), dpi=100)
    world = np.eye(4)
    world[:3, :3] = planner.rotation
    ax = fig.add_subplot(1, 4, 1)
    depth, bg = planner.depth[0, 0].numpy(), planner.camera.background
    start = planner.pose_object(result.start)
    draw_grasp_on_depth(
        ax,
        depth,
        planner.camera,
        planner.hand,
        world @ start,
        bg,
        "depth image: start (grey), planned (red)",
        color="0.5",
    )
    draw_grasp_on_depth(ax, depth, planner.camera, planner.hand, world @ result.pose_object, color="red", image=False)
    for k, (P, title) in enumerate(
        [
            (start, f"start: x1 = {result.start_score:.2f}"),
            (result.pose_object, f"planned: x1 = {result.score:.2f}, d = {1000 * result.distance:.1f} mm"),
        ]
    ):
        draw_grasp(fig.add_subplot(1, 4, k + 2, projection="3d"), planner.hand, planner.obj, P, title=title)
    ax = fig.add_subplot(1, 4, 4)
    s = [t[1] for t in result.trajectory]
    ax.plot(s, marker=".", label="robust logit x1")
    if planner.config.barrier:
        a, e = planner.config.alpha, planner.config.eps
        ax.plot([t[1] - a / max(e + t[2], 1e-12) for t in result.trajectory], marker=".", label="objective f")
        ax.set_ylim(min(*s, -10), max(s) + 1)
    ax.set_xlabel("iteration")
    ax.legend()
    ax.set_title(f"{planner.config.method}: {result.iterations} iterations, {1000 * result.seconds:.0f} ms", fontsize=9)
    return save_figure(fig, path)


def main(argv=None) -> int:
    """`grasp6d plan`: plans a grasp for one object from its (rendered or given) depth image."""
    import argparse
    import json
    import sys
    from pathlib import Path

    from .data import default_model_path
    from .hand import Hand
    from .images import Camera, random_rotations, render_depth
    from .model import load_model
    from .objects import Object
    from .sampling import sample_qualified

    ap = argparse.ArgumentParser(prog="grasp6d plan", description=main.__doc__)
    ap.add_argument(
        "--object", required=True, type=Path, help="mesh file (the distance barrier needs the object's model)"
    )
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--model", type=Path, help="model file or training run (default: the shipped pretrained model)")
    ap.add_argument("--start", type=Path, help="JSON with 'pose_object', 'pose_camera' or 'g'")
    ap.add_argument(
        "--starts", type=int, default=8, help="without --start: plan from N qualified grasps, keep the best predicted"
    )
    ap.add_argument("--depth", type=Path, help="a (H, W) depth image .npy (with --camera); default: render it")
    ap.add_argument("--camera", type=Path, help="camera JSON (Camera.to_dict()) for --depth")
    ap.add_argument(
        "--orientation-seed",
        type=int,
        help="render the object in a random orientation from this seed (default: as in the file)",
    )
    ap.add_argument("--method", choices=METHODS, default="BFGS")
    ap.add_argument("--no-barrier", action="store_true")
    ap.add_argument("--alpha", type=float, default=PlanConfig.alpha, help="barrier height (default %(default)s m)")
    ap.add_argument(
        "--eps",
        type=float,
        default=PlanConfig.eps,
        help="barrier offset (default %(default)s m; alpha/eps is the penalty at contact)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True, help="result JSON")
    ap.add_argument("--picture", type=Path, help="PNG of the hand before and after, and the score")
    ap.add_argument(
        "--simulate", action="store_true", help="simulate the planned grasp (label after 1 and after 10 shakes)"
    )
    a = ap.parse_args(argv)
    try:
        obj = Object.load(a.object, scale=a.scale)
        model = load_model(a.model or default_model_path())
        hand = Hand.default()
        R = np.eye(3) if a.orientation_seed is None else random_rotations(1, seed=a.orientation_seed)[0]
        if a.depth is not None:
            if a.camera is None:
                raise ValueError("--depth needs --camera")
            camera = Camera.from_dict(json.loads(a.camera.read_text()))
            depth = np.load(a.depth)
        else:
            stored = getattr(model.config, "camera", None)
            camera = Camera.from_dict(stored) if stored else Camera()
            depth = render_depth(obj, R[None], camera=camera)[0]
        planner = Planner(
            model,
            hand,
            obj,
            depth,
            camera,
            rotation=R,
            config=PlanConfig(method=a.method, barrier=not a.no_barrier, alpha=a.alpha, eps=a.eps),
        )
        if a.start is not None:
            results = [planner.plan(_start_from_json(a.start, planner))]
        else:
            starts = sample_qualified(hand, obj, a.starts, seed=a.seed)
            results = planner.plan_many(encode(planner.C @ starts))
    except (ValueError, FileNotFoundError) as e:
        print(f"grasp6d plan: {e}", file=sys.stderr)
        return 2
    best = planner.best(results)
    out = best.to_dict()
    out["starts"] = len(results)
    out["total_seconds"] = sum(r.seconds for r in results)
    if a.simulate:
        sim = robust_after_shakes(hand, obj, best.pose_object[None], seed=a.seed)
        out["simulated"] = {
            "label": sim["label"][0],
            "robust_after_1_shake": bool(sim["robust_1"][0]),
            "robust_after_10_shakes": bool(sim["robust_all"][0]),
        }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1))
    print(
        f"planned from {len(results)} start(s): x1 {best.start_score:.2f} -> {best.score:.2f}, distance {1000 * best.distance:.1f} mm, {best.iterations} iterations, {1000 * best.seconds:.0f} ms"
    )
    if a.simulate:
        print(f"simulated: {out['simulated']['label']}")
    if a.picture:
        print(f"picture: {plan_figure(planner, best, a.picture)}")
    print(f"result: {a.out}")
    return 0
