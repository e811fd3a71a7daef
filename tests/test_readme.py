"""The README's Python runs as shown, from any folder (not only the checkout's root)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from grasp6d.objects import fixture_object
from grasp6d.observation import synthetic

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_readme_python_runs_anywhere(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has no Python example"
    monkeypatch.chdir(tmp_path)
    names: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), names)
    assert names["poses"].shape == (500, 4, 4)
    assert names["d"].shape == (500,) and names["grad"].shape == (500, 6)
    assert names["depth"].shape == (8, 128, 128)


def test_the_readme_frame_example_runs(tmp_path, monkeypatch):
    """The second example plans from a frame.npy: here a synthetic frame of the bottle on a table,
    taken by the camera the example's intrinsics describe."""
    block = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)[1]
    monkeypatch.chdir(tmp_path)
    sf = synthetic.table_frame(fixture_object("bottle"), 0, 0)
    np.save(tmp_path / "frame.npy", sf.frame.depth)
    names: dict = {}
    exec(
        compile(
            block.replace(
                "load_model(default_model_path()))", "load_model(default_model_path()), starts=4, verify_k=2)"
            ),
            "README.md",
            "exec",
        ),
        names,
    )
    plan = names["plan"]
    assert plan.pose_camera.shape == (4, 4) and 0 <= plan.probability <= 1
    # the grasp centre is near the bottle (the frame's true object), within the hand's reach
    assert np.linalg.norm(plan.pose_camera[:3, 3] - sf.object_in_camera[:3, 3]) < 0.25
