"""Grasp labels by physics (paper III.A): a free-floating underactuated hand (by default the
RobotiQ 3-finger of the paper) closes on a free-floating object in zero gravity (rapier, in the
Rust core), then shakes it 10 times. Each grasp ends *robust* (held through every shake), *loose* (the object's centre of mass
left the hand during a shake), *failed* (knocked away or not caught by the closing) or *invalid*
(the simulation blew up, or the open hand already intersects the object), with its reason.

    res = grasp6d.simulate(hand, obj, poses, shakes=10, seed=0)
    res.labels             # (n,) int8: 0 failed, 1 robust, 2 loose, 3 invalid (LABEL_NAMES)
    res.shakes_survived    # (n,)
    res.invalid_reason     # list of str ("" for valid grasps)

The protocol, the hand's underactuation (one command per finger, phalanges blocked by real
contacts, after-contact curling, grip-force limit) and every parameter with its default are
documented in `rust/core/src/sim/` (`params.rs`, `protocol.rs`, `world.rs`, `fingers.rs`);
`default_params()` lists them. Results depend only on the inputs and the seed (grasp i's shakes
come from (seed, i)), never on the thread count.
"""

from __future__ import annotations

import hashlib
import itertools
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from . import _core
from ._internal.checks import as_count, as_poses, as_seed, as_threads
from .geometry.hand import Hand, core_hand
from .labels import FAILED, FINGER_STOP_NAMES, INVALID, INVALID_NAMES, LABEL_NAMES, LOOSE, ROBUST
from .objects.mesh import core_object

__all__ = [
    "BOOL_PARAMS",
    "FAILED",
    "FINGER_STOP_NAMES",
    "INVALID",
    "INVALID_NAMES",
    "LABEL_NAMES",
    "LOOSE",
    "ROBUST",
    "Repeats",
    "Replay",
    "SimulationResult",
    "check_overrides",
    "decomposition_defaults",
    "default_params",
    "perturbed",
    "repeated_labels",
    "replay",
    "robust_after_shakes",
    "simulate",
]


def default_params(hand=None) -> dict:
    """Every simulation parameter with its default for `hand` (SI units; see
    rust/core/src/sim/params.rs): grip force, friction, speed and posture from its actuation file,
    and the step and solver iterations its `simulation` states, if any (docs/hands.md)."""
    return dict(_core.sim_default_params(core_hand(hand if hand is not None else Hand.default())))


def decomposition_defaults() -> dict:
    """The convex decomposition's parameters and defaults (VHACD resolution, concavity, ...)."""
    return dict(_core.sim_decomposition_defaults())


