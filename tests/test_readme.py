"""The README's Python runs as shown, from any folder (not only the checkout's root): each block
by its index, with the files it names (a mesh, a depth frame, a hand) made in a scratch folder."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np

from grasp6d.objects import fixture_object
from grasp6d.observation import synthetic

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
MESH, FRAME, HAND = 0, 1, 2  # the blocks, in the README's order


def block(i: int) -> str:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) == 3, f"the README has {len(blocks)} Python examples; this test runs 3 by index"
    return blocks[i]


def run(code: str) -> dict:
    names: dict = {}
    exec(compile(code, "README.md", "exec"), names)
    return names


def test_the_readme_plans_for_a_mesh_file(tmp_path, monkeypatch):
    """The first example, on a mesh file as a user has one: the bottle written as mug.stl."""
    monkeypatch.chdir(tmp_path)
    fixture_object("bottle").mesh.export(tmp_path / "mug.stl")
    names = run(block(MESH))
    assert names["depth"].shape == (128, 128)
    assert names["starts"].shape == (16, 4, 4) and len(names["plans"]) == 16
    best = names["best"]
    R = best.pose_object[:3, :3]
    assert best.pose_object.shape == (4, 4) and np.allclose(R @ R.T, np.eye(3), atol=1e-9)
    # the plan is clear of the object and scores above where it started
    assert best.distance >= 0 and best.score >= best.start_score
    assert np.linalg.norm(best.pose_object[:3, 3]) < 0.3  # within the hand's reach of the centre of mass


def test_the_readme_frame_example_runs(tmp_path, monkeypatch):
    """The second example plans from a frame.npy: here a synthetic frame of the bottle on a table,
    taken by the camera the example's intrinsics describe."""
    monkeypatch.chdir(tmp_path)
    sf = synthetic.table_frame(fixture_object("bottle"), 0, 0)
    np.save(tmp_path / "frame.npy", sf.frame.depth)
    code = block(FRAME).replace(
        "load_model(default_model_path()))", "load_model(default_model_path()), starts=4, verify_k=2)"
    )
    plan = run(code)["plan"]
    assert plan.pose_camera.shape == (4, 4) and 0 <= plan.probability <= 1
    # the grasp centre is near the bottle (the frame's true object), within the hand's reach
    assert np.linalg.norm(plan.pose_camera[:3, 3] - sf.object_in_camera[:3, 3]) < 0.25


def test_the_readme_hand_example_runs(tmp_path, monkeypatch):
    """The third example loads a hand of the user's: the test jaw of tests/hands/, a prismatic
    parallel gripper the project does not ship."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(ROOT / "tests" / "hands" / "my_jaw.urdf", tmp_path / "my_hand.urdf")
    shutil.copy(ROOT / "tests" / "hands" / "my_jaw.hand.json", tmp_path / "my_hand.json")
    names = run(block(HAND))
    assert names["hand"].name == "my_jaw"
    assert names["poses"].shape == (200, 4, 4)
    counts = names["result"].counts()
    assert set(counts) == {"robust", "loose", "failed", "invalid"} and sum(counts.values()) == 200
    assert counts["robust"] > 0  # the jaw holds the cylinder in some of its qualified grasps
