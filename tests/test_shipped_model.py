"""The shipped pretrained model (fixtures/model): it loads without executing code, is the paper's
network, reproduces the figures its card states on the fixture data (objects it never saw), and
planning with it turns failed starts into robust grasps more often than not."""

import json
import subprocess
import sys

import numpy as np
import pytest

import grasp6d
from grasp6d.data import DATA_DIR, MODEL_DIR, default_model_path
from grasp6d.images import Camera
from grasp6d.model import load_model


@pytest.fixture(scope="module")
def model():
    return load_model(default_model_path())


def test_it_is_the_papers_network_and_loads_as_weights_only(model):
    from safetensors import safe_open

    with safe_open(str(default_model_path()), framework="pt") as f:  # plain tensors + JSON metadata
        assert set(json.loads(f.metadata()["config"])) >= {"conv_channels", "fc_hidden", "encoding", "camera"}
    assert model.feature_dim == 1800 and model.fc_input_dim == 1806
    assert model.config.encoding == "rpy" and Camera.from_dict(model.config.camera) == Camera()
    assert default_model_path().stat().st_size < 6e6  # float16: a few MB


def test_it_reproduces_its_card_on_the_fixture_data(model):
    from grasp6d.training import fixture_check

    stated = model.info["fixture_check"]
    card = (MODEL_DIR / "model.md").read_text()
    assert f"{100 * stated['accuracy']:.1f} %" in card and f"{stated['roc_auc']:.3f}" in card
    got = fixture_check(model, DATA_DIR)
    assert got["config_hash"] == stated["config_hash"] and got["pairs"] == stated["pairs"]
    # the same float16 weights on the same pairs: equal up to float rounding across thread counts
    assert got["accuracy"] == pytest.approx(stated["accuracy"], abs=0.005)
    assert got["roc_auc"] == pytest.approx(stated["roc_auc"], abs=0.005)
    print(
        f"fixture data: accuracy {got['accuracy']:.3f} (card {stated['accuracy']:.3f}), AUC {got['roc_auc']:.3f}, {got['pairs']} pairs"
    )
    assert got["roc_auc"] > 0.6  # better than chance on objects it never saw


def test_planning_from_a_failed_start_raises_the_score_and_ends_clear(model):
    from grasp6d.images import render_depth
    from grasp6d.planning import Planner, robust_after_shakes
    from grasp6d.poses import encode

    hand, obj = grasp6d.Hand.default(), grasp6d.data.fixture_object("cylinder")
    P = grasp6d.sample_qualified(hand, obj, 40, seed=3)
    labels = robust_after_shakes(hand, obj, P, seed=0)["label"]
    failed = [p for p, lab in zip(P, labels, strict=True) if lab == "failed"][:3]
    assert failed, labels
    camera = Camera.from_dict(model.config.camera)
    pl = Planner(model, hand, obj, render_depth(obj, np.eye(3)[None], camera=camera)[0], camera)
    for start in failed:
        r = pl.plan(encode(pl.C @ start))
        assert r.score > r.start_score, (r.start_score, r.score)
        assert r.distance >= -1e-4, r.distance


def test_planned_grasps_are_robust_more_often_than_their_starts(model):
    from grasp6d.evaluation_planner import make_problems
    from grasp6d.images import render_depth
    from grasp6d.planning import Planner, robust_after_shakes
    from grasp6d.poses import encode

    hand = grasp6d.Hand.default()
    objects = [grasp6d.data.fixture_object(n) for n in ("bottle", "box", "cylinder", "cone")]
    problems = make_problems(hand, objects, 12, seed=0, candidates=120)
    camera = Camera.from_dict(model.config.camera)
    starts, planned = 0, 0
    for pr in problems:
        obj = objects[pr.object_index]
        depth = render_depth(obj, pr.rotation[None], camera=camera)[0]
        pl = Planner(model, hand, obj, depth, camera, rotation=pr.rotation)
        r = pl.plan(encode(pl.C @ pr.start))
        assert r.distance >= -1e-4  # the barrier keeps the plan clear of the object
        sim = robust_after_shakes(hand, obj, np.stack([pr.start, r.pose_object]), seed=0)["robust_all"]
        starts += int(sim[0])
        planned += int(sim[1])
    print(f"{len(problems)} problems: {starts} starts robust, {planned} planned grasps robust")
    assert planned > starts, (starts, planned)


def test_demo_plans_with_the_shipped_model(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "grasp6d.cli",
            "demo",
            "--out",
            str(tmp_path),
            "--starts",
            "2",
            "--objects",
            str(grasp6d.data.OBJECTS / "box.ply"),
            "--json",
            str(tmp_path / "demo.json"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    rows = json.loads((tmp_path / "demo.json").read_text())
    assert rows[0]["object"] == "box" and rows[0]["planned_label"] in ("robust", "loose", "failed", "invalid")
    assert (tmp_path / "box-plan.png").read_bytes()[:4] == b"\x89PNG"
    assert "planned_label" in r.stdout and "pictures written to" in r.stdout