@dataclass
class SimulationResult:
    """Per-grasp outcomes of `simulate` (arrays of length n). Frames: the hand frame unless said."""

    labels: np.ndarray  #: (n,) int8, index into label_names
    shakes_survived: np.ndarray  #: (n,) shakes completed with the object held
    invalid_reason: list  #: n str, "" for valid grasps
    invalid_code: np.ndarray  #: (n,) int8, index into INVALID_NAMES (0 valid)
    displacement: np.ndarray  #: (n, 3) object COM motion relative to the hand during closing (m)
    rotation: np.ndarray  #: (n,) object rotation relative to the hand during closing (rad)
    object_start: np.ndarray  #: (n, 4, 4) object pose at the start
    object_after_closing: np.ndarray  #: (n, 4, 4) object pose at the end of closing
    object_final: np.ndarray  #: (n, 4, 4) object pose when the simulation ended
    speed_after_closing: (
        np.ndarray
    )  #: (n, 2) object mean speed (m/s), spin (rad/s) over the last settle_time of closing
    touching: np.ndarray  #: (n, L) bool: link l touches the object at the end of closing
    #: (n, F, J) actual joint positions (rad, or m for a prismatic joint) after closing,
    #: [finger][joint from the palm outward], NaN-padded past a finger's last joint
    finger_angles: np.ndarray
    finger_targets: np.ndarray  #: (n, F, J) commanded joint positions after closing
    finger_command: np.ndarray  #: (n, F) command g of each finger after closing
    blocked_at: np.ndarray  #: (n, F, J) command at which each phalanx was blocked (NaN: never)
    finger_stop: np.ndarray  #: (n, F) int8, index into FINGER_STOP_NAMES
    sim_time: np.ndarray  #: (n,) simulated seconds
    closing_time: np.ndarray  #: (n,) simulated seconds of the closing phase
    steps: np.ndarray  #: (n,) physics steps
    shake_slip: np.ndarray  #: (n,) largest COM motion relative to the hand while shaking (m)
    left_region: np.ndarray  #: (n,) bool: loose by leaving the hand region (else by slipping)
    max_penetration: np.ndarray  #: (n,) deepest hand-object penetration seen (m)
    penetration_after_closing: np.ndarray  #: (n,) deepest hand-object penetration at the end of closing (m)
    max_speed: np.ndarray  #: (n,) fastest body speed seen (m/s)
    refinements: np.ndarray  #: (n,) times the substeps were doubled to resolve the grasp
    cpu_seconds: np.ndarray  #: (n, 3) CPU time of set-up, closing, shaking (not deterministic)
    link_names: list = field(default_factory=list)  #: names of the L links of `touching`
    label_names: tuple = LABEL_NAMES
    params: dict = field(default_factory=dict)  #: the parameters used

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def names(self) -> list[str]:
        """The label of each grasp, as a name."""
        return [self.label_names[i] for i in self.labels]

    def counts(self) -> dict[str, int]:
        """Number of grasps per label name."""
        return {n: int((self.labels == i).sum()) for i, n in enumerate(self.label_names)}

    def arrays(self) -> dict[str, np.ndarray]:
        """Every per-grasp numeric array by name ("label" for the labels): what datasets store."""
        out = {"label": self.labels}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name != "labels" and isinstance(v, np.ndarray):
                out[f.name] = v
        return out


def _cache_parts(shape: _core.ObjectShape, decomposition: dict | None, cache_dir) -> None:
    """Loads the object's convex parts from `cache_dir` (or computes and saves them)."""
    key = hashlib.sha256()
    key.update(np.ascontiguousarray(shape.vertices).tobytes())
    key.update(np.ascontiguousarray(shape.faces).tobytes())
    key.update(repr(sorted((decomposition or decomposition_defaults()).items())).encode())
    path = Path(cache_dir) / f"convex-{key.hexdigest()[:32]}.npz"
    if path.is_file():
        if _core.sim_is_cached(shape, decomposition):
            return
        with np.load(path) as z:
            verts, offsets = z["vertices"], z["offsets"]
        parts = [np.ascontiguousarray(verts[a:b]) for a, b in itertools.pairwise(offsets)]
        _core.sim_set_convex_parts(shape, parts, decomposition)
        return
    parts = _core.sim_convex_parts(shape, decomposition)  # from memory, or computed now
    path.parent.mkdir(parents=True, exist_ok=True)
    offsets = np.cumsum([0] + [len(p) for p in parts])
    tmp = path.with_name(path.name + ".partial.npz")
    np.savez(tmp, vertices=np.concatenate(parts), offsets=offsets)
    tmp.replace(path)


#: The simulation parameters that are switches (True/False); every other one is a number.
BOOL_PARAMS = ("simplified_friction",)


#: Former names of simulation parameters, accepted with a DeprecationWarning.
RENAMED_PARAMS = {"scissor": "posture"}


def current_names(params: dict) -> dict:
    """`params` with each former name (`RENAMED_PARAMS`) replaced by its name now, with a warning."""
    out = {}
    for k, v in params.items():
        new = RENAMED_PARAMS.get(k, k)
        if new != k:
            warnings.warn(f"simulation parameter {k} is now called {new}", DeprecationWarning, stacklevel=3)
            if new in params:
                raise ValueError(f"give {new} or its former name {k}, not both")
        out[new] = v
    return out


