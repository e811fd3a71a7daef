"""The paper's mix-in CNN (IV.A, Fig. 6): P(robust | depth image, hand pose).

For a 128x128 image and the (x, y, z, roll, pitch, yaw) pose, exactly the paper's network:

    depth (1, 128, 128) -> [conv 50@5x5, 50@5x5, 50@4x4, 50@2x2, each ReLU + 2x2 max-pool]
                        -> (50, 6, 6) = 1800 features
    [1800 features, 6 pose values] -> FC 1000 -> ReLU -> FC 100 -> ReLU -> FC 2 (logits)

Convolutions are "valid", pools floor (PyTorch's defaults). The paper does not name its
activations: ReLU is the default, "elu" and "softplus" give smoother score surfaces. The
convolutional stage (`features`) and the pose stage (`head`) are separate callables, so a planner
computes an image's features once and evaluates only the pose stage per pose.

Inputs are normalised inside the model, so callers pass metres and radians; the constants come
from the dataset's camera (`ModelConfig.from_camera`) and are stored in the config. Depth:
``(d - distance) / (far - distance)`` (the centre of mass's plane reads 0, the background 1).
Pose: ``(v - offset) / scale``, position offset (0, 0, distance) and scale `Camera.half_width`
(a hand over the image reads about [-1, 1]); roll, pitch, yaw offset and scale pi; quaternion
and 6-D values as they are.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import cast

import torch
from torch import nn

from ..geometry.depth import Camera
from ..geometry.hand import Hand, core_hand
from ..labels import FAILED_CLASS, ROBUST_CLASS
from ..poses import ENCODINGS

ACTIVATIONS = {"relu": nn.ReLU, "elu": nn.ELU, "softplus": nn.Softplus}
_DEFAULT_CAMERA = Camera()


def conv_output_size(height: int, width: int, kernels=(5, 5, 4, 2)) -> tuple[int, int]:
    """Spatial size after each valid conv (kernel k) + 2x2 floor max-pool; raises if it vanishes."""
    h, w = int(height), int(width)
    for k in kernels:
        h, w = (h - k + 1) // 2, (w - k + 1) // 2
        if h < 1 or w < 1:
            raise ValueError(
                f"a {height}x{width} image is too small for conv kernels {tuple(kernels)} with 2x2 pooling"
            )
    return h, w


def _pose_normalisation(encoding: str, distance: float, half_width: float) -> tuple[list[float], list[float]]:
    d = ENCODINGS[encoding]
    offset, scale = [0.0, 0.0, float(distance)], [float(half_width)] * 3
    if encoding == "rpy":
        offset += [math.pi] * 3
        scale += [math.pi] * 3
    else:  # quaternion / 6-D rotation entries are already within [-1, 1]
        offset += [0.0] * (d - 3)
        scale += [1.0] * (d - 3)
    return offset, scale


@dataclass
class ModelConfig:
    """Architecture, input normalisation and provenance of a `MixinCNN` (JSON-able).

    `provenance` records where the weights came from (the data manifest's ``config_hash``, the
    digest of the objects it held (`DatasetFolder.objects_digest`), the split seed and balancing
    threshold, the dataset's and the run's folder names, never their paths); it does not change
    the network."""

    image_height: int = _DEFAULT_CAMERA.height  #: the default camera's (the core's camera_defaults())
    image_width: int = _DEFAULT_CAMERA.width
    encoding: str = "rpy"
    conv_channels: list[int] = field(default_factory=lambda: [50, 50, 50, 50])
    conv_kernels: list[int] = field(default_factory=lambda: [5, 5, 4, 2])
    fc_hidden: list[int] = field(default_factory=lambda: [1000, 100])
    activation: str = "relu"
    dropout: float = 0.0  #: dropout before each hidden FC layer (the paper: none)
    depth_offset: float | None = None  #: None: from `camera` (see the module docstring)
    depth_scale: float | None = None
    pose_offset: list[float] | None = None
    pose_scale: list[float] | None = None
    camera: dict | None = None  #: the grasp6d.Camera the constants come from (None: default)
    provenance: dict = field(default_factory=dict)
    #: the hand whose grasps the model scores (`Hand.record()`); None: the paper's RobotiQ
    hand: dict | None = None

    def the_hand(self) -> Hand:
        """The hand the model was trained for (`Hand.from_record` of `hand`)."""
        return Hand.from_record(self.hand)

    def check_hand(self, hand, what: str) -> None:
        """Refuses `what` (data, planning) made for another hand than the model's."""
        want, got = self.the_hand(), hand if isinstance(hand, Hand) else Hand(core_hand(hand))
        if not want.same_as(got):
            raise ValueError(f"the model scores grasps of the hand {want.name!r}; {what} is for the hand {got.name!r}")

    def check_camera(self, camera, what: str) -> None:
        """Refuses `what` (an image to plan on) from another camera than the model's: the network
        learned depths and poses as that camera sees them."""
        want = Camera.from_dict(dict(self.camera or {}))
        got = camera if isinstance(camera, Camera) else Camera.from_dict(dict(camera))
        if got != want:
            w, g = want.to_dict(), got.to_dict()
            diff = ", ".join(f"{k} {g[k]} (the model's: {w[k]})" for k in w if w[k] != g[k])
            raise ValueError(f"{what} comes from another camera than the model's: {diff}")

    def __post_init__(self):
        if self.camera is None:
            self.camera = Camera(width=self.image_width, height=self.image_height).to_dict()
        cam = Camera.from_dict(dict(self.camera))
        if self.encoding in ENCODINGS:
            offset, scale = _pose_normalisation(self.encoding, cam.distance, cam.half_width)
            self.pose_offset = list(offset if self.pose_offset is None else self.pose_offset)
            self.pose_scale = list(scale if self.pose_scale is None else self.pose_scale)
        if self.depth_offset is None:
            self.depth_offset = cam.distance
        if self.depth_scale is None:
            self.depth_scale = cam.far - cam.distance
        self.conv_channels, self.conv_kernels, self.fc_hidden = (
            list(self.conv_channels),
            list(self.conv_kernels),
            list(self.fc_hidden),
        )
        self.validate()

    @classmethod
    def from_camera(cls, camera, encoding: str = "rpy", **changes) -> ModelConfig:
        """The paper's network for images of `camera` (a Camera or its dict), normalisation
        constants derived from it (see the module docstring)."""
        cam = camera if isinstance(camera, Camera) else Camera.from_dict(dict(camera))
        if cam.far <= cam.distance:
            raise ValueError(f"camera far ({cam.far}) must lie beyond the centre of mass (distance {cam.distance})")
        return cls(image_height=cam.height, image_width=cam.width, encoding=encoding, camera=cam.to_dict(), **changes)

    @property
    def pose_dim(self) -> int:
        return ENCODINGS[self.encoding]

    @property
    def feature_dim(self) -> int:
        """Length of the convolutional feature vector (1800 for the paper's 128x128)."""
        h, w = conv_output_size(self.image_height, self.image_width, self.conv_kernels)
        return self.conv_channels[-1] * h * w

    def validate(self) -> None:
        """Refuses an unknown encoding or activation, mismatched layers, missing or non-positive
        normalisation, an image size other than the camera's, or an image too small for the
        convolutions."""
        if self.encoding not in ENCODINGS:
            raise ValueError(f"unknown pose encoding {self.encoding!r}; known: {sorted(ENCODINGS)}")
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {self.activation!r}; known: {sorted(ACTIVATIONS)}")
        if len(self.conv_channels) != len(self.conv_kernels) or not self.conv_channels:
            raise ValueError("conv_channels and conv_kernels must be non-empty lists of the same length")
        if self.pose_offset is None or self.pose_scale is None or self.depth_offset is None or self.depth_scale is None:
            raise ValueError("normalisation constants missing: pose_offset, pose_scale, depth_offset, depth_scale")
        if len(self.pose_offset) != self.pose_dim or len(self.pose_scale) != self.pose_dim:
            raise ValueError(f"pose normalisation needs {self.pose_dim} values for {self.encoding!r}")
        cam = self.camera or {}
        if (cam.get("height"), cam.get("width")) != (self.image_height, self.image_width):
            raise ValueError(
                f"image size {self.image_height}x{self.image_width} differs from the camera's {cam.get('height')}x{cam.get('width')}"
            )
        if not all(s > 0 for s in self.pose_scale) or self.depth_scale <= 0:
            raise ValueError("normalisation scales must be positive")
        if not 0 <= self.dropout < 1:
            raise ValueError(f"dropout must lie in [0, 1), got {self.dropout}")
        _ = self.feature_dim  # raises if the image is too small

    def to_dict(self) -> dict:
        """Every field as a JSON-ready dict (what a model file stores)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ModelConfig:
        """The validated configuration of a `to_dict` dict; unknown keys are refused."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"model config: unknown keys {sorted(unknown)}")
        cfg = cls(**d)
        cfg.validate()
        return cfg


