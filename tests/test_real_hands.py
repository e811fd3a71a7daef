"""What real hands are known to hold, as physics: each grasp is robust through ten shakes, and stays
so when the time step is halved and the solver's iterations doubled (a label that changes under
refinement would be the integrator's, not the hand's)."""

import numpy as np
import pytest
import trimesh
from conftest import refined_step

import grasp6d
from grasp6d.simulation import default_params, simulate


def object_on_axis(heights):
    """Hand poses (n, 4, 4) in the object frame with the object's centre on the approach axis at
    each height (m) above the palm's origin, its faces square to the hand's axes."""
    P = np.tile(np.eye(4), (len(heights), 1, 1))
    P[:, 2, 3] = -np.asarray(heights)
    return P


def labels(hand, obj, poses, refined: bool):
    return simulate(hand, obj, poses, shakes=10, seed=0, **(refined_step(hand) if refined else {})).labels


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_barrett_holds_a_box_in_a_power_grasp(refined):
    """A real BH8-282 takes a 5 x 5 x 8 cm box in a power grasp, the box against the palm (4.5 cm
    above the palm's origin: its lower face 5 mm from the palm) or wrapped by the fingers higher up
    (7 cm; from 8 cm, where the fingertips close over its top, some shakes loosen it)."""
    hand = grasp6d.Hand.shipped("barrett_bh8_282")
    box = grasp6d.Object.from_trimesh(trimesh.creation.box((0.05, 0.05, 0.08)))
    got = labels(hand, box, object_on_axis([0.045, 0.07]), refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 2, got


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_2f85_pinches_a_small_cube(refined):
    """A real 2F-85 pinches a 3 cm cube between its pads (the distal pads' centres are 13 cm above
    the palm's origin), and holds it a little deeper too."""
    hand = grasp6d.Hand.shipped("robotiq_2f85")
    cube = grasp6d.Object.from_trimesh(trimesh.creation.box((0.03, 0.03, 0.03)))
    got = labels(hand, cube, object_on_axis([0.11, 0.13]), refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 2, got


def vendor(name):
    """A vendor hand as its vendor ships it, with the project's actuation file (skips, with the
    command that fetches it, when the download is absent)."""
    from test_vendor_hands import vendor_actuation, vendor_urdf

    return grasp6d.Hand.load(vendor_urdf(name), vendor_actuation(name))


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_vendor_2f85_pinches_a_small_cube_at_its_stated_step(refined):
    """The 2F-85 as its vendor ships it pinches the same cube. Its links are lighter than the
    shipped 2F-85's under the same grip, so its actuation file states a smaller step and more
    substeps (`simulation`): the defaults are those, and refined halves and doubles them."""
    hand = vendor("robotiq_2f85_airo")
    d = default_params(hand)
    assert (d["dt"], d["solver_iterations"]) == (pytest.approx(1 / 480), 8), "the file's step is the hand's default"
    cube = grasp6d.Object.from_trimesh(trimesh.creation.box((0.03, 0.03, 0.03)))
    got = labels(hand, cube, object_on_axis([0.11, 0.13]), refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 2, got


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_allegro_holds_a_ball_in_a_power_grasp(refined):
    """A real Allegro takes a 6.5 cm ball in a power grasp: the ball 4.5 mm above the palm face,
    at the fingers' roots, the fingers wrapping over it and the thumb opposing them."""
    hand = grasp6d.Hand.shipped("allegro_right_hand")
    ball = grasp6d.Object.from_trimesh(trimesh.creation.icosphere(subdivisions=3, radius=0.0325))
    poses = object_on_axis([0.037] * 4)
    poses[:, :2, 3] = -np.array([[0.005, 0.0], [0.005, 0.005], [0.01, 0.0], [0.01, 0.005]])
    got = labels(hand, ball, poses, refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 4, got


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_franka_hand_holds_a_4cm_cube(refined):
    """A real Franka hand holds a 4 cm cube between its rubber tips (their centres 103.6 mm above
    the hand's origin), and a little lower and higher."""
    hand = grasp6d.Hand.shipped("franka_hand")
    cube = grasp6d.Object.from_trimesh(trimesh.creation.box((0.04, 0.04, 0.04)))
    got = labels(hand, cube, object_on_axis([0.095, 0.1, 0.105]), refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 3, got


@pytest.mark.xfail(
    strict=True,
    reason="known defect (docs/results.md, Hands): at the hand's 1/480 s x 8 the jaws bounce on "
    "the point contact and pass into the sphere; 1/1920 s x 16 holds it",
)
def test_the_franka_hand_pinches_a_4cm_sphere_at_its_step():
    """A real Franka hand holds a 4 cm ball between its rubber tips' centres."""
    hand = grasp6d.Hand.shipped("franka_hand")
    ball = grasp6d.Object.from_trimesh(trimesh.creation.icosphere(subdivisions=3, radius=0.02))
    assert labels(hand, ball, object_on_axis([0.1036]), refined=False).tolist() == [grasp6d.simulation.ROBUST]


def test_the_franka_hand_pinches_a_4cm_sphere_at_a_fine_step():
    hand = grasp6d.Hand.shipped("franka_hand")
    ball = grasp6d.Object.from_trimesh(trimesh.creation.icosphere(subdivisions=3, radius=0.02))
    res = simulate(hand, ball, object_on_axis([0.1036]), shakes=10, seed=0, dt=1 / 1920, solver_iterations=16)
    assert res.labels.tolist() == [grasp6d.simulation.ROBUST], res.names
