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


@pytest.mark.parametrize("enc", sorted(poses.ENCODINGS))
def test_the_features_of_rpy_poses_are_their_encoding_with_an_exact_jacobian(enc):
    # angles over the whole circle and beyond: the quaternion crosses its w = 0 hemisphere jump
    rng = np.random.default_rng(4)
    g = np.concatenate([rng.normal(size=(200, 3)), rng.uniform(-7, 7, size=(200, 3))], axis=1)
    F, J = poses.features_of_rpy(g, enc)
    np.testing.assert_allclose(poses.decode(F, enc), poses.decode(g), atol=1e-12)
    if enc != "rpy":  # rpy features are g wrapped, not the angles `encode` reads off a matrix
        np.testing.assert_allclose(F, poses.encode(poses.decode(g), enc), atol=1e-12)
    step = 1e-6
    for k in range(6):
        e = np.zeros(6)
        e[k] = step
        fd = (poses.features_of_rpy(g + e, enc)[0] - poses.features_of_rpy(g - e, enc)[0]) / (2 * step)
        smooth = np.abs(fd).max(axis=1) < 1e3  # central differences straddling a jump (w = 0, rpy's wrap)
        assert smooth.mean() > 0.95
        np.testing.assert_allclose(J[smooth, :, k], fd[smooth], atol=1e-8)
    with pytest.raises(ValueError, match="unknown pose encoding"):
        poses.features_of_rpy(g, "euler")
