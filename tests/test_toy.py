"""The toy problem (paper IV.B, Fig. 7): matrices and conventions, the network's error under 5 %
within the test's training budget, ascent that ends on a blob from most starts, the figure and
the command."""

import json

import numpy as np
import pytest
import torch

from grasp6d.cli.toy import main
from grasp6d.evaluation.toy import (
    ToyConfig,
    ToyNet,
    ascend,
    ascent_success,
    random_matrices,
    toy_error,
    train_toy,
    value_at,
)


def test_matrices_and_cell_convention():
    cfg = ToyConfig()
    M = random_matrices(np.random.default_rng(0), 50, cfg)
    assert M.shape == (50, 20, 20) and set(np.unique(M)) <= {0.0, 1.0}
    frac = M.mean()
    assert 0.1 < frac < 0.4  # a few blobs: about a quarter of the cells
    assert np.array_equal(M, random_matrices(np.random.default_rng(0), 50, cfg))
    one = np.zeros((20, 20), np.float32)
    one[3, 7] = 1  # row 3, column 7: x in [7, 8), y in [3, 4)
    assert value_at(one, np.array([7.5, 3.5])) == 1 and value_at(one, np.array([3.5, 7.5])) == 0
    assert value_at(one, np.array([[7.0, 3.0], [7.99, 3.99], [8.0, 3.5]])).tolist() == [1, 1, 0]


def test_network_is_a_mix_in():
    net = ToyNet(ToyConfig())
    M = torch.from_numpy(random_matrices(np.random.default_rng(1), 3))
    f = net.features(M)
    assert f.shape == (3, net.feature_dim) == (3, 800)
    xy = torch.rand(5, 2) * 20
    out = net.head(f[:1], xy)  # one matrix's features, five points
    assert out.shape == (5, 2) and torch.isfinite(out).all()
    assert torch.allclose(net.score(f[:1], xy), out[:, 1])
    with pytest.raises(ValueError, match="blob"):
        ToyNet(ToyConfig(side=(3, 30)))


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """The toy's layers are small: one thread is fastest (a 2-thread team ran 3x slower on a busy
    2-core machine), and the results do not depend on the thread count."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def trained(one_thread):
    return train_toy(ToyConfig(steps=1600, seed=0))


def test_error_under_five_percent(trained):
    net, info = trained
    assert info["steps"] == 1600
    e = toy_error(net, random_matrices(np.random.default_rng(123), 100, net.cfg))
    assert e["error"] < 0.05, e  # the paper: "less than 5 %"
    assert e["ones_fraction"] > 0.15  # well below the error of always answering zero
    assert e["balanced_error"] < 0.1


def test_ascent_ends_on_a_blob_from_most_starts(trained, tmp_path):
    net, _ = trained
    mats = random_matrices(np.random.default_rng(7), 10, net.cfg)
    r = ascent_success(net, mats, starts_per_matrix=10, seed=1)
    assert r["starts"] == 100 and r["off_blob_starts"] > 40
    assert r["success"] >= 0.9 and r["success_from_off_blob"] >= 0.85, r
    run = ascend(net, mats[0], np.array([0.5, 0.5]))
    t = run["trajectory"]
    assert t.shape[1] == 2 and np.all((t >= 0) & (t <= 20))
    assert run["scores"][-1] >= run["scores"][0]  # ascent never ends lower than it started
    from grasp6d.evaluation.toy import trajectory_figure

    png = trajectory_figure(net, mats[0], run, tmp_path / "fig.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_writes_json_and_figure(tmp_path):
    out = tmp_path / "toy"
    rc = main(
        [
            "--steps",
            "20",
            "--test-matrices",
            "3",
            "--ascent-matrices",
            "2",
            "--starts",
            "2",
            "--out",
            str(out),
            "--json",
            str(tmp_path / "toy.json"),
            "--no-progress",
        ]
    )
    assert rc == 0
    res = json.loads((tmp_path / "toy.json").read_text())
    assert res["training"]["steps"] == 20 and res["starts"] == 4 and 0 <= res["error"] <= 1
    assert (out / "toy_trajectory.png").is_file()
    assert main(["--steps", "0", "--no-progress"]) == 2
