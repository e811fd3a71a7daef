"""The mix-in CNN: the paper's sizes (1800 features, 1806 FC inputs), finite logits, the split into
a convolutional and a pose stage, input normalisation, save/load without code, and clear errors."""

import json
import math

import pytest
import torch

from grasp6d import Camera
from grasp6d.model import MixinCNN, ModelConfig, load_model, save_model


@pytest.fixture(scope="module")
def paper_model():
    torch.manual_seed(0)
    return MixinCNN(ModelConfig.from_camera(Camera())).eval()


DEFAULT_CAMERA = Camera()


def random_batch(n, cam=DEFAULT_CAMERA, seed=0, d=6):
    g = torch.Generator().manual_seed(seed)
    depth = cam.near + (cam.far - cam.near) * torch.rand(n, 1, cam.height, cam.width, generator=g)
    pose = torch.rand(n, d, generator=g)
    pose[:, :3] = 0.2 * (pose[:, :3] - 0.5) + torch.tensor([0, 0, cam.distance])
    pose[:, 3:] *= 2 * math.pi
    return depth, pose


def test_paper_sizes_and_finite_logits(paper_model):
    m = paper_model
    assert m.feature_dim == 1800 and m.fc_input_dim == 1806
    assert [l.out_features for l in m.fc if isinstance(l, torch.nn.Linear)] == [1000, 100, 2]
    convs = [l for l in m.conv if isinstance(l, torch.nn.Conv2d)]
    assert [(c.out_channels, c.kernel_size) for c in convs] == [(50, (5, 5)), (50, (5, 5)), (50, (4, 4)), (50, (2, 2))]
    depth, pose = random_batch(4)
    with torch.no_grad():
        f = m.features(depth)
        logits = m(depth, pose)
    assert f.shape == (4, 1800)
    assert logits.shape == (4, 2) and torch.isfinite(logits).all()


@pytest.mark.parametrize("encoding,d", [("quat", 7), ("6d", 9)])
def test_other_encodings(encoding, d):
    m = MixinCNN(ModelConfig.from_camera(Camera(), encoding=encoding))
    assert m.fc_input_dim == 1800 + d
    depth, pose = random_batch(2, d=d)
    assert torch.isfinite(m(depth, pose)).all()


def test_stages_compose_and_features_broadcast(paper_model):
    m = paper_model
    depth, pose = random_batch(5)
    with torch.no_grad():
        f = m.features(depth[:1])
        shared = m.head(f, pose)  # one image's features, five poses
        each = m(depth[:1].expand(5, -1, -1, -1), pose)
        assert torch.allclose(shared, each, atol=1e-5)
        assert torch.allclose(m.score(f, pose), shared[:, 1])
        assert torch.allclose(m.score(f, pose, "log_odds"), shared[:, 1] - shared[:, 0])
        p = m.probability(depth[:1].expand(5, -1, -1, -1), pose)
        assert torch.allclose(p, torch.softmax(shared, 1)[:, 1], atol=1e-6)
    x = pose.clone().requires_grad_(True)
    (g,) = torch.autograd.grad(m.score(f, x).sum(), x)
    assert g.shape == (5, 6) and torch.isfinite(g).all() and g.abs().sum() > 0


def test_normalisation_constants_come_from_the_camera():
    cam = Camera(distance=0.6, far=1.2, fov=0.9)
    c = ModelConfig.from_camera(cam)
    m = MixinCNN(c)
    assert c.depth_offset == 0.6 and c.depth_scale == pytest.approx(0.6)
    half = 0.6 * math.tan(0.45)
    assert c.pose_offset[:3] == [0, 0, 0.6] and c.pose_scale[:3] == pytest.approx([half] * 3)
    bg = torch.full((1, 1, 128, 128), cam.far)
    assert torch.allclose(m.normalise_depth(bg), torch.ones_like(bg))
    assert torch.allclose(m.normalise_depth(torch.full_like(bg, cam.near)), torch.full_like(bg, (cam.near - 0.6) / 0.6))
    centre = torch.tensor([[0, 0, 0.6, math.pi, math.pi, math.pi]])
    assert torch.allclose(m.normalise_pose(centre), torch.zeros(1, 6), atol=1e-7)
    ortho = ModelConfig.from_camera(Camera.orthographic(window=0.3))
    assert ortho.pose_scale[:3] == pytest.approx([0.15] * 3)


def test_channels_last_gives_the_same_outputs():
    torch.manual_seed(1)
    a = MixinCNN(ModelConfig.from_camera(Camera())).eval()
    b = MixinCNN(ModelConfig.from_camera(Camera())).eval()
    b.load_state_dict(a.state_dict())
    b.use_channels_last()
    depth, pose = random_batch(3, seed=2)
    with torch.no_grad():
        assert torch.allclose(a(depth, pose), b(depth, pose), atol=1e-5)


