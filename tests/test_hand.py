"""The hand description: the coupling table, named states, and the geometry facts of docs/robotiq_3f.md."""

import numpy as np
import pytest

import grasp6d

TABLE = [  # g, theta1, theta2, theta3 (deg), the unobstructed closing of docs/robotiq_3f.md
    (0, 0, 0, 0),
    (60, 30, 0, -30),
    (110, 55, 0, -55),
    (130, 65, 0, -55),
    (140, 70, 0, -55),
    (200, 70, 54, -55),
    (240, 70, 90, -55),
    (255, 70, 90, -55),
]


@pytest.mark.parametrize("g,t1,t2,t3", TABLE)
def test_unobstructed_angles_follow_the_coupling_table(hand, g, t1, t2, t3):
    np.testing.assert_allclose(np.rad2deg(hand.unobstructed_angles(g)), [t1, t2, t3], atol=1e-9)


def test_named_states_and_joint_vector(hand):
    q_open, q_closed = hand.state("open"), hand.state("closed")
    assert q_open.shape == q_closed.shape == (len(hand.joint_names),)
    assert np.all(q_open == 0)
    for joints in hand.finger_joints:
        np.testing.assert_allclose(np.rad2deg(q_closed[joints]), [70, 90, -55], atol=1e-9)
    lo, hi = hand.joint_limits.T
    assert np.all(q_closed >= lo - 1e-12) and np.all(q_closed <= hi + 1e-12)
    with pytest.raises(ValueError, match="unknown hand state"):
        hand.state("ajar")
    with pytest.warns(DeprecationWarning, match="posture"):  # the former name
        np.testing.assert_array_equal(hand.joint_angles(0, scissor=0.1), hand.joint_angles(0, 0.1))
    with pytest.raises(ValueError, match="not both"):
        hand.joint_angles(0, 0.1, scissor=0.15)
    scaled = np.diag([2.0, 2.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="not a rotation"):
        hand.boxes(pose=scaled)
    with pytest.raises(ValueError, match=r"one \(4, 4\) transform"):
        hand.boxes(pose=np.stack([np.eye(4)] * 2))


def test_open_hand_matches_hand_md(hand):
    poses, half, links = hand.boxes()
    names = [hand.link_names[i] for i in links]
    palm = poses[names.index("palm")]
    lo = palm[:3, 3] - half[names.index("palm")]
    hi = palm[:3, 3] + half[names.index("palm")]
    np.testing.assert_allclose(lo, [-0.0704, -0.0651, -0.054], atol=1e-6)
    np.testing.assert_allclose(hi, [0.0628, 0.0651, 0.0508], atol=1e-6)
    # distal pads: inner faces about 0.170 m apart (thumb vs fingers), pointing along +z
    pad = {}
    for T, h, n in zip(poses, half, names, strict=True):
        if n.endswith("link_3"):
            assert T[:3, 0] @ [0, 0, 1] > 0.9995
            pad[n] = T[:3, :3] @ [0, h[1], 0] + T[:3, 3]
    assert abs((pad["thumb_link_3"][0] - pad["finger_1_link_3"][0]) - 0.170) < 0.004
    np.testing.assert_allclose(pad["finger_1_link_3"][1], -pad["finger_2_link_3"][1], atol=1e-6)


def test_hand_mesh_for_pictures(hand):
    m_open, m_closed = hand.mesh(), hand.mesh(command=255)
    assert len(m_open.faces) == len(m_closed.faces) == 12 * 10
    # closing brings the fingertips toward the approach axis
    assert np.abs(m_closed.vertices[:, 0]).max() <= np.abs(m_open.vertices[:, 0]).max() + 1e-9
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(hand.mesh(pose=T).vertices, m_open.vertices + np.array([1, 2, 3]))


def test_bad_hand_descriptions(tmp_path):
    with pytest.raises(FileNotFoundError):
        grasp6d.Hand.load(tmp_path / "missing.urdf")
    (tmp_path / "h.urdf").write_text("<robot><link name='palm'/></robot>")
    (tmp_path / "h.hand.json").write_text("{}")
    with pytest.raises(ValueError, match="actuation file"):
        grasp6d.Hand.load(tmp_path / "h.urdf")


def test_shipped_files_are_the_embedded_hand():
    from grasp6d.geometry.hand import HAND_DIR

    a, b = grasp6d.Hand.load(HAND_DIR / "robotiq_3f.urdf"), grasp6d.Hand.default()
    assert a.joint_names == b.joint_names
    q = b.state("closed")
    np.testing.assert_array_equal(a.boxes(q)[0], b.boxes(q)[0])
