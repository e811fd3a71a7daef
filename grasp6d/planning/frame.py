"""Planning from a depth frame alone, the job a robot has: no mesh of the object, only what its
camera sees. The frame is segmented (support plane and object, `grasp6d.observation.segment`),
the object's observed solid built and seen from the model's own top-down camera
(`grasp6d.observation.observed`); the planner's barrier keeps the hand out of that solid and
above the plane, and verified planning simulates the best plans on an estimate of the object from
the frame: the solid itself, or its symmetric completion (`grasp6d.observation.completion`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from .. import _core
from ..geometry.depth import Camera
from ..geometry.hand import core_hand
from ..geometry.sampling import sample_qualified
from ..labels import ROBUST
from ..objects.mesh import Object
from ..observation.completion import DEFAULT_ESTIMATE, check_estimate, estimate_object
from ..observation.frame import Frame, FrameError, Intrinsics
from ..observation.observed import Observation, observe
from ..observation.segment import segment
from ..poses import encode, features_of_rpy
from ..simulation import default_params
from .config import PlanConfig, PlanResult
from .planner import Planner
from .verify import VERIFY_K, VERIFY_SHAKES, VerifiedPlan, verify

#: Qualified grasps sampled on the observed solid per start kept, and at most in all: the sampler
#: draws approach directions over the whole sphere, and most of those from the side and below
#: reach under the table and are dropped.
CANDIDATES_PER_START = 32
MAX_CANDIDATES = 8192
#: The object the planner's barrier keeps the hand out of by default (one of
#: `completion.ESTIMATES`): the observed solid, which always holds the true object.
DEFAULT_BARRIER = "solid"


@dataclass
class FramePlan:
    """A grasp planned from one frame. Poses are the hand frame (4, 4)."""

    pose_camera: np.ndarray  #: in the frame's camera frame
    pose_world: np.ndarray | None  #: in the world, when the frame came with its camera pose
    probability: float  #: the model's P(robust) at the plan
    command: dict  #: the hand's command at the plan: close to `close`, fingers spread to `posture`
    result: PlanResult  #: the optimisation (its poses in the observation's frames)
    verified: VerifiedPlan | None  #: verified planning's simulations on the estimate
    frame: Frame  #: the frame it was planned from
    observation: Observation
    planner: Planner
    seconds: dict  #: segmentation, solid (and the estimate), planning and verification
    estimate: str = DEFAULT_ESTIMATE  #: the object estimate verification simulated on
    barrier: str = DEFAULT_BARRIER  #: the object estimate the planner's barrier kept the hand out of

    def to_dict(self) -> dict:
        """The plan as a JSON-ready dict (what `grasp6d plan --frame --out` writes)."""
        out = {
            "pose_camera": self.pose_camera.tolist(),
            "pose_world": None if self.pose_world is None else self.pose_world.tolist(),
            "probability": self.probability,
            "command": self.command,
            "seconds": self.seconds,
            "plan": self.result.to_dict(),
            "plane_camera": self.observation.segmentation.plane.to_dict(),
            "object_pixels": int(self.observation.segmentation.mask.sum()),
            "estimate": self.estimate,
            "barrier": self.barrier,
        }
        if self.verified is not None:
            out["verified"] = self.verified.to_dict()
        return out


def probability(planner: Planner, g: np.ndarray) -> float:
    """The model's P(robust) at plan g."""
    F, _ = features_of_rpy(np.asarray(g, dtype=np.float64)[None], planner.encoding)
    with torch.no_grad():
        out = planner.model.head(planner.features, torch.tensor(F, dtype=planner.features.dtype))
    return float(torch.softmax(out, dim=1)[0, ROBUST])


def clear_starts(planner: Planner, n: int, seed: int) -> np.ndarray:
    """`n` qualified grasps (object frame) on the observed solid whose open hand is above the
    plane (fewer if the sampler finds fewer)."""
    hand, plane = planner.hand, planner.plane
    count = CANDIDATES_PER_START * n
    while True:
        cand = sample_qualified(hand, planner.obj, count, seed=seed)
        if plane is not None and len(cand):
            h = _core.plane_distance(core_hand(hand), cand, tuple(plane[:3]), float(plane[3]))["distance"]
            cand = cand[h > 0]
        if len(cand) >= n or count >= MAX_CANDIDATES:
            break
        count *= 4
    if not len(cand):
        raise FrameError(
            "no grasp of the observed object keeps the hand above the table: the object may be too flat "
            "or too small for the hand, or the support plane is wrong (pass the object's mask)"
        )
    return cand[:n]