def test_save_load_round_trip_without_code(tmp_path, paper_model):
    from safetensors import safe_open

    path = save_model(paper_model, tmp_path / "m.safetensors", metadata={"note": "test"})
    assert json.loads(path.with_suffix(".json").read_text())["config"]["encoding"] == "rpy"
    with safe_open(str(path), framework="pt") as f:  # a plain safetensors file: tensors + strings
        assert json.loads(f.metadata()["config"])["conv_channels"] == [50, 50, 50, 50]
    loaded = load_model(path)
    assert loaded.info == {"note": "test"} and not loaded.training
    depth, pose = random_batch(2, seed=3)
    with torch.no_grad():
        assert torch.equal(loaded(depth, pose), paper_model(depth, pose))
    save_model(paper_model, tmp_path / "run")  # a folder gets model.safetensors
    assert load_model(tmp_path / "run").feature_dim == 1800
    half = save_model(paper_model, tmp_path / "half.safetensors", dtype=torch.float16)  # a shipped model: ~4 MB
    assert half.stat().st_size < 0.55 * path.stat().st_size
    h = load_model(half)
    assert next(h.parameters()).dtype == torch.float32
    with torch.no_grad():
        assert torch.allclose(h(depth, pose), paper_model(depth, pose), atol=1e-2)


def test_smaller_images_and_widths():
    c = ModelConfig.from_camera(Camera(width=64, height=64), conv_channels=[8, 8, 8, 8], fc_hidden=[32, 16])
    m = MixinCNN(c)
    assert m.feature_dim == 8 * 2 * 2 and m.fc_input_dim == 38
    depth, pose = random_batch(2, cam=Camera(width=64, height=64))
    assert torch.isfinite(m(depth, pose)).all()


def test_clear_errors(tmp_path, paper_model):
    depth, pose = random_batch(2)
    with pytest.raises(ValueError, match=r"depth must have shape \(B, 1, 128, 128\)"):
        paper_model(depth[:, :, :64], pose)
    with pytest.raises(ValueError, match="'rpy' poses have 6 values"):
        paper_model(depth, pose[:, :5])
    with pytest.raises(ValueError, match="2 feature rows for 3 poses"):
        paper_model.head(torch.zeros(2, 1800), torch.zeros(3, 6))
    with pytest.raises(ValueError, match="too small"):
        ModelConfig.from_camera(Camera(width=32, height=32))
    with pytest.raises(ValueError, match="unknown pose encoding"):
        ModelConfig.from_camera(Camera(), encoding="euler")
    with pytest.raises(ValueError, match="unknown activation"):
        MixinCNN(ModelConfig.from_camera(Camera(), activation="swish"))
    with pytest.raises(ValueError, match="unknown keys"):
        ModelConfig.from_dict({"colour": 1})
    with pytest.raises(FileNotFoundError, match="no model at"):
        load_model(tmp_path / "missing")
    from safetensors.torch import save_file

    save_file({"w": torch.zeros(2)}, str(tmp_path / "other.safetensors"))
    with pytest.raises(ValueError, match="not a grasp6d mix-in CNN"):
        load_model(tmp_path / "other.safetensors")
    (tmp_path / "junk.safetensors").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a safetensors file"):
        load_model(tmp_path / "junk.safetensors")


def test_image_reliance_is_zero_for_a_network_blind_to_the_image():
    """Swapping each image for another object's changes nothing when the conv stage's output is
    the same for every image, and changes P(robust) when the features depend on the image."""
    from conftest import FIXTURE_DATA

    from grasp6d.dataset.reader import DatasetFolder
    from grasp6d.dataset.splits import make_splits
    from grasp6d.model.measure import image_reliance

    data = DatasetFolder(FIXTURE_DATA)
    splits = make_splits(data, seed=0, min_robust=1, object_test=0.0)
    torch.manual_seed(0)
    m = MixinCNN(ModelConfig.from_camera(data.camera, encoding="quat"))
    for layer in m.conv:  # He et al.'s draw: the image's signal kept through the four blocks
        if isinstance(layer, torch.nn.Conv2d):
            torch.nn.init.kaiming_normal_(layer.weight, nonlinearity="relu")
            torch.nn.init.zeros_(layer.bias)
    seeing = image_reliance(m, data, splits, part="train", images=20)
    assert seeing["objects"] >= 2 and seeing["pairs"] > 0
    assert seeing["mean_abs_dp"] > 1e-3
    with torch.no_grad():
        last = [layer for layer in m.conv if isinstance(layer, torch.nn.Conv2d)][-1]
        last.weight.zero_()  # every image gives the same features: relu(bias)
    blind = image_reliance(m, data, splits, part="train", images=20)
    assert blind["mean_abs_dp"] == 0.0 and blind["accuracy_swapped"] == blind["accuracy"]
