"""The pose conventions with their derivatives, written down once (docs/architecture.md).

* A pose is a 4x4 float64 homogeneous transform; a grasp pose is the hand frame in the object frame.
* Twists: gradients with respect to a pose are taken with respect to a twist xi = (v, w) applied on
  the left in the object frame, T' = exp(xi^) T to first order, so a point p moves by v + w x p
  (`twist_matrix`).
* The CNN's pose input (paper IV.A) in the image's camera frame: "rpy" (x, y, z, roll, pitch, yaw)
  with the URDF / extrinsic-xyz Euler angles, R = Rz(yaw) @ Ry(pitch) @ Rx(roll), each wrapped into
  [0, 2 pi) as the paper fed them (pitch from a matrix lies in [-pi/2, pi/2] before wrapping);
  "quat" (x, y, z, qw, qx, qy, qz with qw >= 0); "6d" (x, y, z and the first two columns of R,
  Zhou et al. 2019). `features_of_rpy` gives any encoding of an rpy pose with its Jacobian (the
  core's, where the planner's chain rule to roll, pitch and yaw rates lives).
"""

from __future__ import annotations

import numpy as np

from . import _core

# scipy's Rotation is imported where the "quat" encoding needs it: scipy.spatial takes about a
# second to import, and the paper's "rpy" encoding never needs it.

TAU = 2 * np.pi
ENCODINGS = {"rpy": 6, "quat": 7, "6d": 9}


def rpy_to_matrix(rpy) -> np.ndarray:
    """(..., 3) roll, pitch, yaw -> (..., 3, 3) rotation matrices."""
    rpy = np.asarray(rpy, dtype=np.float64)
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    R = np.empty((*rpy.shape[:-1], 3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def matrix_to_rpy(R) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) roll, pitch, yaw wrapped into [0, 2 pi)."""
    R = np.asarray(R, dtype=np.float64)
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    # at gimbal lock (cos pitch = 0) roll and yaw are coupled: put it all in yaw
    lock = np.abs(R[..., 2, 0]) > 1 - 1e-12
    if np.any(lock):
        roll = np.where(lock, 0.0, roll)
        yaw = np.where(lock, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), yaw)
    return np.mod(np.stack([roll, pitch, yaw], axis=-1), TAU)


def encode(T, encoding: str = "rpy") -> np.ndarray:
    """(..., 4, 4) poses -> (..., d) CNN pose features (float64)."""
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown pose encoding {encoding!r}; known: {sorted(ENCODINGS)}")
    T = np.asarray(T, dtype=np.float64)
    t, R = T[..., :3, 3], T[..., :3, :3]
    if encoding == "rpy":
        return np.concatenate([t, matrix_to_rpy(R)], axis=-1)
    if encoding == "6d":
        return np.concatenate([t, R[..., :, 0], R[..., :, 1]], axis=-1)
    from scipy.spatial.transform import Rotation  # cost: see the module's imports

    flat = R.reshape(-1, 3, 3)
    q = Rotation.from_matrix(flat).as_quat()[:, [3, 0, 1, 2]]  # scipy: (x, y, z, w)
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return np.concatenate([t, q.reshape((*R.shape[:-2], 4))], axis=-1)


def decode(f, encoding: str = "rpy") -> np.ndarray:
    """(..., d) features -> (..., 4, 4) poses (inverse of `encode`)."""
    f = np.asarray(f, dtype=np.float64)
    if f.shape[-1] != ENCODINGS.get(encoding, -1):
        raise ValueError(f"{encoding!r} features have {ENCODINGS.get(encoding)} values, got shape {f.shape}")
    T = np.zeros((*f.shape[:-1], 4, 4))
    T[..., 3, 3] = 1.0
    T[..., :3, 3] = f[..., :3]
    if encoding == "rpy":
        T[..., :3, :3] = rpy_to_matrix(f[..., 3:6])
    elif encoding == "6d":
        a = f[..., 3:6] / np.linalg.norm(f[..., 3:6], axis=-1, keepdims=True)
        b = f[..., 6:9] - (a * f[..., 6:9]).sum(-1, keepdims=True) * a
        b /= np.linalg.norm(b, axis=-1, keepdims=True)
        T[..., :3, 0], T[..., :3, 1], T[..., :3, 2] = a, b, np.cross(a, b)
    else:
        from scipy.spatial.transform import Rotation  # cost: see the module's imports

        q = f[..., 3:7].reshape(-1, 4)[:, [1, 2, 3, 0]]
        T[..., :3, :3] = Rotation.from_quat(q).as_matrix().reshape((*f.shape[:-1], 3, 3))
    return T


def wrap(g) -> np.ndarray:
    """A copy of rpy features g (..., 6) with the angles wrapped into [0, 2 pi)."""
    g = np.array(g, dtype=np.float64)
    g[..., 3:] = np.mod(g[..., 3:], TAU)
    return g


def features_of_rpy(g, encoding: str) -> tuple[np.ndarray, np.ndarray]:
    """The CNN's pose features F (n, d) of rpy poses g (n, 6) in any `encoding`, and their Jacobian
    dF/dg (n, d, 6): what a planner that optimises g needs to feed any such network. Computed by
    the core, where the planner's objective uses it ("quat": q = qz(yaw) qy(pitch) qx(roll) with
    w >= 0, as `encode` gives it; "6d": the first two columns of R)."""
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown pose encoding {encoding!r}; known: {sorted(ENCODINGS)}")
    return _core.features_of_rpy(np.ascontiguousarray(g, dtype=np.float64).reshape(-1, 6), encoding)


def twist_matrix(xi) -> np.ndarray:
    """The 4x4 transform of a twist xi = (v, w) in the first-order convention of the gradients
    (p -> R p + v): rotation exp(w^) by Rodrigues' formula, translation v. (Not the SE(3)
    exponential, whose translation is V(w) v; the two agree to first order.)"""
    xi = np.asarray(xi, dtype=np.float64)
    v, w = xi[:3], xi[3:]
    th = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        R = np.eye(3) + K
    else:
        R = np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * K @ K
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = v
    return T
