"""Input checks shared by the public functions: clear errors before anything reaches Rust."""

from __future__ import annotations

import warnings

import numpy as np

from .. import _core


def as_poses(poses, name: str = "poses") -> np.ndarray:
    """Returns `poses` as a C-contiguous float64 (n, 4, 4) array (a single (4, 4) becomes n = 1).

    Raises ValueError naming the problem (shape, non-finite entries). No copy when the input is
    already contiguous float64."""
    a = np.asarray(poses)
    if a.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be numeric, got dtype {a.dtype}")
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape == (4, 4):
        a = a[None]
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        raise ValueError(f"{name} must have shape (n, 4, 4) or (4, 4), got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a).reshape(len(a), -1).all(axis=1))[0])
        raise ValueError(f"{name}[{bad}] has non-finite entries")
    return a


def as_rigid_poses(poses, name: str = "poses") -> np.ndarray:
    """`as_poses`, and each a rigid transform (a rotation block within the core's tolerance, bottom
    row [0, 0, 0, 1]), checked by the core's own test."""
    a = as_poses(poses, name)
    _core.check_poses(a, name)
    return a


def as_g(g, name: str = "g") -> np.ndarray:
    """One planner pose g = (x, y, z, roll, pitch, yaw) as float64 (6,)."""
    a = np.asarray(g)
    if a.dtype.kind not in "fiu" or a.shape != (6,) or not np.all(np.isfinite(a)):
        raise ValueError(
            f"{name} must be 6 finite numbers (x, y, z, roll, pitch, yaw), got dtype {a.dtype}, shape {a.shape}"
        )
    return a.astype(np.float64)


def as_g_batch(G, name: str = "G") -> np.ndarray:
    """Planner poses as a C-contiguous float64 (n, 6) array (one (6,) becomes n = 1)."""
    a = np.asarray(G)
    if a.ndim == 1:
        a = as_g(a, name)[None]
    if a.dtype.kind not in "fiu" or a.ndim != 2 or a.shape[1] != 6 or not np.all(np.isfinite(a)):
        raise ValueError(
            f"{name} must be finite (n, 6) poses (x, y, z, roll, pitch, yaw), got dtype {a.dtype}, shape {a.shape}"
        )
    return np.ascontiguousarray(a, dtype=np.float64)


def is_number(value) -> bool:
    """A real number: a Python or numpy int or float, not a bool."""
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.integer, np.floating))


def as_count(value, name: str) -> int:
    """A non-negative integer (a number of grasps, images or shakes; an index)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 0 <= value < 2**63:
        raise ValueError(f"{name} must be a non-negative integer below 2**63, got {value!r}")
    return int(value)


def as_seed(seed) -> int:
    """A seed as a non-negative 64-bit integer."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise ValueError(f"seed must be in [0, 2**64), got {seed}")
    return seed


def as_threads(threads) -> int | None:
    """None (all cores) or a positive thread count."""
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be None or a positive integer, got {threads!r}")
    return int(threads)


def renamed(value, former, name: str, former_name: str):
    """`value`, or the argument given under its former name (with a DeprecationWarning)."""
    if former is None:
        return value
    if value is not None:
        raise ValueError(f"give {name} or its former name {former_name}, not both")
    warnings.warn(f"{former_name}= is now called {name}=", DeprecationWarning, stacklevel=3)
    return former
