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


def _fixture_images(n_per_object=4):
    import numpy as np
    from conftest import FIXTURE_DATA

    from grasp6d.dataset.reader import DatasetFolder

    d = DatasetFolder(FIXTURE_DATA)
    return d, torch.from_numpy(np.concatenate([d.depths(i, range(n_per_object)) for i in range(len(d))]))


def test_he_initialisation_keeps_the_images_features_alive():
    """He et al.'s draw of the convolutions: weight variance 2 / fan-in and zero biases, so each block keeps the
    image's second moment; PyTorch's default loses most of it over four blocks, and the features
    that differ from image to image are then far smaller than the pose inputs beside them."""
    from grasp6d.model.network import initialise

    data, images = _fixture_images()
    spread = {}
    for scheme in ("torch", "he"):
        torch.manual_seed(0)
        m = initialise(MixinCNN(ModelConfig.from_camera(data.camera, encoding="quat")), scheme)
        with torch.no_grad():
            spread[scheme] = float(m.features(images).std(0).mean())
        if scheme == "he":
            for layer in m.conv:
                if isinstance(layer, torch.nn.Conv2d):
                    fan_in = layer.weight[0].numel()
                    assert float(layer.weight.detach().var()) == pytest.approx(2 / fan_in, rel=0.15)
                    assert float(layer.bias.detach().abs().max()) == 0.0
    assert spread["he"] > 10 * spread["torch"], spread
    with pytest.raises(ValueError, match="unknown weight initialisation"):
        initialise(MixinCNN(ModelConfig()), "xavier")


def test_image_reliance_is_zero_for_a_network_blind_to_the_image():
    """Swapping each image for another object's changes nothing when the conv stage's output is
    the same for every image, and changes P(robust) when the features depend on the image."""
    from grasp6d.dataset.splits import make_splits
    from grasp6d.model.measure import image_reliance
    from grasp6d.model.network import initialise

    data, _ = _fixture_images()
    splits = make_splits(data, seed=0, min_robust=1, object_test=0.0)
    torch.manual_seed(0)
    m = initialise(MixinCNN(ModelConfig.from_camera(data.camera, encoding="quat")), "he")
    seeing = image_reliance(m, data, splits, part="train", images=20)
    assert seeing["objects"] >= 2 and seeing["pairs"] > 0
    assert seeing["mean_abs_dp"] > 1e-3
    with torch.no_grad():
        last = [layer for layer in m.conv if isinstance(layer, torch.nn.Conv2d)][-1]
        last.weight.zero_()  # every image gives the same features: relu(bias)
    blind = image_reliance(m, data, splits, part="train", images=20)
    assert blind["mean_abs_dp"] == 0.0 and blind["accuracy_swapped"] == blind["accuracy"]


def test_batch_normalised_features_standardise_a_batch_and_round_trip(tmp_path):
    """With feature_norm, the features start silent (the normalisation's scale is 0), and once
    scaled by 1 they have mean 0 and variance 1 over a training batch (each feature); the running
    statistics travel with the weights, so a loaded model scores alike."""
    from grasp6d.model.network import initialise

    torch.manual_seed(0)
    m = initialise(MixinCNN(ModelConfig.from_camera(Camera(), encoding="quat", feature_norm=True)), "he")
    depth, pose = random_batch(16, seed=4, d=7)
    assert float(m.train().features(depth).detach().abs().max()) == 0.0
    with torch.no_grad():
        m.feature_batchnorm.weight.fill_(1.0)
    f = m.train().features(depth)
    with torch.no_grad():  # BatchNorm's eps (1e-5) holds down the features that hardly vary
        varying = m.conv(m.normalise_depth(depth)).flatten(1).var(0, unbiased=False) > 1e-3
    assert varying.sum() > 100
    assert float(f.detach().mean(0).abs().max()) < 1e-4
    assert torch.allclose(f.detach()[:, varying].var(0, unbiased=False), torch.ones(int(varying.sum())), atol=0.05)
    m.eval()
    loaded = load_model(save_model(m, tmp_path / "bn.safetensors"))
    assert loaded.config.feature_norm
    with torch.no_grad():
        assert torch.equal(loaded(depth, pose), m(depth, pose))
    old = MixinCNN(ModelConfig.from_camera(Camera(), encoding="quat"))  # the paper's: no extra tensors
    assert not any("batchnorm" in k for k in old.state_dict())
