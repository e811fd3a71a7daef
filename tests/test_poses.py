"""Pose encodings: the Euler convention and round trips."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from grasp6d import poses


def test_rpy_is_extrinsic_xyz():
    rng = np.random.default_rng(0)
    rpy = rng.uniform(-3, 3, size=(50, 3))
    np.testing.assert_allclose(poses.rpy_to_matrix(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-12)


@pytest.mark.parametrize("enc", sorted(poses.ENCODINGS))
def test_round_trip(enc):
    rng = np.random.default_rng(1)
    T = np.tile(np.eye(4), (100, 1, 1))
    T[:, :3, :3] = Rotation.random(100, random_state=2).as_matrix()
    T[:, :3, 3] = rng.normal(size=(100, 3))
    f = poses.encode(T, enc)
    assert f.shape == (100, poses.ENCODINGS[enc])
    np.testing.assert_allclose(poses.decode(f, enc), T, atol=1e-9)
    if enc == "rpy":
        assert np.all((f[:, 3:] >= 0) & (f[:, 3:] < 2 * np.pi))


def test_gimbal_lock_round_trip():
    R = Rotation.from_euler("xyz", [0.3, np.pi / 2, 0.2]).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R
    np.testing.assert_allclose(poses.decode(poses.encode(T)), T, atol=1e-7)


def test_bad_encoding():
    with pytest.raises(ValueError, match="unknown pose encoding"):
        poses.encode(np.eye(4), "euler")
    with pytest.raises(ValueError, match="values"):
        poses.decode(np.zeros(5))
