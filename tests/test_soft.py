"""Soft labels: the robust fraction of re-simulations, made resumably beside a dataset, and a
training target whose loss is the cross-entropy against them."""

import json

import numpy as np
import pytest
import torch

from grasp6d._internal import seeds
from grasp6d.cli import main
from grasp6d.dataset import DatasetFolder, make_splits, write_synthetic_dataset
from grasp6d.dataset.soft import SOFT_DIR, load_soft_labels, make_soft_labels, soft_label_file
from grasp6d.geometry.depth import Camera
from grasp6d.labels import FAILED, ROBUST
from grasp6d.model import MixinCNN, ModelConfig
from grasp6d.simulation import Repeats, simulate
from grasp6d.training.loop import make_optimizer, train_step
from grasp6d.training.samples import PairDataset


@pytest.fixture()
def data(tmp_path):
    root = write_synthetic_dataset(
        tmp_path / "syn", objects=3, grasps_per_object=24, images_per_object=2, camera=Camera(width=48, height=48)
    )
    return DatasetFolder(root)


def test_soft_labels_are_the_robust_fraction_of_repeats_and_resume_bit_for_bit(data):
    res = make_soft_labels(data, Repeats(count=2), progress=False)
    assert res["done_now"] == 3 and json.loads((data.root / SOFT_DIR / "config.json").read_text())["repeats"] == 2
    first = [load_soft_labels(data, i) for i in range(len(data))]
    for i, soft in enumerate(first):
        used = np.isin(data.labels(i), [ROBUST, FAILED])
        assert np.all(np.isnan(soft[~used])) and np.all(np.isin(soft[used], [0.0, 0.5, 1.0]))  # k / 2 repeats
    # a run killed after one object: the others are made again, identical
    for i in (0, 2):
        soft_label_file(data, i).unlink()
    assert make_soft_labels(data, Repeats(count=2), progress=False)["done_now"] == 2
    for i in range(len(data)):
        np.testing.assert_array_equal(load_soft_labels(data, i), first[i])
    with pytest.raises(ValueError, match="other settings"):
        make_soft_labels(data, Repeats(count=3), progress=False)
    with pytest.raises(ValueError, match="count >= 1"):
        make_soft_labels(data, Repeats(count=0), progress=False)


def test_without_moves_one_repeat_is_the_simulation_with_its_shakes(data):
    make_soft_labels(data, Repeats(count=1, translation=0.0, rotation_deg=0.0), progress=False)
    hand = data.hand()
    for i in range(len(data)):
        ks = np.flatnonzero(np.isin(data.labels(i), [ROBUST, FAILED]))
        again = simulate(hand, data.mesh(i), data.poses(i)[ks], seed=seeds.item_seed(0, "soft-shakes", 0)).labels
        np.testing.assert_array_equal(load_soft_labels(data, i)[ks], (again == ROBUST).astype(np.float32))


def test_the_soft_target_is_the_cross_entropy_against_the_soft_label(data):
    torch.manual_seed(0)
    depth, pose = torch.rand(4, 1, 48, 48), torch.rand(4, 9)
    cfg = ModelConfig.from_camera(data.camera, encoding="6d", conv_channels=[4, 4, 4, 4], fc_hidden=[8, 4])
    a, b, c = MixinCNN(cfg), MixinCNN(cfg), MixinCNN(cfg)
    b.load_state_dict(a.state_dict())
    c.load_state_dict(a.state_dict())
    hard = torch.tensor([1, 0, 0, 1])
    la, _ = train_step(a, make_optimizer(a), depth, pose, hard)
    lb, _ = train_step(b, make_optimizer(b), depth, pose, hard.float())  # soft labels of 0 and 1: the same loss
    assert la == pytest.approx(lb, rel=1e-6)
    soft = torch.tensor([0.75, 0.25, 0.5, 1.0])
    with torch.no_grad():
        logp = torch.log_softmax(c(depth, pose), 1)
    expected = -(soft * logp[:, 1] + (1 - soft) * logp[:, 0]).mean()
    lc, _ = train_step(c, make_optimizer(c), depth, pose, soft)
    assert lc == pytest.approx(float(expected), rel=1e-5)


def test_training_pairs_carry_the_soft_labels_and_missing_ones_are_named(data):
    splits = make_splits(data, min_robust=1)
    with pytest.raises(FileNotFoundError, match="dataset relabel"):
        PairDataset(data, splits, "train", soft=True)
    assert main(["dataset", "relabel", str(data.root), "--repeats", "2", "--no-progress"]) == 0
    ds = PairDataset(data, splits, "train", soft=True)
    _, _, _, label = ds.batch(range(len(ds)))
    want = [load_soft_labels(data, o)[g] for o, _, g in (ds.locate(k) for k in range(len(ds)))]
    assert label.dtype == torch.float32 and np.allclose(label.numpy(), want)
    assert main(["dataset", "relabel", str(data.root), "--repeats", "1"]) == 2  # other settings: refused