def observed_planner(
    model, observation: Observation, config: PlanConfig | None = None, barrier: Object | None = None
) -> Planner:
    """The planner of an observation: the model's view of the solid, the solid and the plane as
    the barrier; with `barrier` (an estimate of the object from the frame, `estimate_object`'s),
    that estimate and the plane, everything else unchanged (the image, the frames of its poses and
    plane: the solid's)."""
    assert model.config.camera is not None  # set by ModelConfig.__post_init__
    camera = Camera.from_dict(model.config.camera)
    hand = model.config.the_hand()
    image = observation.model_view(camera)
    return Planner(model, hand, observation.obj, image, camera, config=config, plane=observation.plane, barrier=barrier)


def plan_observation(
    planner: Planner,
    starts: int = 16,
    verify_k: int = VERIFY_K,
    verify_shakes: int = VERIFY_SHAKES,
    seed: int = 0,
    estimate: Object | None = None,
) -> tuple[PlanResult, VerifiedPlan | None, float]:
    """Plans from `starts` qualified grasps clear of the plane; with `verify_k`, verified planning
    on `estimate` (default: the observed solid). Returns the plan, the verification, and the
    seconds of planning."""
    t0 = time.perf_counter()
    S = clear_starts(planner, starts, seed)
    results = planner.plan_many(encode(planner.object_in_camera @ S))
    seconds = time.perf_counter() - t0
    if not verify_k:
        return planner.best(results), None, seconds
    checked = verify(planner, results, k=verify_k, shakes=verify_shakes, seed=seed, estimate=estimate)
    return checked.result, checked, seconds


def plan_from_frame(
    depth,
    intrinsics: Intrinsics | dict,
    model,
    mask=None,
    camera_pose=None,
    starts: int = 16,
    verify_k: int = VERIFY_K,
    seed: int = 0,
    config: PlanConfig | None = None,
    estimate: str = DEFAULT_ESTIMATE,
    barrier: str = DEFAULT_BARRIER,
) -> FramePlan:
    """Plans a grasp of the object nearest the image centre (or of `mask`) in one depth frame:
    `depth` (H, W) metres with 0 or NaN where missing, `intrinsics` of the frame, `model` a
    loaded model (`grasp6d.model.files.load_model`), `camera_pose` (4, 4) the camera in the
    world if known, `estimate` the object verification simulates on and `barrier` the one the
    planner's barrier keeps the hand out of (both `completion.ESTIMATES`).
    Raises `FrameError` with what to do when the frame cannot be used."""
    check_estimate(estimate)
    check_estimate(barrier)
    if isinstance(intrinsics, dict):
        intrinsics = Intrinsics.from_dict(intrinsics)
    t = [time.perf_counter()]
    frame = Frame.from_arrays(depth, intrinsics, mask=mask, camera_pose=camera_pose)
    seg = segment(frame, seed=seed)
    t.append(time.perf_counter())
    obs = observe(frame, seg)
    est = estimate_object(frame, obs, estimate) if verify_k else obs.obj
    fence = est if verify_k and barrier == estimate else estimate_object(frame, obs, barrier)
    planner = observed_planner(model, obs, config, barrier=fence)
    t.append(time.perf_counter())
    result, checked, plan_seconds = plan_observation(planner, starts, verify_k, seed=seed, estimate=est)
    t.append(time.perf_counter())
    pose_camera = obs.object_in_camera @ result.pose_object
    hand = planner.hand
    return FramePlan(
        pose_camera=pose_camera,
        pose_world=None if frame.camera_pose is None else frame.camera_pose @ pose_camera,
        probability=probability(planner, result.g),
        command={"close": hand.command_max, "posture": default_params(hand)["posture"]},
        result=result,
        verified=checked,
        frame=frame,
        observation=obs,
        planner=planner,
        seconds={
            "segmentation": t[1] - t[0],
            "solid": t[2] - t[1],
            "planning": plan_seconds,
            "verification": t[3] - t[2] - plan_seconds,
            "total": t[3] - t[0],
        },
        estimate=estimate,
        barrier=barrier,
    )