class MixinCNN(nn.Module):
    """The mix-in CNN. ``forward(depth, pose)`` -> logits (B, 2) = ``head(features(depth), pose)``.

    depth: (B, 1, H, W) or (B, H, W) float metres; pose: (B, d) in the config's encoding (metres,
    radians). Normalisation happens inside."""

    pose_offset: torch.Tensor  # buffers (registered in __init__)
    pose_scale: torch.Tensor

    def __init__(self, config: ModelConfig | None = None):
        super().__init__()
        self.config = config or ModelConfig()
        self.config.validate()
        c = self.config
        act = ACTIVATIONS[c.activation]
        layers: list[nn.Module] = []
        cin = 1
        for cout, k in zip(c.conv_channels, c.conv_kernels, strict=True):
            layers += [nn.Conv2d(cin, cout, k), act(), nn.MaxPool2d(2)]
            cin = cout
        self.conv = nn.Sequential(*layers)
        fc: list[nn.Module] = []
        nin = c.feature_dim + c.pose_dim
        for nout in c.fc_hidden:
            fc += [nn.Linear(nin, nout), act()]
            if c.dropout:
                fc.append(nn.Dropout(c.dropout))
            nin = nout
        fc.append(nn.Linear(nin, 2))
        self.fc = nn.Sequential(*fc)
        self.register_buffer("pose_offset", torch.tensor(c.pose_offset, dtype=torch.float32), persistent=False)
        self.register_buffer("pose_scale", torch.tensor(c.pose_scale, dtype=torch.float32), persistent=False)
        self.channels_last = False

    @property
    def feature_dim(self) -> int:
        return self.config.feature_dim

    @property
    def fc_input_dim(self) -> int:
        """Input size of the FC stage (1806 for the paper's network)."""
        return cast(nn.Linear, self.fc[0]).in_features

    def use_channels_last(self, on: bool = True) -> MixinCNN:
        """Channels-last convolutions (faster training on a CPU); same results up to
        rounding."""
        self.channels_last = bool(on)
        self.conv.to(memory_format=torch.channels_last if on else torch.contiguous_format)
        return self

    def normalise_depth(self, depth: torch.Tensor) -> torch.Tensor:
        """Depth (B, 1, H, W) or (B, H, W) metres, checked against the image size and normalised."""
        c = self.config
        if depth.dim() == 3:
            depth = depth[:, None]
        if depth.dim() != 4 or depth.shape[1] != 1 or tuple(depth.shape[2:]) != (c.image_height, c.image_width):
            raise ValueError(
                f"depth must have shape (B, 1, {c.image_height}, {c.image_width}) or (B, {c.image_height}, {c.image_width}), got {tuple(depth.shape)}"
            )
        assert c.depth_offset is not None and c.depth_scale is not None  # set by ModelConfig.__post_init__
        return (depth - c.depth_offset) / c.depth_scale

    def normalise_pose(self, pose: torch.Tensor) -> torch.Tensor:
        """Encoded poses (..., pose_dim), checked and normalised by the training data's offset and scale."""
        if pose.shape[-1] != self.config.pose_dim:
            raise ValueError(
                f"{self.config.encoding!r} poses have {self.config.pose_dim} values, got shape {tuple(pose.shape)}"
            )
        return (pose - self.pose_offset) / self.pose_scale

    def features(self, depth: torch.Tensor) -> torch.Tensor:
        """The convolutional stage: depth (B, 1, H, W) metres -> (B, feature_dim)."""
        x = self.normalise_depth(depth.to(self.pose_offset.dtype))
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        return self.conv(x).flatten(1)

    def head(self, features: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        """The pose stage: features (B, F) (or (F,) / (1, F), shared by every pose) and poses
        (B, d) -> logits (B, 2). Differentiable in `pose` (the planner's gradient)."""
        if pose.dim() == 1:
            pose = pose[None]
        if features.dim() == 1:
            features = features[None]
        if features.shape[-1] != self.feature_dim:
            raise ValueError(f"features must have {self.feature_dim} values, got shape {tuple(features.shape)}")
        if features.shape[0] == 1 and pose.shape[0] != 1:
            features = features.expand(pose.shape[0], -1)
        if features.shape[0] != pose.shape[0]:
            raise ValueError(f"{features.shape[0]} feature rows for {pose.shape[0]} poses")
        return self.fc(torch.cat([features, self.normalise_pose(pose.to(features.dtype))], dim=1))

    def forward(self, depth: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        """Logits (B, 2) (0 failed, 1 robust) of depth images (B, 1, H, W) and encoded poses (B, d)."""
        return self.head(self.features(depth), pose)

    def score(self, features: torch.Tensor, pose: torch.Tensor, output: str = "x1") -> torch.Tensor:
        """The planner's score of each pose (B,): the robust logit x1 (the paper's objective), or
        with output "log_odds" x1 - x0 (`grasp6d.planning.pose_head` is the same in the core)."""
        out = self.head(features, pose)
        if output == "x1":
            return out[:, ROBUST_CLASS]
        if output == "log_odds":
            return out[:, ROBUST_CLASS] - out[:, FAILED_CLASS]
        raise ValueError(f"output must be 'x1' or 'log_odds', got {output!r}")

    def probability(self, depth: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        """P(robust) (B,)."""
        return torch.softmax(self.forward(depth, pose), dim=1)[:, ROBUST_CLASS]


def model_summary(model: MixinCNN) -> str:
    """A few lines: layers, sizes, parameter count."""
    c = model.config
    n = sum(p.numel() for p in model.parameters())
    conv = ", ".join(f"{ch}@{k}x{k}" for ch, k in zip(c.conv_channels, c.conv_kernels, strict=True))
    return (
        f"mix-in CNN {c.image_height}x{c.image_width} depth: conv {conv} (2x2 max-pool each) -> {model.feature_dim} features; "
        f"+ {c.pose_dim} pose ({c.encoding}) = {model.fc_input_dim} -> FC {' -> '.join(map(str, c.fc_hidden))} -> 2; "
        f"{c.activation}; {n / 1e6:.2f} M parameters"
    )
