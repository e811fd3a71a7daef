"""The frame-effects study (`grasp6d.evaluation.frames`, `grasp6d evaluate frames`): a small run on
two fixture objects, the solid of a box seen straight down against the box itself, the study's
reproducibility, and its command."""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from grasp6d.cli import evaluate as evaluate_cli
from grasp6d.evaluation import frames as fe
from grasp6d.geometry.depth import Camera
from grasp6d.model.files import default_model_path, load_model
from grasp6d.objects.mesh import Object
from grasp6d.observation.synthetic import SensorModel, table_frame

OBJECTS = Path(__file__).resolve().parent.parent / "fixtures" / "objects"
#: a small run: with seed 0 the box has robust grasps clear of the table among its 60
SMALL = {"frames_per_object": 1, "grasps_per_object": 60, "seed": 0, "progress": False, "threads": 1}


@pytest.fixture(scope="module")
def model():
    return load_model(default_model_path())


@pytest.fixture(scope="module")
def objects():
    return [Object.load(OBJECTS / "box.ply"), Object.load(OBJECTS / "cone.ply")]


@pytest.fixture(scope="module")
def study(model, objects):
    return fe.evaluate_frame_effects(model, objects, **SMALL)


def test_every_condition_has_its_figures(study):
    assert study["frames"] + len(study["frames_skipped"]) == 2
    assert list(study["conditions"]) == list(fe.CONDITIONS)
    pairs = {m["pairs"] for m in study["conditions"].values()}
    assert len(pairs) == 1 and pairs.pop() > 0, "every condition scores the same pairs, and some"
    for c, m in study["conditions"].items():
        for k in ("accuracy", "recall", "specificity"):
            assert 0.0 <= m[k] <= 1.0, (c, k, m[k])
        lo, hi = m["accuracy_ci95_objects"] or m["accuracy_ci95_frames"]
        assert 0.0 <= lo <= m["accuracy"] <= hi <= 1.0
        assert m["confusion"]["tp"] + m["confusion"]["fn"] == m["confusion"]["tn"] + m["confusion"]["fp"], "balanced"
    for c in fe.CONDITIONS[1:]:
        assert "change" in study["conditions"][c] and study["conditions"][c]["image_mean_mm"] >= 0
    for c in fe.ESTIMATED:
        assert study["conditions"][c]["com_error_mm"] >= 0
    assert "noise" in fe.table_text(study)
    json.dumps(study)  # JSON-able


def test_the_same_seed_gives_the_same_study(model, objects, study):
    again = fe.evaluate_frame_effects(model, objects, **SMALL)
    assert json.dumps(again, sort_keys=True) == json.dumps(study, sort_keys=True)


def test_a_box_seen_straight_down_is_the_box_up_to_the_pixel_grid(model, objects):
    """At tilt 0 the camera sees only the box's top face, so the observed solid re-rendered from
    above is the box: the images agree wherever both see it and differ only at the silhouette's
    edge, where the frame's pixels round the solid's outline."""
    box, camera = objects[0], Camera.from_dict(model.config.camera)
    for index in range(2):
        clean = table_frame(box, 0, index, sensor=SensorModel.none(), tilt_deg=(0, 0))
        views = fe.frame_views(box, clean, table_frame(box, 0, index, tilt_deg=(0, 0)), camera)
        assert views.tilt_deg < 1e-6
        paper, solid = views.images["paper"], views.images["occlusion"]
        diff = fe.image_difference(paper, solid, camera.background)
        assert diff["mean_both_mm"] < 0.5 and diff["iou"] > 0.85, diff
        covered = paper < camera.background
        edge = ndimage.binary_dilation(covered & ~ndimage.binary_erosion(covered))
        assert not np.any((np.abs(paper - solid) > 1e-3) & ~edge), "the images differ off the silhouette's edge"
    flat = fe.evaluate_frame_effects(model, [box], 1, 20, tilt_deg=(0, 0), progress=False, threads=1)
    assert flat["frame_list"][0]["tilt_deg"] < 1e-6, "tilt_deg reaches the frames"
    occlusion = flat["frame_list"][0]["image"]["occlusion"]
    assert occlusion["mean_both_mm"] < 0.5 and occlusion["iou"] > 0.85


def test_the_command_writes_its_json(tmp_path, capsys):
    out = tmp_path / "frames.json"
    argv = ["--objects", str(OBJECTS / "box.ply"), "--frames", "1", "--grasps", "20", "--json", str(out)]
    assert evaluate_cli.frames([*argv, "--seed", "0", "--threads", "1", "--no-progress"]) == 0
    res = json.loads(out.read_text())
    assert list(res["conditions"]) == list(fe.CONDITIONS)
    assert res["model"] == "model_robotiq_3f/model.safetensors" and res["objects"] == 1
    assert "frame effects" in capsys.readouterr().out