def _check_params(params: dict) -> dict:
    out = {}
    for k, v in current_names(params).items():
        is_bool = isinstance(v, (bool, np.bool_))
        if k in BOOL_PARAMS and not is_bool:
            raise ValueError(f"simulation parameter {k} must be True or False, got {v!r}")
        if k not in BOOL_PARAMS and is_bool:
            raise ValueError(f"simulation parameter {k} must be a number, got {v!r}")
        out[k] = v.item() if isinstance(v, np.generic) else v
    return out


def check_overrides(params: dict, hand=None) -> None:
    """Raises ValueError naming the first unknown or out-of-range simulation parameter in
    `params` (the checks `simulate` makes), without simulating anything."""
    if "shakes" in params or "record_every" in params:
        raise ValueError("shakes (and record_every) are arguments of their own, not simulation overrides")
    _core.sim_check_params(core_hand(hand if hand is not None else Hand.default()), _check_params(params))


def simulate(
    hand,
    obj,
    poses,
    shakes: int = 10,
    seed: int = 0,
    *,
    threads: int | None = None,
    decomposition: dict | None = None,
    cache_dir=None,
    **params,
) -> SimulationResult:
    """Labels grasps of one object by simulation.

    `hand`: a `grasp6d.Hand` (or `_core.Hand`); `obj`: a `grasp6d.Object` (or `_core.ObjectShape`);
    `poses`: (n, 4, 4) hand poses in the object frame (a (4, 4) is one grasp). `shakes`: number of
    shakes; `seed`: the shakes' randomness (grasp i uses (seed, i)). Keyword `params` override the
    simulation's defaults for the hand (`default_params(hand)`: dt, grip_force, friction,
    object_density, shake_amplitude, ...), the hand's own among them. `decomposition`: VHACD parameters of the object's convex parts
    (`decomposition_defaults()`), computed once per object and kept in memory; with `cache_dir`
    they are also saved there and read back by later runs. `threads`: None for every core.
    """
    if "record_every" in params:
        raise ValueError("record_every is an argument of replay (which records), not of simulate")
    the_hand, shape = core_hand(hand), core_object(obj)
    poses = as_poses(poses)
    params = _check_params(dict(params, shakes=as_count(shakes, "shakes")))
    if cache_dir is not None:
        _cache_parts(shape, decomposition, cache_dir)
    d = _core.simulate(
        the_hand, shape, poses, as_seed(seed), params=params, decomposition=decomposition, threads=as_threads(threads)
    )
    return _result(d, the_hand, params)


def _result(d: dict, the_hand: _core.Hand, params: dict) -> SimulationResult:
    kw = {f.name: d[f.name] for f in fields(SimulationResult) if f.name in d}
    return SimulationResult(labels=d["label"], link_names=list(the_hand.link_names), params=params, **kw)


@dataclass
class Replay:
    """One grasp's time series, in the object's initial frame (the frame of the grasp pose)."""

    times: np.ndarray  #: (T,) s
    phase: np.ndarray  #: (T,) 0 closing, i during shake i
    links: np.ndarray  #: (T, L, 4, 4) pose of every link
    object: np.ndarray  #: (T, 4, 4) pose of the object
    outcome: SimulationResult  #: the grasp's outcome (n = 1), identical to its batch result
    link_names: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.times)


def replay(
    hand,
    obj,
    pose,
    shakes: int = 10,
    seed: int = 0,
    index: int = 0,
    *,
    record_every: int = 4,
    decomposition: dict | None = None,
    **params,
) -> Replay:
    """Simulates one grasp as grasp `index` of a `simulate` batch with the same seed (hence the
    same outcome) and records every link pose and the object pose every `record_every` steps.
    Turn it into a picture with `grasp6d.viz.animation.save_gif` or `save_strip`."""
    the_hand, shape = core_hand(hand), core_object(obj)
    pose = as_poses(pose, "pose")
    if len(pose) != 1:
        raise ValueError(f"replay takes one pose, got {len(pose)}")
    index = as_count(index, "index")
    params = _check_params(dict(params, shakes=int(shakes), record_every=int(record_every)))
    d = _core.sim_replay(the_hand, shape, pose, as_seed(seed), index, params=params, decomposition=decomposition)
    return Replay(
        times=d["times"],
        phase=d["phase"],
        links=d["links"],
        object=d["object"],
        outcome=_result(d["outcome"], the_hand, params),
        link_names=list(the_hand.link_names),
    )


