"""What real hands are known to hold, as physics: each grasp is robust through ten shakes, and stays
so when the time step is halved and the solver's iterations doubled (a label that changes under
refinement would be the integrator's, not the hand's)."""

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

import grasp6d
from grasp6d.simulation import default_params, simulate

#: The Robotiq 2F-85 as airo-models ships it, fetched by scripts/fetch-hands.sh, and its actuation file.
AIRO_2F85 = (
    Path(os.environ.get("GRASP6D_HANDS", Path.home() / ".cache" / "grasp6d" / "hands"))
    / "airo-models/robotiq_2f_85/urdf/robotiq_2f_85.urdf"
)
AIRO_2F85_ACTUATION = Path(__file__).resolve().parent / "hands" / "vendor" / "robotiq_2f85_airo.hand.json"


def object_on_axis(heights):
    """Hand poses (n, 4, 4) in the object frame with the object's centre on the approach axis at
    each height (m) above the palm's origin, its faces square to the hand's axes."""
    P = np.tile(np.eye(4), (len(heights), 1, 1))
    P[:, 2, 3] = -np.asarray(heights)
    return P


def labels(hand, obj, poses, refined: bool):
    d = default_params(hand)
    kw = {"dt": d["dt"] / 2, "solver_iterations": 2 * d["solver_iterations"]} if refined else {}
    return simulate(hand, obj, poses, shakes=10, seed=0, **kw).labels


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_barrett_holds_a_box_in_a_power_grasp(refined):
    """A real BH8-282 takes a 5 x 5 x 8 cm box in a power grasp, the box against the palm (4.5 cm
    above the palm's origin: its lower face 5 mm from the palm) or wrapped by the fingers higher up."""
    hand = grasp6d.Hand.shipped("barrett_bh8_282")
    box = grasp6d.Object.from_trimesh(trimesh.creation.box((0.05, 0.05, 0.08)))
    got = labels(hand, box, object_on_axis([0.045, 0.08]), refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 2, got


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_2f85_pinches_a_small_cube(refined):
    """A real 2F-85 pinches a 3 cm cube between its pads (the distal pads' centres are 13 cm above
    the palm's origin), and holds it a little deeper too."""
    hand = grasp6d.Hand.shipped("robotiq_2f85")
    cube = grasp6d.Object.from_trimesh(trimesh.creation.box((0.03, 0.03, 0.03)))
    got = labels(hand, cube, object_on_axis([0.11, 0.13]), refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 2, got


@pytest.mark.parametrize("refined", [False, True], ids=["default", "refined"])
def test_the_vendor_2f85_pinches_a_small_cube_at_its_stated_step(refined):
    """The 2F-85 as its vendor ships it pinches the same cube. Its links are lighter than the
    shipped 2F-85's under the same grip, so its actuation file states a smaller step and more
    substeps (`simulation`): the defaults are those, and refined halves and doubles them."""
    if not AIRO_2F85.is_file():
        pytest.skip(
            f"the vendor hand robotiq_2f85_airo is not fetched: run scripts/fetch-hands.sh (it writes {AIRO_2F85})"
        )
    hand = grasp6d.Hand.load(AIRO_2F85, AIRO_2F85_ACTUATION)
    d = default_params(hand)
    assert (d["dt"], d["solver_iterations"]) == (pytest.approx(1 / 480), 8), "the file's step is the hand's default"
    cube = grasp6d.Object.from_trimesh(trimesh.creation.box((0.03, 0.03, 0.03)))
    got = labels(hand, cube, object_on_axis([0.11, 0.13]), refined)
    assert got.tolist() == [grasp6d.simulation.ROBUST] * 2, got