def perturbed(poses: np.ndarray, rng: np.random.Generator, translation: float, rotation_deg: float) -> np.ndarray:
    """`poses` each moved uniformly within a ball of `translation` (m) and turned about a random
    axis by up to `rotation_deg`, about the palm origin."""
    from scipy.spatial.transform import Rotation  # cost: about a second to import, so only where needed

    n = len(poses)
    d = rng.normal(size=(n, 3))
    d *= (translation * rng.uniform(size=n) ** (1 / 3) / np.linalg.norm(d, axis=1))[:, None]
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    turn = Rotation.from_rotvec(axes * np.radians(rotation_deg) * rng.uniform(size=n)[:, None]).as_matrix()
    out = poses.copy()
    out[:, :3, :3] = poses[:, :3, :3] @ turn
    out[:, :3, 3] += d
    return out


@dataclass(frozen=True)
class Repeats:
    """Grasps simulated again to see how chaotic their labels are: `count` times each, every time
    moved within `translation` (m) and turned within `rotation_deg` (`perturbed`) and shaken
    `shakes` times with shakes of its own. Used by the label ceiling, Table I against majority
    labels and soft labels."""

    count: int = 8
    translation: float = 5e-4
    rotation_deg: float = 0.5
    shakes: int = 10

    def validate(self) -> Repeats:
        """Refuses a count or shakes below 1 and negative moves; returns the repeats."""
        if self.count < 1 or self.shakes < 1 or not (self.translation >= 0 and self.rotation_deg >= 0):
            raise ValueError(f"repeats need count >= 1, shakes >= 1 and non-negative moves, got {self}")
        return self

    def record(self) -> dict:
        """The settings as results record them."""
        return {
            "repeats": int(self.count),
            "translation_m": float(self.translation),
            "rotation_deg": float(self.rotation_deg),
            "shakes": int(self.shakes),
        }


def repeated_labels(hand, obj, poses, rng: np.random.Generator, shake_seeds, repeats: Repeats) -> np.ndarray:
    """The labels (n, repeats.count) of `poses`, simulated once per seed of `shake_seeds` (one per
    repeat), each time moved by `perturbed` (drawing from `rng`)."""
    if len(shake_seeds) != repeats.count:
        raise ValueError(f"{repeats.count} repeats need as many shake seeds, got {len(shake_seeds)}")
    runs = [
        simulate(
            hand, obj, perturbed(poses, rng, repeats.translation, repeats.rotation_deg), shakes=repeats.shakes, seed=s
        ).labels
        for s in shake_seeds
    ]
    return np.stack(runs, axis=1)


def robust_after_shakes(hand, obj, poses_object, seed: int = 0, shakes: int = 10, threads=None) -> dict:
    """Simulates grasps (hand poses in the object frame): labels, and whether each holds after
    1 shake and after all `shakes` (the paper's "robust under one shake" and "under ten")."""
    res = simulate(
        hand,
        obj,
        np.asarray(poses_object, dtype=np.float64).reshape(-1, 4, 4),
        shakes=shakes,
        seed=seed,
        threads=threads,
    )
    labels = np.asarray(res.labels)
    survived = np.asarray(res.shakes_survived)
    held = (labels == ROBUST) | (labels == LOOSE)
    return {
        "label": [res.label_names[i] for i in labels],
        "robust_1": (held & (survived >= 1)) | (labels == ROBUST),
        "robust_all": labels == ROBUST,
        "shakes_survived": survived,
    }
